<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="DiscreteIO" instantiationToken="{5f1e2c3a-7b8d-4e9f-a0b1-c2d3e4f5a6b7}"
  generationTool="wmr-cosim tests (hand-written C)" variableNamingConvention="flat">
  <ModelExchange modelIdentifier="discrete_io3" needsCompletedIntegratorStep="false"/>
  <TypeDefinitions>
    <EnumerationType name="Mode"><Item name="off" value="1"/><Item name="on" value="2"/></EnumerationType>
  </TypeDefinitions>
  <DefaultExperiment startTime="0" stopTime="4" stepSize="0.01"/>
  <ModelVariables>
    <Float64 name="time" valueReference="999" causality="independent" variability="continuous"/>
    <Float32 name="k" valueReference="0" causality="input" variability="continuous" start="1"/>
    <Float64 name="y" valueReference="1" causality="output" variability="continuous"/>
    <Int32 name="n_in" valueReference="100" causality="input" variability="discrete" start="0"/>
    <Int32 name="doubled" valueReference="101" causality="output" variability="discrete"/>
    <Enumeration name="mode" declaredType="Mode" valueReference="102" causality="output" variability="discrete"/>
    <Boolean name="on" valueReference="200" causality="input" variability="discrete" start="false"/>
    <Boolean name="flag" valueReference="201" causality="output" variability="discrete"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="1"/>
    <Output valueReference="101"/>
    <Output valueReference="102"/>
    <Output valueReference="201"/>
    <InitialUnknown valueReference="1"/>
    <InitialUnknown valueReference="101"/>
    <InitialUnknown valueReference="102"/>
    <InitialUnknown valueReference="201"/>
  </ModelStructure>
</fmiModelDescription>
