<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Robertson" guid="{4e8a2c61-0b7d-4f93-a5e2-c19d6b3f8a07}"
  description="Robertson's chemical kinetics (stiff test FMU)"
  generationTool="wmr-cosim tests (hand-written C)" numberOfEventIndicators="0" variableNamingConvention="flat">
  <ModelExchange modelIdentifier="robertson" completedIntegratorStepNotNeeded="true"/>
  <UnitDefinitions>
    <Unit name="1"/>
    <Unit name="1/s"><BaseUnit s="-1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="100000" stepSize="100" tolerance="1e-6"/>
  <ModelVariables>
    <ScalarVariable name="y1" valueReference="0" description="Mole fraction of species A" causality="output" variability="continuous" initial="exact"><Real start="1" unit="1"/></ScalarVariable>
    <ScalarVariable name="y2" valueReference="1" description="Mole fraction of species B (the fast intermediate)" causality="output" variability="continuous" initial="exact"><Real start="0" unit="1" nominal="1e-5"/></ScalarVariable>
    <ScalarVariable name="y3" valueReference="2" description="Mole fraction of species C" causality="output" variability="continuous" initial="exact"><Real start="0" unit="1"/></ScalarVariable>
    <ScalarVariable name="der(y1)" valueReference="3" causality="local" variability="continuous"><Real derivative="1" unit="1/s"/></ScalarVariable>
    <ScalarVariable name="der(y2)" valueReference="4" causality="local" variability="continuous"><Real derivative="2" unit="1/s"/></ScalarVariable>
    <ScalarVariable name="der(y3)" valueReference="5" causality="local" variability="continuous"><Real derivative="3" unit="1/s"/></ScalarVariable>
    <ScalarVariable name="k1" valueReference="6" description="Rate constant of A -> B" causality="parameter" variability="fixed" initial="exact"><Real start="0.04" unit="1/s"/></ScalarVariable>
    <ScalarVariable name="k2" valueReference="7" description="Rate constant of B + B -> C + B" causality="parameter" variability="fixed" initial="exact"><Real start="3e7" unit="1/s"/></ScalarVariable>
    <ScalarVariable name="k3" valueReference="8" description="Rate constant of B + C -> A + C" causality="parameter" variability="fixed" initial="exact"><Real start="1e4" unit="1/s"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="1"/><Unknown index="2"/><Unknown index="3"/></Outputs>
    <Derivatives><Unknown index="4"/><Unknown index="5"/><Unknown index="6"/></Derivatives>
    <InitialUnknowns><Unknown index="4"/><Unknown index="5"/><Unknown index="6"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
