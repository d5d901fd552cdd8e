<?xml version="1.0" encoding="UTF-8"?>
<!-- Fault: a test FMU that fails on purpose at a given step, returning fmi2Error or fmi2Fatal, or
     crashing its process (tests/test_master_faults.py). Otherwise it behaves like Probe. -->
<fmiModelDescription
  fmiVersion="2.0"
  modelName="Fault"
  guid="{0b7c3f52-9d3e-4e8a-b1f4-6a2d5c8e9f01}"
  description="Holds its input over a step; fails on purpose at step fault_step"
  author="srm-cosim developers"
  version="0.1.0"
  generationTool="srm-cosim build_scripts"
  variableNamingConvention="structured"
  numberOfEventIndicators="0">
  <CoSimulation
    modelIdentifier="Fault"
    canHandleVariableCommunicationStepSize="true"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true">
    <SourceFiles>
      <File name="fmi2_cs.c"/>
      <File name="fmu_util.c"/>
      <File name="fault.c"/>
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
    <ScalarVariable name="steps" valueReference="1000" causality="output" variability="discrete" description="Steps taken">
      <Integer/>
    </ScalarVariable>
    <ScalarVariable name="fault_step" valueReference="1001" causality="parameter" variability="fixed" initial="exact" description="The step (0-based) that fails; -1: none">
      <Integer start="-1"/>
    </ScalarVariable>
    <ScalarVariable name="fault_kind" valueReference="1002" causality="parameter" variability="fixed" initial="exact" description="How it fails: 0 not at all, 1 fmi2Error, 2 fmi2Fatal, 3 a segmentation fault">
      <Integer start="1"/>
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
