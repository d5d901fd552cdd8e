<?xml version="1.0" encoding="UTF-8"?>
<!-- AngleProbe: a trivial test FMU for the master's unit conversions. Its inputs are declared in
     units of its own, deg and degC (an offset unit); during a step it holds them, and at the end
     of the step it reports what it held, so a test sees the values the master converted. -->
<fmiModelDescription
  fmiVersion="2.0"
  modelName="AngleProbe"
  guid="{3b0f7d52-5c1e-4e8a-9d36-2a4f6c81b7e4}"
  description="Reports the angle and temperature it was given, in the units it declares"
  author="srm-cosim developers"
  version="0.1.0"
  generationTool="srm-cosim build_scripts"
  variableNamingConvention="structured"
  numberOfEventIndicators="0">
  <CoSimulation
    modelIdentifier="AngleProbe"
    canHandleVariableCommunicationStepSize="true"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true">
    <SourceFiles>
      <File name="fmi2_cs.c"/>
      <File name="fmu_util.c"/>
      <File name="angle_probe.c"/>
      <File name="model_vars.c"/>
    </SourceFiles>
  </CoSimulation>
  <UnitDefinitions>
    <Unit name="deg"><BaseUnit rad="1" factor="0.017453292519943295"/></Unit>
    <Unit name="degC"><BaseUnit K="1" offset="273.15"/></Unit>
    <Unit name="K"><BaseUnit K="1"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusWarning" description="Warnings"/>
    <Category name="logStatusError" description="Errors"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="1e-4"/>
  <ModelVariables>
    <ScalarVariable name="rotor_angle" valueReference="0" causality="input" variability="continuous" description="Mechanical rotor angle, held over each step">
      <Real unit="deg" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="temperature" valueReference="1" causality="input" variability="continuous" description="A temperature, held over each step">
      <Real unit="degC" start="20"/>
    </ScalarVariable>
    <ScalarVariable name="angle_received" valueReference="2" causality="output" variability="continuous" description="The rotor angle held during the last step">
      <Real unit="deg"/>
    </ScalarVariable>
    <ScalarVariable name="temperature_received" valueReference="3" causality="output" variability="continuous" description="The temperature held during the last step">
      <Real unit="degC"/>
    </ScalarVariable>
    <ScalarVariable name="temperature_kelvin" valueReference="4" causality="output" variability="continuous" description="The temperature held during the last step, in kelvin">
      <Real unit="K"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="3" dependencies=""/>
      <Unknown index="4" dependencies=""/>
      <Unknown index="5" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="3"/>
      <Unknown index="4"/>
      <Unknown index="5"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
