<?xml version="1.0" encoding="UTF-8"?>
<!-- Fault: a test FMU that misbehaves on purpose at a given step: it returns fmi2Error, fmi2Fatal
     or fmi2Discard, crashes its process, hangs, outputs NaN, floods the logger or grows its memory
     (tests/test_master_faults.py, tests/test_misbehaving_fmus.py). Otherwise it behaves like Probe. -->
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
    <ScalarVariable name="fault_step" valueReference="1001" causality="parameter" variability="fixed" initial="exact" description="The step (0-based) that fails; -1: none; -2: fmi2ExitInitializationMode">
      <Integer start="-1"/>
    </ScalarVariable>
    <ScalarVariable name="fault_kind" valueReference="1002" causality="parameter" variability="fixed" initial="exact" description="How it fails: 0 not at all, 1 fmi2Error, 2 fmi2Fatal, 3 a segmentation fault, 4 a hang, 5 y NaN, 6 fmi2Discard, 7 a log flood, 8 memory growth">
      <Integer start="1"/>
    </ScalarVariable>
    <ScalarVariable name="fault_amount" valueReference="1003" causality="parameter" variability="fixed" initial="exact" description="Log lines per step (fault_kind 7) or MB per step (fault_kind 8)">
      <Integer start="1000"/>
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
