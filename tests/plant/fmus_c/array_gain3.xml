<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="ArrayGain" instantiationToken="{9d3b5a71-2c4e-4f6a-8b1d-7e0c9a2f3b45}"
  generationTool="wmr-cosim tests (hand-written C)" variableNamingConvention="flat">
  <ModelExchange modelIdentifier="array_gain3" needsCompletedIntegratorStep="false"/>
  <DefaultExperiment startTime="0" stopTime="3" stepSize="0.01"/>
  <ModelVariables>
    <Float64 name="time" valueReference="999" causality="independent" variability="continuous"/>
    <UInt64 name="n" valueReference="100" causality="structuralParameter" variability="fixed" start="2"/>
    <Float64 name="x" valueReference="500" causality="output" variability="continuous" initial="exact" start="1 -1">
      <Dimension valueReference="100"/>
    </Float64>
    <Float64 name="der(x)" valueReference="501" causality="local" variability="continuous" derivative="500">
      <Dimension valueReference="100"/>
    </Float64>
    <Float64 name="u" valueReference="502" causality="input" variability="continuous" start="1 2 4">
      <Dimension start="3"/>
    </Float64>
    <Float64 name="k" valueReference="503" causality="parameter" variability="fixed" start="1 2">
      <Dimension valueReference="100"/>
    </Float64>
    <Float64 name="Y" valueReference="504" causality="output" variability="continuous">
      <Dimension valueReference="100"/>
      <Dimension start="3"/>
    </Float64>
    <Float64 name="total" valueReference="15" causality="output" variability="continuous"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="500"/>
    <Output valueReference="504"/>
    <Output valueReference="15"/>
    <ContinuousStateDerivative valueReference="501"/>
    <InitialUnknown valueReference="501"/>
    <InitialUnknown valueReference="504"/>
    <InitialUnknown valueReference="15"/>
  </ModelStructure>
</fmiModelDescription>
