<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="StringIO" guid="{2e8c4b6d-5f1a-4c3e-b7d9-0a6e8f2c4d13}"
  generationTool="wmr-cosim tests (hand-written C)" numberOfEventIndicators="0" variableNamingConvention="flat">
  <ModelExchange modelIdentifier="string_io" completedIntegratorStepNotNeeded="true"/>
  <DefaultExperiment startTime="0" stopTime="2" stepSize="0.01"/>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="s" valueReference="0" causality="output" variability="continuous" initial="exact"><Real start="0"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="der(s)" valueReference="1" causality="local" variability="continuous"><Real derivative="1"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="u" valueReference="2" causality="input" variability="continuous"><Real start="1"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="y" valueReference="3" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="label_len" valueReference="0" causality="output" variability="discrete" initial="calculated"><Integer/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="prefix_len" valueReference="1" causality="output" variability="discrete" initial="calculated"><Integer/></ScalarVariable>
    <!-- 7 --><ScalarVariable name="label" valueReference="0" causality="input" variability="discrete"><String start="wheel"/></ScalarVariable>
    <!-- 8 --><ScalarVariable name="prefix" valueReference="1" causality="parameter" variability="fixed" initial="exact"><String start="robot"/></ScalarVariable>
    <!-- 9 --><ScalarVariable name="tag" valueReference="2" causality="output" variability="discrete" initial="calculated"><String/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="1"/><Unknown index="4"/><Unknown index="5"/><Unknown index="6"/><Unknown index="9"/></Outputs>
    <Derivatives><Unknown index="2"/></Derivatives>
    <InitialUnknowns><Unknown index="2"/><Unknown index="4"/><Unknown index="5"/><Unknown index="6"/><Unknown index="9"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
