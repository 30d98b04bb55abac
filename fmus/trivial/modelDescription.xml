<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="Trivial"
  guid="{6f0c2a51-7e1b-4d3e-9a59-1b7f8c2d0a01}"
  version="0.1.0"
  description="One Real input copied to one Real output each step: baseline for FMU call overhead"
  generationTool="rss6 (hand-written, fmus/common adaptor)"
  variableNamingConvention="structured"
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier="Trivial"
    canHandleVariableCommunicationStepSize="true"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="false"
    canSerializeFMUstate="false"/>

  <UnitDefinitions>
    <Unit name="1"/>
  </UnitDefinitions>

  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.002"/>

  <ModelVariables>
    <!-- index 1 -->
    <ScalarVariable name="u" valueReference="1" causality="input" variability="continuous"
                    description="Input signal, copied to y at the end of each step">
      <Real unit="1" start="0"/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="y" valueReference="2" causality="output" variability="discrete"
                    initial="calculated" description="Output: the input u at the last step">
      <Real unit="1"/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="2" dependencies=""/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
