<?xml version="1.0" encoding="UTF-8"?>
<!-- HysteresisController: a second, different controller FMU for the tests (other variable names):
     plain current hysteresis at fixed angles, sampled once per step like a real controller. -->
<fmiModelDescription
  fmiVersion="2.0"
  modelName="HysteresisController"
  guid="{2c9a7e55-3f0b-4d7e-8e1c-5b9f0a4d6c21}"
  description="Current-hysteresis SRM controller with fixed conduction angles (test FMU)"
  author="srm-cosim developers"
  version="0.1.0"
  generationTool="srm-cosim build_scripts"
  variableNamingConvention="structured"
  numberOfEventIndicators="0">
  <CoSimulation
    modelIdentifier="HysteresisController"
    canHandleVariableCommunicationStepSize="true"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true">
    <SourceFiles>
      <File name="fmi2_cs.c"/>
      <File name="fmu_util.c"/>
      <File name="hysteresis.c"/>
      <File name="model_vars.c"/>
    </SourceFiles>
  </CoSimulation>
  <UnitDefinitions>
    <Unit name="1"/>
    <Unit name="A"><BaseUnit A="1"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/><DisplayUnit name="deg" factor="57.29577951308232"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusWarning" description="Warnings"/>
    <Category name="logStatusError" description="Errors"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="0.1" stepSize="1e-4"/>
  <ModelVariables>
    <ScalarVariable name="phase_current[1]" valueReference="0" causality="input" variability="continuous" description="Measured current of phase 1">
      <Real unit="A" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="phase_current[2]" valueReference="1" causality="input" variability="continuous" description="Measured current of phase 2">
      <Real unit="A" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="phase_current[3]" valueReference="2" causality="input" variability="continuous" description="Measured current of phase 3">
      <Real unit="A" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="rotor_angle" valueReference="3" causality="input" variability="continuous" description="Measured mechanical rotor angle">
      <Real unit="rad" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="gate[1]" valueReference="4" causality="output" variability="continuous" description="Converter command of phase 1: +1, 0 or -1">
      <Real unit="1"/>
    </ScalarVariable>
    <ScalarVariable name="gate[2]" valueReference="5" causality="output" variability="continuous" description="Converter command of phase 2: +1, 0 or -1">
      <Real unit="1"/>
    </ScalarVariable>
    <ScalarVariable name="gate[3]" valueReference="6" causality="output" variability="continuous" description="Converter command of phase 3: +1, 0 or -1">
      <Real unit="1"/>
    </ScalarVariable>
    <ScalarVariable name="current_ref" valueReference="7" causality="parameter" variability="fixed" initial="exact" description="Current reference">
      <Real unit="A" start="6"/>
    </ScalarVariable>
    <ScalarVariable name="band" valueReference="8" causality="parameter" variability="fixed" initial="exact" description="Half width of the current hysteresis band">
      <Real unit="A" start="0.2"/>
    </ScalarVariable>
    <ScalarVariable name="angle_on" valueReference="9" causality="parameter" variability="fixed" initial="exact" description="Turn-on angle after the unaligned position">
      <Real unit="rad" displayUnit="deg" start="0.03490658503988659"/>
    </ScalarVariable>
    <ScalarVariable name="angle_off" valueReference="10" causality="parameter" variability="fixed" initial="exact" description="Turn-off angle after the unaligned position">
      <Real unit="rad" displayUnit="deg" start="0.29670597283903605"/>
    </ScalarVariable>
    <ScalarVariable name="stroke" valueReference="11" causality="parameter" variability="fixed" initial="exact" description="Angle between the unaligned positions of successive phases">
      <Real unit="rad" displayUnit="deg" start="0.2617993877991494"/>
    </ScalarVariable>
    <ScalarVariable name="rotor_pitch" valueReference="12" causality="parameter" variability="fixed" initial="exact" description="Rotor pole pitch">
      <Real unit="rad" displayUnit="deg" start="0.7853981633974483"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="5" dependencies=""/>
      <Unknown index="6" dependencies=""/>
      <Unknown index="7" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="5"/>
      <Unknown index="6"/>
      <Unknown index="7"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
