<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="DiscreteGain" guid="{0c4a7e21-93d5-4b8f-a6e2-5d1f0b9c3e74}"
  generationTool="wmr-cosim tests (hand-written C)" numberOfEventIndicators="0" variableNamingConvention="flat">
  <ModelExchange modelIdentifier="discrete_gain" completedIntegratorStepNotNeeded="true"/>
  <DefaultExperiment startTime="0" stopTime="4" stepSize="0.01"/>
  <ModelVariables>
    <ScalarVariable name="g" valueReference="0" causality="input" variability="discrete"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="1" causality="output" variability="discrete"><Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="2"/></Outputs>
    <InitialUnknowns><Unknown index="2"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
