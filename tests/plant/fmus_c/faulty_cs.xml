<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="FaultyCS" guid="{6a1f4c2e-26f0-4b8e-9d3a-fa0175c0ffee}"
  generationTool="wmr-cosim tests (hand-written C)" numberOfEventIndicators="0" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="faulty" canHandleVariableCommunicationStepSize="true"/>
  <DefaultExperiment startTime="0" stopTime="2" stepSize="0.01"/>
  <ModelVariables>
    <ScalarVariable name="x" valueReference="0" causality="output" variability="continuous" initial="exact"><Real start="0" unit="m"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="1" causality="output" variability="continuous" initial="exact"><Real start="0" unit="m"/></ScalarVariable>
    <ScalarVariable name="theta" valueReference="2" causality="output" variability="continuous" initial="exact"><Real start="0" unit="rad"/></ScalarVariable>
    <ScalarVariable name="v" valueReference="3" causality="input" variability="continuous"><Real start="0" unit="m/s"/></ScalarVariable>
    <ScalarVariable name="omega" valueReference="4" causality="input" variability="continuous"><Real start="0" unit="rad/s"/></ScalarVariable>
    <ScalarVariable name="der(x)" valueReference="5" causality="local" variability="continuous"><Real derivative="1"/></ScalarVariable>
    <ScalarVariable name="der(y)" valueReference="6" causality="local" variability="continuous"><Real derivative="2"/></ScalarVariable>
    <ScalarVariable name="der(theta)" valueReference="7" causality="local" variability="continuous"><Real derivative="3"/></ScalarVariable>
    <ScalarVariable name="t_fault" valueReference="8" causality="parameter" variability="fixed" initial="exact"><Real start="0.3" unit="s"/></ScalarVariable>
    <ScalarVariable name="fault" valueReference="0" causality="parameter" variability="fixed" initial="exact"><Integer start="0"/></ScalarVariable>
    <ScalarVariable name="where" valueReference="1" causality="parameter" variability="fixed" initial="exact"><Integer start="1"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="1"/><Unknown index="2"/><Unknown index="3"/></Outputs>
    <Derivatives><Unknown index="6"/><Unknown index="7"/><Unknown index="8"/></Derivatives>
    <InitialUnknowns><Unknown index="6"/><Unknown index="7"/><Unknown index="8"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
