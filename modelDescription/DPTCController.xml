<?xml version="1.0" encoding="UTF-8"?>
<!-- DPTCController: the single source of truth for the controller's variables. The build generates
     the C value references and start values from this file (build_scripts/gen_model_vars.py).
     A sampled controller: each doStep (h = Ts exactly) samples the inputs at its start and sets, at
     its end, the duties for the next control period; no output depends on an input at the same
     communication point, hence dependencies="" for every output. -->
<fmiModelDescription
  fmiVersion="2.0"
  modelName="DPTCController"
  guid="{2975e60e-b0ed-4f56-bc5c-2fc6343dcc4d}"
  description="Sampled SRM torque controller: PI speed loop and four torque-control methods (DITC, FCS-MPTC, predictive PWM-DITC, DPTC) on the controller's own machine tables"
  author="srm-cosim developers"
  version="0.1.0"
  generationTool="srm-cosim build_scripts"
  variableNamingConvention="structured"
  numberOfEventIndicators="0">
  <CoSimulation
    modelIdentifier="DPTCController"
    canHandleVariableCommunicationStepSize="false"
    canInterpolateInputs="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    providesDirectionalDerivative="false">
    <SourceFiles>
      <File name="fmi2_cs.c"/>
      <File name="fmu_util.c"/>
      <File name="machine_data.c"/>
      <File name="md_fmu.c"/>
      <File name="controller_model.c"/>
      <File name="ctrl_estimation.c"/>
      <File name="ctrl_speed_pi.c"/>
      <File name="ctrl_phase_roles.c"/>
      <File name="ctrl_speed_limit.c"/>
      <File name="ctrl_sensors.c"/>
      <File name="ctrl_noise.c"/>
      <File name="ctrl_allocation.c"/>
      <File name="method_ditc.c"/>
      <File name="method_fcs_mptc.c"/>
      <File name="method_pwm_ditc.c"/>
      <File name="method_dptc.c"/>
      <File name="model_vars.c"/>
    </SourceFiles>
  </CoSimulation>
  <UnitDefinitions>
    <Unit name="1"/>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/><DisplayUnit name="deg" factor="57.29577951308232"/></Unit>
    <Unit name="rad/s"><BaseUnit s="-1" rad="1"/><DisplayUnit name="rpm" factor="9.549296585513721"/></Unit>
    <Unit name="A"><BaseUnit A="1"/></Unit>
    <Unit name="V"><BaseUnit kg="1" m="2" s="-3" A="-1"/></Unit>
    <Unit name="Ohm"><BaseUnit kg="1" m="2" s="-3" A="-2"/></Unit>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="N.m2"><BaseUnit kg="2" m="4" s="-4"/></Unit>
    <Unit name="N.m2/A2"><BaseUnit kg="2" m="4" s="-4" A="-2"/></Unit>
    <Unit name="N.m/rpm"><BaseUnit kg="1" m="2" s="-1" rad="-1" factor="9.549296585513721"/></Unit>
    <Unit name="N.m/(rpm.s)"><BaseUnit kg="1" m="2" s="-2" rad="-1" factor="9.549296585513721"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logEvents" description="Strategy switches of the DPTC speed-limit hysteresis"/>
    <Category name="logStatusWarning" description="Warnings"/>
    <Category name="logStatusError" description="Errors"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="0.1" stepSize="1e-4"/>
  <ModelVariables>
    <ScalarVariable name="i[1]" valueReference="0" causality="input" variability="continuous" description="True current of phase 1 at the sample, before the measurement chain (i_gain, i_offset, i_noise_rms, ADC); a reading below 0 is used as 0">
      <Real unit="A" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="i[2]" valueReference="1" causality="input" variability="continuous" description="True current of phase 2 at the sample, before the measurement chain (i_gain, i_offset, i_noise_rms, ADC); a reading below 0 is used as 0">
      <Real unit="A" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="i[3]" valueReference="2" causality="input" variability="continuous" description="True current of phase 3 at the sample, before the measurement chain (i_gain, i_offset, i_noise_rms, ADC); a reading below 0 is used as 0">
      <Real unit="A" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="theta" valueReference="3" causality="input" variability="continuous" description="True mechanical rotor angle at the sample (not wrapped), before the encoder (encoder_counts); phase p sits at x_p = mod(theta - (p-1)*stroke, 2S)">
      <Real unit="rad" displayUnit="deg" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="omega" valueReference="4" causality="input" variability="continuous" description="True mechanical rotor speed at the sample; used as it is with encoder_counts = 0, else only to start the encoder estimate at the first step">
      <Real unit="rad/s" displayUnit="rpm" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="omega_ref" valueReference="5" causality="input" variability="continuous" description="Speed reference of the PI speed loop (control_mode 0)">
      <Real unit="rad/s" displayUnit="rpm" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="T_ref_in" valueReference="6" causality="input" variability="continuous" description="Torque reference used in torque mode (control_mode 1), clamped to 0..T_max">
      <Real unit="N.m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="duty[1]" valueReference="7" causality="output" variability="discrete" initial="calculated" description="Duty command of phase 1 for the next control period, -1..1">
      <Real unit="1"/>
    </ScalarVariable>
    <ScalarVariable name="duty[2]" valueReference="8" causality="output" variability="discrete" initial="calculated" description="Duty command of phase 2 for the next control period, -1..1">
      <Real unit="1"/>
    </ScalarVariable>
    <ScalarVariable name="duty[3]" valueReference="9" causality="output" variability="discrete" initial="calculated" description="Duty command of phase 3 for the next control period, -1..1">
      <Real unit="1"/>
    </ScalarVariable>
    <ScalarVariable name="T_ref" valueReference="10" causality="output" variability="discrete" initial="calculated" description="Total torque reference used this period (PI output or clamped T_ref_in)">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="T_ref_phase[1]" valueReference="11" causality="output" variability="discrete" initial="calculated" description="Torque allocated to phase 1 for the planning instant (PWM-DITC, DPTC); for DITC and FCS-MPTC the torque predicted for the chosen switching state">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="T_ref_phase[2]" valueReference="12" causality="output" variability="discrete" initial="calculated" description="Torque allocated to phase 2 for the planning instant (see T_ref_phase[1])">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="T_ref_phase[3]" valueReference="13" causality="output" variability="discrete" initial="calculated" description="Torque allocated to phase 3 for the planning instant (see T_ref_phase[1])">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="T_est" valueReference="14" causality="output" variability="discrete" initial="calculated" description="Total torque estimated from the samples of this period, sum of LUT T(x_p, i_p)">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="omega_lim" valueReference="15" causality="output" variability="discrete" initial="calculated" description="DPTC speed limit (U_dc + R*i_out)*(S - x_out)/psi_out of the outgoing phase at the sample; 1e4 rad/s when no outgoing phase carries flux">
      <Real unit="rad/s" displayUnit="rpm"/>
    </ScalarVariable>
    <ScalarVariable name="strategy" valueReference="1000" causality="output" variability="discrete" initial="calculated" description="Method in effect this period: 1 DITC, 2 FCS-MPTC, 3 PWM-DITC, 4 DPTC (DPTC shows 3 while its speed-limit fallback is active)">
      <Integer/>
    </ScalarVariable>
    <ScalarVariable name="alloc_index" valueReference="1001" causality="output" variability="discrete" initial="calculated" description="Index j = 0..n_alloc of the DPTC allocation chosen this period (n_alloc = the PWM-DITC end); -1 outside DPTC commutation">
      <Integer/>
    </ScalarVariable>
    <ScalarVariable name="Ts" valueReference="16" causality="parameter" variability="fixed" initial="exact" description="Control period; every doStep must have h = Ts">
      <Real unit="s" start="1e-4"/>
    </ScalarVariable>
    <ScalarVariable name="Kp" valueReference="17" causality="parameter" variability="fixed" initial="exact" description="Proportional gain of the speed PI (speed error in rpm, output in N.m)">
      <Real unit="N.m/rpm" start="0.14"/>
    </ScalarVariable>
    <ScalarVariable name="Ki" valueReference="18" causality="parameter" variability="fixed" initial="exact" description="Integral gain of the speed PI (speed error in rpm, output in N.m)">
      <Real unit="N.m/(rpm.s)" start="0.18"/>
    </ScalarVariable>
    <ScalarVariable name="T_max" valueReference="19" causality="parameter" variability="fixed" initial="exact" description="Upper clamp of the torque reference (lower clamp 0); the PI integrator is held when clamped">
      <Real unit="N.m" start="12"/>
    </ScalarVariable>
    <ScalarVariable name="T_ref_0" valueReference="20" causality="parameter" variability="fixed" initial="exact" description="Preload of the PI integrator, 0..T_max, so a run can start at its operating point">
      <Real unit="N.m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="theta_on" valueReference="21" causality="parameter" variability="fixed" initial="exact" description="Turn-on angle in phase position, rad (2 deg); 0 = unaligned. The incoming phase is the one with x in [theta_on, theta_on + stroke)">
      <Real unit="rad" displayUnit="deg" start="0.03490658503988659"/>
    </ScalarVariable>
    <ScalarVariable name="theta_off" valueReference="22" causality="parameter" variability="fixed" initial="exact" description="Turn-off angle in phase position, rad (19 deg); DITC's conduction window is theta_on..theta_off">
      <Real unit="rad" displayUnit="deg" start="0.33161255787892263"/>
    </ScalarVariable>
    <ScalarVariable name="dT1" valueReference="23" causality="parameter" variability="fixed" initial="exact" description="DITC inner hysteresis band (main/incoming phase)">
      <Real unit="N.m" start="0.1"/>
    </ScalarVariable>
    <ScalarVariable name="dT2" valueReference="24" causality="parameter" variability="fixed" initial="exact" description="DITC outer hysteresis band (outgoing phase)">
      <Real unit="N.m" start="0.3"/>
    </ScalarVariable>
    <ScalarVariable name="lambda_i" valueReference="25" causality="parameter" variability="fixed" initial="exact" description="FCS-MPTC weight of the squared phase currents, (N.m/A)^2">
      <Real unit="N.m2/A2" start="0.02"/>
    </ScalarVariable>
    <ScalarVariable name="lambda_sw" valueReference="26" causality="parameter" variability="fixed" initial="exact" description="FCS-MPTC weight of the switching effort sum |s - s_prev|">
      <Real unit="N.m2" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="i_max" valueReference="27" causality="parameter" variability="fixed" initial="exact" description="Current limit: candidates predicted above it get a penalty (FCS-MPTC, DPTC)">
      <Real unit="A" start="10"/>
    </ScalarVariable>
    <ScalarVariable name="speed_hysteresis" valueReference="28" causality="parameter" variability="fixed" initial="exact" description="DPTC returns from the PWM-DITC fallback when omega &lt; speed_hysteresis*omega_lim">
      <Real unit="1" start="0.9"/>
    </ScalarVariable>
    <ScalarVariable name="U_dc" valueReference="29" causality="parameter" variability="fixed" initial="exact" description="DC link voltage assumed by the predictions">
      <Real unit="V" start="300"/>
    </ScalarVariable>
    <ScalarVariable name="R" valueReference="30" causality="parameter" variability="fixed" initial="exact" description="Phase resistance assumed by the predictions">
      <Real unit="Ohm" start="0.9"/>
    </ScalarVariable>
    <ScalarVariable name="duty_0[1]" valueReference="31" causality="parameter" variability="fixed" initial="exact" description="Duty of phase 1 in effect during the first control period (output before the first step); -1, 0 or 1 for DITC and FCS-MPTC">
      <Real unit="1" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="duty_0[2]" valueReference="32" causality="parameter" variability="fixed" initial="exact" description="Duty of phase 2 in effect during the first control period (see duty_0[1])">
      <Real unit="1" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="duty_0[3]" valueReference="33" causality="parameter" variability="fixed" initial="exact" description="Duty of phase 3 in effect during the first control period (see duty_0[1])">
      <Real unit="1" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="method" valueReference="1002" causality="parameter" variability="fixed" initial="exact" description="Torque-control method: 1 DITC, 2 FCS-MPTC, 3 PWM-DITC, 4 DPTC">
      <Integer start="4"/>
    </ScalarVariable>
    <ScalarVariable name="control_mode" valueReference="1003" causality="parameter" variability="fixed" initial="exact" description="0 speed (PI on omega_ref - omega), 1 torque (T_ref_in)">
      <Integer start="0"/>
    </ScalarVariable>
    <ScalarVariable name="n_alloc" valueReference="1004" causality="parameter" variability="fixed" initial="exact" description="DPTC: the allocation set has n_alloc + 1 candidates (>= 1)">
      <Integer start="10"/>
    </ScalarVariable>
    <ScalarVariable name="delay_compensation" valueReference="2000" causality="parameter" variability="fixed" initial="exact" description="Plan for t_(k+2) after propagating the duty already being applied (one-period computation delay, Jacobi coupling); off plans for t_(k+1) (zero-delay coupling)">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="machine_data" valueReference="3000" causality="parameter" variability="fixed" initial="exact" description="Controller's machine-data file: empty = the coarse file shipped in resources/, otherwise an absolute path or file: URI (e.g. to study model mismatch)">
      <String start=""/>
    </ScalarVariable>
    <ScalarVariable name="alloc_set" valueReference="1005" causality="parameter" variability="fixed" initial="exact" description="DPTC allocation set (20)-(24): 0 the spec's reading (j = 0 = the moving phase takes only lambda, the other keeps its flux), 1 symmetric (steps of j/n of the maximum change from the constant-flux torque, the other phase taking the rest, clamped to its reachable range)">
      <Integer start="0"/>
    </ScalarVariable>
    <ScalarVariable name="speed_limit" valueReference="1006" causality="parameter" variability="fixed" initial="exact" description="DPTC switch to PWM-DITC: 0 off (omega_lim still reported), 1 per-period omega_lim of the sampled outgoing phase, 2 speed boundary of the operating point (from T_ref, theta_on and the tables); both with omega &lt; speed_hysteresis*limit to return">
      <Integer start="1"/>
    </ScalarVariable>
    <ScalarVariable name="i_gain" valueReference="34" causality="parameter" variability="fixed" initial="exact" description="Current sensor gain: the reading is i_gain*i + i_offset + noise, then the ADC (1: no gain error; gain and offset commute with the plant's sensor filter, so they live here)">
      <Real unit="1" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="i_offset" valueReference="35" causality="parameter" variability="fixed" initial="exact" description="Current sensor offset, added after the gain">
      <Real unit="A" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="i_noise_rms" valueReference="36" causality="parameter" variability="fixed" initial="exact" description="RMS of the white Gaussian noise added to each current reading before the ADC, independent per phase and period (0: none, the generator is not used)">
      <Real unit="A" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="adc_bits" valueReference="1007" causality="parameter" variability="fixed" initial="exact" description="Current ADC resolution, 0..24 bits over +-adc_range, rounding to the nearest code; 0: no quantisation (the reading is only saturated to +-adc_range)">
      <Integer start="0"/>
    </ScalarVariable>
    <ScalarVariable name="adc_range" valueReference="37" causality="parameter" variability="fixed" initial="exact" description="Bipolar full scale of the current ADC, +-adc_range (LSB = 2*adc_range/2^adc_bits); must be > 0 with adc_bits > 0; 0 with adc_bits = 0: no saturation">
      <Real unit="A" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="noise_seed" valueReference="1008" causality="parameter" variability="fixed" initial="exact" description="Seed of the current noise generator (splitmix64 seeding xoshiro256**): the same seed gives the same noise, bit for bit; restarted by fmi2Reset">
      <Integer start="0"/>
    </ScalarVariable>
    <ScalarVariable name="encoder_counts" valueReference="1009" causality="parameter" variability="fixed" initial="exact" description="Encoder counts per mechanical revolution, 0..2^24: the controller's angle is the count edge at or below theta, its speed the count difference over the last period / Ts (then speed_filter_tau); 0: exact theta and omega">
      <Integer start="0"/>
    </ScalarVariable>
    <ScalarVariable name="speed_filter_tau" valueReference="38" causality="parameter" variability="fixed" initial="exact" description="Time constant of the first-order low-pass on the encoder speed estimate (0: none; no effect with encoder_counts = 0)">
      <Real unit="s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="i_meas[1]" valueReference="39" causality="output" variability="discrete" initial="calculated" description="Current reading of phase 1 the controller used this period (after gain, offset, noise and ADC; below 0 it is used as 0); 0 before the first step.">
      <Real unit="A"/>
    </ScalarVariable>
    <ScalarVariable name="i_meas[2]" valueReference="40" causality="output" variability="discrete" initial="calculated" description="Current reading of phase 2 the controller used this period (see i_meas[1])">
      <Real unit="A"/>
    </ScalarVariable>
    <ScalarVariable name="i_meas[3]" valueReference="41" causality="output" variability="discrete" initial="calculated" description="Current reading of phase 3 the controller used this period (see i_meas[1])">
      <Real unit="A"/>
    </ScalarVariable>
    <ScalarVariable name="theta_meas" valueReference="42" causality="output" variability="discrete" initial="calculated" description="Rotor angle the controller used this period (theta, or its encoder count edge); 0 before the first step">
      <Real unit="rad" displayUnit="deg"/>
    </ScalarVariable>
    <ScalarVariable name="omega_est" valueReference="43" causality="output" variability="discrete" initial="calculated" description="Rotor speed the controller used this period (omega, or the filtered encoder estimate); 0 before the first step">
      <Real unit="rad/s" displayUnit="rpm"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="8" dependencies=""/>
      <Unknown index="9" dependencies=""/>
      <Unknown index="10" dependencies=""/>
      <Unknown index="11" dependencies=""/>
      <Unknown index="12" dependencies=""/>
      <Unknown index="13" dependencies=""/>
      <Unknown index="14" dependencies=""/>
      <Unknown index="15" dependencies=""/>
      <Unknown index="16" dependencies=""/>
      <Unknown index="17" dependencies=""/>
      <Unknown index="18" dependencies=""/>
      <Unknown index="52" dependencies=""/>
      <Unknown index="53" dependencies=""/>
      <Unknown index="54" dependencies=""/>
      <Unknown index="55" dependencies=""/>
      <Unknown index="56" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="8" dependencies="34"/>
      <Unknown index="9" dependencies="35"/>
      <Unknown index="10" dependencies="36"/>
      <Unknown index="11" dependencies="23"/>
      <Unknown index="12" dependencies=""/>
      <Unknown index="13" dependencies=""/>
      <Unknown index="14" dependencies=""/>
      <Unknown index="15" dependencies=""/>
      <Unknown index="16" dependencies=""/>
      <Unknown index="17" dependencies="37"/>
      <Unknown index="18" dependencies=""/>
      <Unknown index="52" dependencies=""/>
      <Unknown index="53" dependencies=""/>
      <Unknown index="54" dependencies=""/>
      <Unknown index="55" dependencies=""/>
      <Unknown index="56" dependencies=""/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
