<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="StringIO" instantiationToken="{2e8c4b6d-5f1a-4c3e-b7d9-0a6e8f2c4d13}"
  generationTool="wmr-cosim tests (hand-written C)" variableNamingConvention="flat">
  <ModelExchange modelIdentifier="string_io3" needsCompletedIntegratorStep="false"/>
  <DefaultExperiment startTime="0" stopTime="2" stepSize="0.01"/>
  <ModelVariables>
    <Float64 name="time" valueReference="999" causality="independent" variability="continuous"/>
    <Float64 name="s" valueReference="0" causality="output" variability="continuous" initial="exact" start="0"/>
    <Float64 name="der(s)" valueReference="1" causality="local" variability="continuous" derivative="0"/>
    <Float64 name="u" valueReference="2" causality="input" variability="continuous" start="1"/>
    <Float64 name="y" valueReference="3" causality="output" variability="continuous"/>
    <Int32 name="label_len" valueReference="100" causality="output" variability="discrete"/>
    <Int32 name="prefix_len" valueReference="101" causality="output" variability="discrete"/>
    <Int32 name="key_sum" valueReference="102" causality="output" variability="discrete"/>
    <String name="label" valueReference="300" causality="input" variability="discrete"><Start value="wheel"/></String>
    <String name="prefix" valueReference="301" causality="parameter" variability="fixed"><Start value="robot"/></String>
    <String name="tag" valueReference="302" causality="output" variability="discrete"/>
    <Binary name="key" valueReference="400" causality="parameter" variability="fixed"><Start value="0a0b0c"/></Binary>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="0"/>
    <Output valueReference="3"/>
    <Output valueReference="100"/>
    <Output valueReference="101"/>
    <Output valueReference="102"/>
    <Output valueReference="302"/>
    <ContinuousStateDerivative valueReference="1"/>
    <InitialUnknown valueReference="1"/>
    <InitialUnknown valueReference="3"/>
    <InitialUnknown valueReference="100"/>
    <InitialUnknown valueReference="101"/>
    <InitialUnknown valueReference="102"/>
    <InitialUnknown valueReference="302"/>
  </ModelStructure>
</fmiModelDescription>
