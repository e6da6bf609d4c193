<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="ArrayRobot" instantiationToken="{c7a2e9f4-1b6d-4e83-a5c0-8f3d2b7e6a91}"
  generationTool="wmr-cosim tests (hand-written C)" variableNamingConvention="structured">
  <ModelExchange modelIdentifier="array_robot3" needsCompletedIntegratorStep="false"/>
  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.01"/>
  <ModelVariables>
    <Float64 name="time" valueReference="999" causality="independent" variability="continuous"/>
    <Float64 name="q" valueReference="500" causality="output" variability="continuous" initial="exact" start="0 0 0">
      <Dimension start="3"/>
      <Alias name="chassis.pose"/>
    </Float64>
    <Float64 name="der(q)" valueReference="501" causality="local" variability="continuous" derivative="500">
      <Dimension start="3"/>
    </Float64>
    <Float64 name="cmd" valueReference="502" causality="input" variability="continuous" start="0 0">
      <Dimension start="2"/>
      <Alias name="drive.cmd"/>
    </Float64>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="500"/>
    <ContinuousStateDerivative valueReference="501"/>
    <InitialUnknown valueReference="501"/>
  </ModelStructure>
</fmiModelDescription>
