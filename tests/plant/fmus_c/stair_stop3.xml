<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="StairStop" instantiationToken="{b41d6e93-8a2f-4c57-9e10-3d5f7a9c1e28}"
  generationTool="wmr-cosim tests (hand-written C)" variableNamingConvention="flat">
  <ModelExchange modelIdentifier="stair_stop3" needsCompletedIntegratorStep="false"/>
  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.02"/>
  <ModelVariables>
    <Float64 name="time" valueReference="999" causality="independent" variability="continuous"/>
    <Float64 name="s" valueReference="0" causality="output" variability="continuous" initial="exact" start="0"/>
    <Float64 name="der(s)" valueReference="1" causality="local" variability="continuous" derivative="0"/>
    <Int32 name="counter" valueReference="100" causality="output" variability="discrete" initial="exact" start="1"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="0"/>
    <Output valueReference="100"/>
    <ContinuousStateDerivative valueReference="1"/>
    <InitialUnknown valueReference="1"/>
  </ModelStructure>
</fmiModelDescription>
