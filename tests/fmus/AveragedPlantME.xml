<?xml version="1.0" encoding="UTF-8"?>
<!-- AveragedPlantME: the plant of tests/foreign/srm_plant.py (analytic magnetisation, average PWM,
     the zero-flux clamp, free or held mechanics) as an FMI 2.0 Model Exchange FMU, for the
     master's Model Exchange tests (tests/test_me_plant_fmu.py). States psi[1..3], theta, omega.
     No event indicators: the clamp makes der(psi[p]) jump to 0 where psi[p] reaches 0 with a
     negative phase voltage, a kink the integrator's error control resolves; an indicator psi[p]
     would sit at exactly 0 while the phase is clamped (a root that never leaves), and the clamp
     needs no state reset, as i[p] = 0 for psi[p] <= 0 whatever the overshoot. -->
<fmiModelDescription
  fmiVersion="2.0"
  modelName="AveragedPlantME"
  guid="{3c9a4e7b-51d2-4f08-a6b3-8e2d7f1c0a95}"
  description="12/8 SRM, analytic magnetisation, average PWM, as Model Exchange (a test FMU)"
  author="srm-cosim developers"
  version="0.1.0"
  generationTool="srm-cosim build_scripts"
  variableNamingConvention="structured"
  numberOfEventIndicators="0">
  <ModelExchange
    modelIdentifier="AveragedPlantME"
    needsExecutionTool="false"
    completedIntegratorStepNotNeeded="true"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="false"
    canSerializeFMUstate="false"
    providesDirectionalDerivative="false">
    <SourceFiles>
      <File name="fmi2_me.c"/>
      <File name="averaged_plant.c"/>
      <File name="fmu_util.c"/>
      <File name="model_vars.c"/>
    </SourceFiles>
  </ModelExchange>
  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="V"><BaseUnit kg="1" m="2" s="-3" A="-1"/></Unit>
    <Unit name="A"><BaseUnit A="1"/></Unit>
    <Unit name="Ohm"><BaseUnit kg="1" m="2" s="-3" A="-2"/></Unit>
    <Unit name="Wb"><BaseUnit kg="1" m="2" s="-2" A="-1"/></Unit>
    <Unit name="V/s"><BaseUnit kg="1" m="2" s="-4" A="-1"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>
    <Unit name="rad/s2"><BaseUnit rad="1" s="-2"/></Unit>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="kg.m2"><BaseUnit kg="1" m="2"/></Unit>
    <Unit name="N.m.s/rad"><BaseUnit kg="1" m="2" s="-1" rad="-1"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusWarning" description="Warnings"/>
    <Category name="logStatusError" description="Errors"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="0.01" tolerance="1e-6"/>
  <ModelVariables>
    <!-- 1 -->
    <ScalarVariable name="duty[1]" valueReference="0" causality="input" variability="continuous" description="Duty of phase 1 (average voltage duty * U_dc)">
      <Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="duty[2]" valueReference="1" causality="input" variability="continuous" description="Duty of phase 2">
      <Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="duty[3]" valueReference="2" causality="input" variability="continuous" description="Duty of phase 3">
      <Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="T_load" valueReference="3" causality="input" variability="continuous" description="Load torque">
      <Real unit="N.m" start="0"/>
    </ScalarVariable>
    <!-- 5 -->
    <ScalarVariable name="omega_set" valueReference="4" causality="input" variability="continuous" description="Speed the rotor is held at when speed_mode is 1">
      <Real unit="rad/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="i[1]" valueReference="5" causality="output" variability="continuous" description="Phase 1 current">
      <Real unit="A"/>
    </ScalarVariable>
    <ScalarVariable name="i[2]" valueReference="6" causality="output" variability="continuous" description="Phase 2 current">
      <Real unit="A"/>
    </ScalarVariable>
    <ScalarVariable name="i[3]" valueReference="7" causality="output" variability="continuous" description="Phase 3 current">
      <Real unit="A"/>
    </ScalarVariable>
    <ScalarVariable name="theta" valueReference="8" causality="output" variability="continuous" initial="calculated" description="Rotor angle (a state; theta_0 at the start)">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- 10 -->
    <ScalarVariable name="omega" valueReference="9" causality="output" variability="continuous" initial="calculated" description="Rotor speed (a state; omega_0 at the start, omega_set throughout when speed_mode is 1)">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="T_e" valueReference="10" causality="output" variability="continuous" description="Electromagnetic torque">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="U_dc" valueReference="11" causality="parameter" variability="fixed" initial="exact" description="DC-link voltage">
      <Real unit="V" start="300"/>
    </ScalarVariable>
    <ScalarVariable name="R" valueReference="12" causality="parameter" variability="fixed" initial="exact" description="Phase resistance">
      <Real unit="Ohm" start="0.9"/>
    </ScalarVariable>
    <ScalarVariable name="J" valueReference="13" causality="parameter" variability="fixed" initial="exact" description="Rotor inertia">
      <Real unit="kg.m2" start="0.01"/>
    </ScalarVariable>
    <!-- 15 -->
    <ScalarVariable name="B" valueReference="14" causality="parameter" variability="fixed" initial="exact" description="Viscous friction">
      <Real unit="N.m.s/rad" start="0.005"/>
    </ScalarVariable>
    <ScalarVariable name="theta_0" valueReference="15" causality="parameter" variability="fixed" initial="exact" description="Initial rotor angle">
      <Real unit="rad" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="omega_0" valueReference="16" causality="parameter" variability="fixed" initial="exact" description="Initial rotor speed (free mechanics)">
      <Real unit="rad/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="speed_mode" valueReference="1000" causality="parameter" variability="fixed" initial="exact" description="0 free mechanics, 1 held at omega_set">
      <Integer start="0" min="0" max="1"/>
    </ScalarVariable>
    <ScalarVariable name="psi[1]" valueReference="17" causality="local" variability="continuous" initial="exact" description="Phase 1 flux linkage (a state)">
      <Real unit="Wb" start="0"/>
    </ScalarVariable>
    <!-- 20 -->
    <ScalarVariable name="psi[2]" valueReference="18" causality="local" variability="continuous" initial="exact" description="Phase 2 flux linkage (a state)">
      <Real unit="Wb" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="psi[3]" valueReference="19" causality="local" variability="continuous" initial="exact" description="Phase 3 flux linkage (a state)">
      <Real unit="Wb" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="der(psi[1])" valueReference="20" causality="local" variability="continuous" description="Phase 1 voltage across the winding's flux: duty[1] * U_dc - R * i[1], clamped at zero flux">
      <Real unit="V" derivative="19"/>
    </ScalarVariable>
    <ScalarVariable name="der(psi[2])" valueReference="21" causality="local" variability="continuous" description="der(psi[2])">
      <Real unit="V" derivative="20"/>
    </ScalarVariable>
    <ScalarVariable name="der(psi[3])" valueReference="22" causality="local" variability="continuous" description="der(psi[3])">
      <Real unit="V" derivative="21"/>
    </ScalarVariable>
    <!-- 25 -->
    <ScalarVariable name="der(theta)" valueReference="23" causality="local" variability="continuous" description="der(theta): omega">
      <Real unit="rad/s" derivative="9"/>
    </ScalarVariable>
    <ScalarVariable name="der(omega)" valueReference="24" causality="local" variability="continuous" description="der(omega): (T_e - T_load - B * omega) / J, 0 when held">
      <Real unit="rad/s2" derivative="10"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="6" dependencies="9 19"/>
      <Unknown index="7" dependencies="9 20"/>
      <Unknown index="8" dependencies="9 21"/>
      <Unknown index="9" dependencies="9"/>
      <Unknown index="10" dependencies="5 10"/>
      <Unknown index="11" dependencies="9 19 20 21"/>
    </Outputs>
    <Derivatives>
      <Unknown index="22" dependencies="1 9 19"/>
      <Unknown index="23" dependencies="2 9 20"/>
      <Unknown index="24" dependencies="3 9 21"/>
      <Unknown index="25" dependencies="5 10"/>
      <Unknown index="26" dependencies="4 9 10 19 20 21"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="6"/>
      <Unknown index="7"/>
      <Unknown index="8"/>
      <Unknown index="9"/>
      <Unknown index="10"/>
      <Unknown index="11"/>
      <Unknown index="22"/>
      <Unknown index="23"/>
      <Unknown index="24"/>
      <Unknown index="25"/>
      <Unknown index="26"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
