<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Robertson" instantiationToken="{4e8a2c61-0b7d-4f93-a5e2-c19d6b3f8a07}"
  description="Robertson's chemical kinetics (stiff test FMU)"
  generationTool="wmr-cosim tests (hand-written C)" variableNamingConvention="flat">
  <ModelExchange modelIdentifier="robertson3" needsCompletedIntegratorStep="false"/>
  <UnitDefinitions>
    <Unit name="1"/>
    <Unit name="1/s"><BaseUnit s="-1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="100000" stepSize="100" tolerance="1e-6"/>
  <ModelVariables>
    <Float64 name="time" valueReference="999" causality="independent" variability="continuous"/>
    <Float64 name="y1" valueReference="0" description="Mole fraction of species A" causality="output" variability="continuous" initial="exact" start="1" unit="1"/>
    <Float64 name="y2" valueReference="1" description="Mole fraction of species B (the fast intermediate)" causality="output" variability="continuous" initial="exact" start="0" unit="1" nominal="1e-5"/>
    <Float64 name="y3" valueReference="2" description="Mole fraction of species C" causality="output" variability="continuous" initial="exact" start="0" unit="1"/>
    <Float64 name="der(y1)" valueReference="3" causality="local" variability="continuous" derivative="0" unit="1/s"/>
    <Float64 name="der(y2)" valueReference="4" causality="local" variability="continuous" derivative="1" unit="1/s"/>
    <Float64 name="der(y3)" valueReference="5" causality="local" variability="continuous" derivative="2" unit="1/s"/>
    <Float64 name="k1" valueReference="6" description="Rate constant of A -> B" causality="parameter" variability="fixed" start="0.04" unit="1/s"/>
    <Float64 name="k2" valueReference="7" description="Rate constant of B + B -> C + B" causality="parameter" variability="fixed" start="3e7" unit="1/s"/>
    <Float64 name="k3" valueReference="8" description="Rate constant of B + C -> A + C" causality="parameter" variability="fixed" start="1e4" unit="1/s"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="0"/>
    <Output valueReference="1"/>
    <Output valueReference="2"/>
    <ContinuousStateDerivative valueReference="3"/>
    <ContinuousStateDerivative valueReference="4"/>
    <ContinuousStateDerivative valueReference="5"/>
    <InitialUnknown valueReference="3"/>
    <InitialUnknown valueReference="4"/>
    <InitialUnknown valueReference="5"/>
  </ModelStructure>
</fmiModelDescription>
