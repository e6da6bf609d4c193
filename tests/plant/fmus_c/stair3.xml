<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Stair" instantiationToken="{0d8c2d7e-5b0a-4a57-9d1e-3f6f0c1a5a11}"
  generationTool="wmr-cosim tests (hand-written C)" variableNamingConvention="flat">
  <ModelExchange modelIdentifier="stair3" needsCompletedIntegratorStep="true"/>
  <DefaultExperiment startTime="0" stopTime="4.5" stepSize="0.01"/>
  <ModelVariables>
    <Float64 name="time" valueReference="999" causality="independent" variability="continuous"/>
    <Float64 name="s" valueReference="0" causality="output" variability="continuous" initial="exact" start="0"/>
    <Float64 name="der(s)" valueReference="1" causality="local" variability="continuous" derivative="0"/>
    <Float64 name="y" valueReference="2" causality="output" variability="discrete"/>
    <Int32 name="level" valueReference="100" causality="output" variability="discrete" initial="exact" start="0"/>
    <Boolean name="odd" valueReference="200" causality="output" variability="discrete"/>
    <Boolean name="latched" valueReference="201" causality="output" variability="discrete" initial="exact" start="false"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="0"/>
    <Output valueReference="2"/>
    <Output valueReference="100"/>
    <Output valueReference="200"/>
    <Output valueReference="201"/>
    <ContinuousStateDerivative valueReference="1"/>
    <InitialUnknown valueReference="1"/>
    <InitialUnknown valueReference="2"/>
    <InitialUnknown valueReference="200"/>
  </ModelStructure>
</fmiModelDescription>
