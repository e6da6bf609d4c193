<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="VanDerPol" instantiationToken="{b1d5c0e2-6a3f-4c8e-9d27-5f0a1e3b7c41}"
  description="Van der Pol oscillator with mu = 1000 (stiff test FMU)"
  generationTool="wmr-cosim tests (hand-written C)" variableNamingConvention="flat">
  <ModelExchange modelIdentifier="van_der_pol3" needsCompletedIntegratorStep="false"/>
  <UnitDefinitions>
    <Unit name="1/s"><BaseUnit s="-1"/></Unit>
    <Unit name="1/s2"><BaseUnit s="-2"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="3000" stepSize="3" tolerance="1e-6"/>
  <ModelVariables>
    <Float64 name="time" valueReference="999" causality="independent" variability="continuous"/>
    <Float64 name="x1" valueReference="0" description="Oscillator coordinate" causality="output" variability="continuous" initial="exact" start="2"/>
    <Float64 name="x2" valueReference="1" description="Rate of the oscillator coordinate, der(x1)" causality="output" variability="continuous" initial="exact" start="0" unit="1/s"/>
    <Float64 name="der(x1)" valueReference="2" causality="local" variability="continuous" derivative="0" unit="1/s"/>
    <Float64 name="der(x2)" valueReference="3" causality="local" variability="continuous" derivative="1" unit="1/s2"/>
    <Float64 name="mu" valueReference="4" description="Strength of the nonlinear damping" causality="parameter" variability="fixed" start="1000" unit="1/s"/>
    <Float64 name="omega0" valueReference="5" description="Angular frequency of the undamped oscillator" causality="parameter" variability="fixed" start="1" unit="rad/s"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="0"/>
    <Output valueReference="1"/>
    <ContinuousStateDerivative valueReference="2"/>
    <ContinuousStateDerivative valueReference="3"/>
    <InitialUnknown valueReference="2"/>
    <InitialUnknown valueReference="3"/>
  </ModelStructure>
</fmiModelDescription>
