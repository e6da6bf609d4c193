<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="DiscreteIO" guid="{5f1e2c3a-7b8d-4e9f-a0b1-c2d3e4f5a6b7}"
  generationTool="wmr-cosim tests (hand-written C)" numberOfEventIndicators="0" variableNamingConvention="flat">
  <ModelExchange modelIdentifier="discrete_io" completedIntegratorStepNotNeeded="true"/>
  <TypeDefinitions>
    <SimpleType name="Mode"><Enumeration><Item name="off" value="1"/><Item name="on" value="2"/></Enumeration></SimpleType>
  </TypeDefinitions>
  <DefaultExperiment startTime="0" stopTime="4" stepSize="0.01"/>
  <ModelVariables>
    <ScalarVariable name="k" valueReference="0" causality="input" variability="continuous"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="1" causality="output" variability="continuous"><Real/></ScalarVariable>
    <ScalarVariable name="n_in" valueReference="0" causality="input" variability="discrete"><Integer start="0"/></ScalarVariable>
    <ScalarVariable name="doubled" valueReference="1" causality="output" variability="discrete"><Integer/></ScalarVariable>
    <ScalarVariable name="mode" valueReference="2" causality="output" variability="discrete"><Enumeration declaredType="Mode"/></ScalarVariable>
    <ScalarVariable name="on" valueReference="0" causality="input" variability="discrete"><Boolean start="false"/></ScalarVariable>
    <ScalarVariable name="flag" valueReference="1" causality="output" variability="discrete"><Boolean/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="2"/><Unknown index="4"/><Unknown index="5"/><Unknown index="7"/></Outputs>
    <InitialUnknowns><Unknown index="2"/><Unknown index="4"/><Unknown index="5"/><Unknown index="7"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
