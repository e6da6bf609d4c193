<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="WallRobot" guid="{3b7e5d2a-9c41-4f0e-8a6d-1e2f3a4b5c6d}"
  generationTool="wmr-cosim tests (hand-written C)" numberOfEventIndicators="1" variableNamingConvention="flat">
  <ModelExchange modelIdentifier="wall_robot" completedIntegratorStepNotNeeded="true"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.01"/>
  <ModelVariables>
    <ScalarVariable name="x" valueReference="0" causality="output" variability="continuous" initial="exact"><Real start="0" unit="m"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="1" causality="output" variability="continuous" initial="exact"><Real start="0" unit="m"/></ScalarVariable>
    <ScalarVariable name="theta" valueReference="2" causality="output" variability="continuous" initial="exact"><Real start="0" unit="rad"/></ScalarVariable>
    <ScalarVariable name="der(x)" valueReference="3" causality="local" variability="continuous"><Real derivative="1"/></ScalarVariable>
    <ScalarVariable name="der(y)" valueReference="4" causality="local" variability="continuous"><Real derivative="2"/></ScalarVariable>
    <ScalarVariable name="der(theta)" valueReference="5" causality="local" variability="continuous"><Real derivative="3"/></ScalarVariable>
    <ScalarVariable name="v" valueReference="6" causality="input" variability="continuous"><Real start="0" unit="m/s"/></ScalarVariable>
    <ScalarVariable name="omega" valueReference="7" causality="input" variability="continuous"><Real start="0" unit="rad/s"/></ScalarVariable>
    <ScalarVariable name="wall" valueReference="8" causality="parameter" variability="fixed" initial="exact"><Real start="-0.5" unit="m"/></ScalarVariable>
    <ScalarVariable name="crossings" valueReference="0" causality="output" variability="discrete" initial="exact"><Integer start="0"/></ScalarVariable>
    <ScalarVariable name="right_of_wall" valueReference="0" causality="local" variability="discrete" initial="exact"><Boolean start="true"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="1"/><Unknown index="2"/><Unknown index="3"/><Unknown index="10"/></Outputs>
    <Derivatives><Unknown index="4"/><Unknown index="5"/><Unknown index="6"/></Derivatives>
    <InitialUnknowns><Unknown index="4"/><Unknown index="5"/><Unknown index="6"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
