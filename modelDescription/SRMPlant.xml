<?xml version="1.0" encoding="UTF-8"?>
<!-- SRMPlant: the single source of truth for the plant's variables. The build generates the C
     value references and start values from this file (build_scripts/gen_model_vars.py) and checks
     ModelStructure against the variable list. -->
<fmiModelDescription
  fmiVersion="2.0"
  modelName="SRMPlant"
  guid="{3c1f0e52-7b7d-4d6a-9a57-2f4e8c6b1d90}"
  description="Nonlinear three-phase 12/8 switched reluctance motor with asymmetric half-bridge converter, 10 kHz centre-aligned PWM and mechanics"
  author="srm-cosim developers"
  version="0.1.0"
  generationTool="srm-cosim build_scripts"
  variableNamingConvention="structured"
  numberOfEventIndicators="0">
  <CoSimulation
    modelIdentifier="SRMPlant"
    canHandleVariableCommunicationStepSize="true"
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
      <File name="plant_model.c"/>
      <File name="plant_ode.c"/>
      <File name="model_vars.c"/>
    </SourceFiles>
  </CoSimulation>
  <UnitDefinitions>
    <Unit name="1"/>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/><DisplayUnit name="deg" factor="57.29577951308232"/></Unit>
    <Unit name="rad/s"><BaseUnit s="-1" rad="1"/><DisplayUnit name="rpm" factor="9.549296585513721"/></Unit>
    <Unit name="A"><BaseUnit A="1"/></Unit>
    <Unit name="A2"><BaseUnit A="2"/></Unit>
    <Unit name="V"><BaseUnit kg="1" m="2" s="-3" A="-1"/></Unit>
    <Unit name="Ohm"><BaseUnit kg="1" m="2" s="-3" A="-2"/></Unit>
    <Unit name="Wb"><BaseUnit kg="1" m="2" s="-2" A="-1"/><DisplayUnit name="mWb" factor="1000"/></Unit>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="N2.m2"><BaseUnit kg="2" m="4" s="-4"/></Unit>
    <Unit name="N.m.s/rad"><BaseUnit kg="1" m="2" s="-1" rad="-1"/></Unit>
    <Unit name="kg.m2"><BaseUnit kg="1" m="2"/></Unit>
    <Unit name="J"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="F"><BaseUnit kg="-1" m="-2" s="4" A="2"/></Unit>
    <Unit name="Hz"><BaseUnit s="-1"/></Unit>
    <Unit name="W"><BaseUnit kg="1" m="2" s="-3"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logEvents" description="Zero-flux clamp and other discrete events"/>
    <Category name="logStatusWarning" description="Warnings, e.g. a saturated duty command"/>
    <Category name="logStatusError" description="Errors"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="0.1" stepSize="1e-4"/>
  <ModelVariables>
    <ScalarVariable name="duty[1]" valueReference="0" causality="input" variability="continuous" description="Duty command of phase 1, -1..1 (saturated outside)">
      <Real unit="1" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="duty[2]" valueReference="1" causality="input" variability="continuous" description="Duty command of phase 2, -1..1 (saturated outside)">
      <Real unit="1" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="duty[3]" valueReference="2" causality="input" variability="continuous" description="Duty command of phase 3, -1..1 (saturated outside)">
      <Real unit="1" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="T_load" valueReference="3" causality="input" variability="continuous" description="Load torque (free speed mode): with load_mode 0 a constant torque against positive rotation, with load_mode 1 the brake&apos;s torque magnitude">
      <Real unit="N.m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="omega_set" valueReference="4" causality="input" variability="continuous" description="Rotor speed imposed in held speed mode">
      <Real unit="rad/s" displayUnit="rpm" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="i[1]" valueReference="5" causality="output" variability="continuous" description="Current of phase 1">
      <Real unit="A"/>
    </ScalarVariable>
    <ScalarVariable name="i[2]" valueReference="6" causality="output" variability="continuous" description="Current of phase 2">
      <Real unit="A"/>
    </ScalarVariable>
    <ScalarVariable name="i[3]" valueReference="7" causality="output" variability="continuous" description="Current of phase 3">
      <Real unit="A"/>
    </ScalarVariable>
    <ScalarVariable name="psi[1]" valueReference="8" causality="output" variability="continuous" description="Flux linkage of phase 1">
      <Real unit="Wb"/>
    </ScalarVariable>
    <ScalarVariable name="psi[2]" valueReference="9" causality="output" variability="continuous" description="Flux linkage of phase 2">
      <Real unit="Wb"/>
    </ScalarVariable>
    <ScalarVariable name="psi[3]" valueReference="10" causality="output" variability="continuous" description="Flux linkage of phase 3">
      <Real unit="Wb"/>
    </ScalarVariable>
    <ScalarVariable name="T_phase[1]" valueReference="11" causality="output" variability="continuous" description="Torque of phase 1">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="T_phase[2]" valueReference="12" causality="output" variability="continuous" description="Torque of phase 2">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="T_phase[3]" valueReference="13" causality="output" variability="continuous" description="Torque of phase 3">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="v_mean[1]" valueReference="14" causality="output" variability="continuous" description="Mean voltage across phase 1 over the last communication step">
      <Real unit="V"/>
    </ScalarVariable>
    <ScalarVariable name="v_mean[2]" valueReference="15" causality="output" variability="continuous" description="Mean voltage across phase 2 over the last communication step">
      <Real unit="V"/>
    </ScalarVariable>
    <ScalarVariable name="v_mean[3]" valueReference="16" causality="output" variability="continuous" description="Mean voltage across phase 3 over the last communication step">
      <Real unit="V"/>
    </ScalarVariable>
    <ScalarVariable name="T_e" valueReference="17" causality="output" variability="continuous" description="Electromagnetic torque, sum of the phase torques">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="T_e_mean" valueReference="18" causality="output" variability="continuous" description="Mean of T_e over the last communication step (exact integral)">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="T_e_min" valueReference="19" causality="output" variability="continuous" description="Minimum of T_e over the last communication step">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="T_e_max" valueReference="20" causality="output" variability="continuous" description="Maximum of T_e over the last communication step">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="i_sq_mean" valueReference="21" causality="output" variability="continuous" description="Mean of the sum of squared phase currents over the last communication step">
      <Real unit="A2"/>
    </ScalarVariable>
    <ScalarVariable name="T_e_sq_mean" valueReference="37" causality="output" variability="continuous" description="Mean of T_e squared over the last communication step (exact RMS ripple)">
      <Real unit="N2.m2"/>
    </ScalarVariable>
    <ScalarVariable name="theta" valueReference="22" causality="output" variability="continuous" description="Mechanical rotor angle (not wrapped)">
      <Real unit="rad" displayUnit="deg"/>
    </ScalarVariable>
    <ScalarVariable name="omega" valueReference="23" causality="output" variability="continuous" description="Mechanical rotor speed">
      <Real unit="rad/s" displayUnit="rpm"/>
    </ScalarVariable>
    <ScalarVariable name="P_cu" valueReference="24" causality="output" variability="continuous" description="Copper loss R*sum(i^2) at the communication point">
      <Real unit="W"/>
    </ScalarVariable>
    <ScalarVariable name="E_in" valueReference="25" causality="output" variability="continuous" description="Energy drawn from the DC link since start">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="E_cu" valueReference="26" causality="output" variability="continuous" description="Copper loss energy since start">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="E_mech" valueReference="27" causality="output" variability="continuous" description="Electromagnetic work on the rotor since start, integral of T_e*omega">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="W_field" valueReference="28" causality="output" variability="continuous" description="Magnetic field energy stored in the phases">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="U_dc" valueReference="29" causality="parameter" variability="fixed" initial="exact" description="DC link voltage">
      <Real unit="V" start="300"/>
    </ScalarVariable>
    <ScalarVariable name="R" valueReference="30" causality="parameter" variability="fixed" initial="exact" description="Phase resistance">
      <Real unit="Ohm" start="0.9"/>
    </ScalarVariable>
    <ScalarVariable name="J" valueReference="31" causality="parameter" variability="fixed" initial="exact" description="Rotor and load inertia">
      <Real unit="kg.m2" start="0.01"/>
    </ScalarVariable>
    <ScalarVariable name="B" valueReference="32" causality="parameter" variability="fixed" initial="exact" description="Viscous friction coefficient">
      <Real unit="N.m.s/rad" start="0.005"/>
    </ScalarVariable>
    <ScalarVariable name="theta_0" valueReference="33" causality="parameter" variability="fixed" initial="exact" description="Initial mechanical rotor angle">
      <Real unit="rad" displayUnit="deg" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="omega_0" valueReference="34" causality="parameter" variability="fixed" initial="exact" description="Initial rotor speed (free speed mode)">
      <Real unit="rad/s" displayUnit="rpm" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="T_pwm" valueReference="35" causality="parameter" variability="fixed" initial="exact" description="Period of the common centre-aligned PWM carrier (10 kHz)">
      <Real unit="s" start="1e-4"/>
    </ScalarVariable>
    <ScalarVariable name="max_substep" valueReference="36" causality="parameter" variability="fixed" initial="exact" description="Accuracy knob: largest internal RK4 step between switching edges (2.5e-5 keeps currents within 1e-5 % of a 100x finer reference)">
      <Real unit="s" start="2.5e-5"/>
    </ScalarVariable>
    <ScalarVariable name="pwm_mode" valueReference="1000" causality="parameter" variability="fixed" initial="exact" description="PWM model: 0 average voltage over the period, 1 centre-aligned carrier with exact edges">
      <Integer start="1"/>
    </ScalarVariable>
    <ScalarVariable name="speed_mode" valueReference="1001" causality="parameter" variability="fixed" initial="exact" description="Mechanics: 0 free (inertia, friction, load), 1 held at omega_set (dynamometer)">
      <Integer start="0"/>
    </ScalarVariable>
    <ScalarVariable name="machine_data" valueReference="3000" causality="parameter" variability="fixed" initial="exact" description="Machine-data file: empty = the file shipped in resources/, otherwise a path or file: URI">
      <String start=""/>
    </ScalarVariable>
    <ScalarVariable name="load_mode" valueReference="1002" causality="parameter" variability="fixed" initial="exact" description="Load in free speed mode: 0 constant T_load against positive rotation (at standstill it turns the rotor backwards), 1 brake (magnetic powder brake): |T_load| opposes omega and holds the rotor at standstill while |T_e| &lt;= |T_load|">
      <Integer start="0"/>
    </ScalarVariable>
    <ScalarVariable name="V_T0" valueReference="38" causality="parameter" variability="fixed" initial="exact" description="Converter: on-state threshold voltage of each switch (0 = ideal switch)">
      <Real unit="V" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="r_T" valueReference="39" causality="parameter" variability="fixed" initial="exact" description="Converter: on-state slope resistance of each switch">
      <Real unit="Ohm" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="V_F0" valueReference="40" causality="parameter" variability="fixed" initial="exact" description="Converter: forward threshold voltage of each diode (0 = ideal diode)">
      <Real unit="V" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="r_F" valueReference="41" causality="parameter" variability="fixed" initial="exact" description="Converter: forward slope resistance of each diode">
      <Real unit="Ohm" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="t_dead" valueReference="42" causality="parameter" variability="fixed" initial="exact" description="Converter: dead time, each switch turns on this long after its command (turn-off is not delayed); a pulse shorter than it is swallowed">
      <Real unit="s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="E_on" valueReference="43" causality="parameter" variability="fixed" initial="exact" description="Converter: turn-on energy of a switch at U_sw_ref and I_sw_ref, scaled linearly with the link voltage and the phase current">
      <Real unit="J" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="E_off" valueReference="44" causality="parameter" variability="fixed" initial="exact" description="Converter: turn-off energy of a switch at U_sw_ref and I_sw_ref, scaled linearly">
      <Real unit="J" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="E_rr" valueReference="45" causality="parameter" variability="fixed" initial="exact" description="Converter: reverse-recovery energy of the diode a turning-on switch commutates from, at U_sw_ref and I_sw_ref, scaled linearly">
      <Real unit="J" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="U_sw_ref" valueReference="46" causality="parameter" variability="fixed" initial="exact" description="Converter: the link voltage E_on, E_off and E_rr are given at">
      <Real unit="V" start="300"/>
    </ScalarVariable>
    <ScalarVariable name="I_sw_ref" valueReference="47" causality="parameter" variability="fixed" initial="exact" description="Converter: the phase current E_on, E_off and E_rr are given at">
      <Real unit="A" start="10"/>
    </ScalarVariable>
    <ScalarVariable name="R_dc" valueReference="48" causality="parameter" variability="fixed" initial="exact" description="DC link: internal resistance of the source U_dc (0 = stiff link, u_dc = U_dc)">
      <Real unit="Ohm" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="C_dc" valueReference="49" causality="parameter" variability="fixed" initial="exact" description="DC link: capacitance at the converter (needed, &gt; 0, when R_dc &gt; 0; starts charged to U_dc)">
      <Real unit="F" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="f_sense" valueReference="50" causality="parameter" variability="fixed" initial="exact" description="Current sensor: first-order bandwidth of i_sense (0 = i_sense reads i exactly)">
      <Real unit="Hz" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="i_sense[1]" valueReference="51" causality="output" variability="continuous" description="Current of phase 1 as the current sensor outputs it (first order, f_sense)">
      <Real unit="A"/>
    </ScalarVariable>
    <ScalarVariable name="i_sense[2]" valueReference="52" causality="output" variability="continuous" description="Current of phase 2 as the current sensor outputs it (first order, f_sense)">
      <Real unit="A"/>
    </ScalarVariable>
    <ScalarVariable name="i_sense[3]" valueReference="53" causality="output" variability="continuous" description="Current of phase 3 as the current sensor outputs it (first order, f_sense)">
      <Real unit="A"/>
    </ScalarVariable>
    <ScalarVariable name="u_dc" valueReference="54" causality="output" variability="continuous" description="DC-link voltage at the converter">
      <Real unit="V"/>
    </ScalarVariable>
    <ScalarVariable name="E_cond" valueReference="55" causality="output" variability="continuous" description="Conduction loss energy of the converter since start (switches and diodes)">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="E_sw" valueReference="56" causality="output" variability="continuous" description="Switching loss energy of the converter since start">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="E_source" valueReference="57" causality="output" variability="continuous" description="Energy from the source behind R_dc since start (E_in when the link is stiff)">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="E_dc_loss" valueReference="58" causality="output" variability="continuous" description="Energy lost in R_dc since start">
      <Real unit="J"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="6" dependencies=""/>
      <Unknown index="7" dependencies=""/>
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
      <Unknown index="19" dependencies=""/>
      <Unknown index="20" dependencies=""/>
      <Unknown index="21" dependencies=""/>
      <Unknown index="22" dependencies=""/>
      <Unknown index="23" dependencies=""/>
      <Unknown index="24" dependencies=""/>
      <Unknown index="25" dependencies=""/>
      <Unknown index="26" dependencies=""/>
      <Unknown index="27" dependencies=""/>
      <Unknown index="28" dependencies=""/>
      <Unknown index="29" dependencies=""/>
      <Unknown index="30" dependencies=""/>
      <Unknown index="56" dependencies=""/>
      <Unknown index="57" dependencies=""/>
      <Unknown index="58" dependencies=""/>
      <Unknown index="59" dependencies=""/>
      <Unknown index="60" dependencies=""/>
      <Unknown index="61" dependencies=""/>
      <Unknown index="62" dependencies=""/>
      <Unknown index="63" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="6"/>
      <Unknown index="7"/>
      <Unknown index="8"/>
      <Unknown index="9"/>
      <Unknown index="10"/>
      <Unknown index="11"/>
      <Unknown index="12"/>
      <Unknown index="13"/>
      <Unknown index="14"/>
      <Unknown index="15"/>
      <Unknown index="16"/>
      <Unknown index="17"/>
      <Unknown index="18"/>
      <Unknown index="19"/>
      <Unknown index="20"/>
      <Unknown index="21"/>
      <Unknown index="22"/>
      <Unknown index="23"/>
      <Unknown index="24"/>
      <Unknown index="25"/>
      <Unknown index="26"/>
      <Unknown index="27"/>
      <Unknown index="28"/>
      <Unknown index="29"/>
      <Unknown index="30"/>
      <Unknown index="56"/>
      <Unknown index="57"/>
      <Unknown index="58"/>
      <Unknown index="59"/>
      <Unknown index="60"/>
      <Unknown index="61"/>
      <Unknown index="62"/>
      <Unknown index="63"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
