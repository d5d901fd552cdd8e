<?xml version="1.0" encoding="UTF-8"?>
<!-- Probe: a trivial test FMU with a known answer for the master's coupling tests. During a step
     it holds its input u; at the end of the step y is the u it held and clock is the time. -->
<fmiModelDescription
  fmiVersion="2.0"
  modelName="Probe"
  guid="{6f1d1c1e-2b1a-4c55-9a57-0c4c1f3e7a10}"
  description="Holds its input over a step and reports it, with the step's end time"
  author="srm-cosim developers"
  version="0.1.0"
  generationTool="srm-cosim build_scripts"
  variableNamingConvention="structured"
  numberOfEventIndicators="0">
  <CoSimulation
    modelIdentifier="Probe"
    canHandleVariableCommunicationStepSize="true"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true">
    <SourceFiles>
      <File name="fmi2_cs.c"/>
      <File name="fmu_util.c"/>
      <File name="probe.c"/>
      <File name="model_vars.c"/>
    </SourceFiles>
  </CoSimulation>
  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusWarning" description="Warnings"/>
    <Category name="logStatusError" description="Errors"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="1e-4"/>
  <ModelVariables>
    <ScalarVariable name="u" valueReference="0" causality="input" variability="continuous" description="Input, held over each step">
      <Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="y" valueReference="1" causality="output" variability="continuous" description="The input held during the last step">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="clock" valueReference="2" causality="output" variability="continuous" description="Time at the end of the last step">
      <Real unit="s"/>
    </ScalarVariable>
    <ScalarVariable name="t_start" valueReference="3" causality="output" variability="continuous" description="Communication point the last step was called with">
      <Real unit="s"/>
    </ScalarVariable>
    <ScalarVariable name="fail_at" valueReference="4" causality="parameter" variability="fixed" initial="exact" description="A step starting at or after this time fails with fmi2Error">
      <Real unit="s" start="1e30"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies=""/>
      <Unknown index="3" dependencies=""/>
      <Unknown index="4" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="2"/>
      <Unknown index="3"/>
      <Unknown index="4"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
