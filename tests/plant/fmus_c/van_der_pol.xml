<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="VanDerPol" guid="{b1d5c0e2-6a3f-4c8e-9d27-5f0a1e3b7c41}"
  description="Van der Pol oscillator with mu = 1000 (stiff test FMU)"
  generationTool="wmr-cosim tests (hand-written C)" numberOfEventIndicators="0" variableNamingConvention="flat">
  <ModelExchange modelIdentifier="van_der_pol" completedIntegratorStepNotNeeded="true"/>
  <UnitDefinitions>
    <Unit name="1/s"><BaseUnit s="-1"/></Unit>
    <Unit name="1/s2"><BaseUnit s="-2"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="3000" stepSize="3" tolerance="1e-6"/>
  <ModelVariables>
    <ScalarVariable name="x1" valueReference="0" description="Oscillator coordinate" causality="output" variability="continuous" initial="exact"><Real start="2"/></ScalarVariable>
    <ScalarVariable name="x2" valueReference="1" description="Rate of the oscillator coordinate, der(x1)" causality="output" variability="continuous" initial="exact"><Real start="0" unit="1/s"/></ScalarVariable>
    <ScalarVariable name="der(x1)" valueReference="2" causality="local" variability="continuous"><Real derivative="1" unit="1/s"/></ScalarVariable>
    <ScalarVariable name="der(x2)" valueReference="3" causality="local" variability="continuous"><Real derivative="2" unit="1/s2"/></ScalarVariable>
    <ScalarVariable name="mu" valueReference="4" description="Strength of the nonlinear damping" causality="parameter" variability="fixed" initial="exact"><Real start="1000" unit="1/s"/></ScalarVariable>
    <ScalarVariable name="omega0" valueReference="5" description="Angular frequency of the undamped oscillator" causality="parameter" variability="fixed" initial="exact"><Real start="1" unit="rad/s"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="1"/><Unknown index="2"/></Outputs>
    <Derivatives><Unknown index="3"/><Unknown index="4"/></Derivatives>
    <InitialUnknowns><Unknown index="3"/><Unknown index="4"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
