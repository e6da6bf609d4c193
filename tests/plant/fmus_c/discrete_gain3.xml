<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="DiscreteGain" instantiationToken="{0c4a7e21-93d5-4b8f-a6e2-5d1f0b9c3e74}"
  generationTool="wmr-cosim tests (hand-written C)" variableNamingConvention="flat">
  <ModelExchange modelIdentifier="discrete_gain3" needsCompletedIntegratorStep="false"/>
  <DefaultExperiment startTime="0" stopTime="4" stepSize="0.01"/>
  <ModelVariables>
    <Float64 name="time" valueReference="999" causality="independent" variability="continuous"/>
    <Float64 name="g" valueReference="0" causality="input" variability="discrete" start="1"/>
    <Float64 name="y" valueReference="1" causality="output" variability="discrete"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="1"/>
    <InitialUnknown valueReference="1"/>
  </ModelStructure>
</fmiModelDescription>
