<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="AliasInertia" guid="{6a1f7c2e-41b3-4d8a-9e65-0c7d2b3f4a10}"
  generationTool="wmr-cosim tests (hand-written C)" numberOfEventIndicators="0" variableNamingConvention="structured">
  <ModelExchange modelIdentifier="alias_inertia" completedIntegratorStepNotNeeded="true"/>
  <UnitDefinitions>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="4" stepSize="0.01"/>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="phi" valueReference="0" causality="output" variability="continuous" initial="exact"><Real start="0" unit="rad"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="J1.phi" valueReference="0" causality="output" variability="continuous" initial="exact"><Real start="0" unit="rad"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="w" valueReference="1" causality="output" variability="continuous" initial="exact"><Real start="0" unit="rad/s"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="der(phi)" valueReference="2" causality="local" variability="continuous"><Real derivative="1"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="der(w)" valueReference="3" causality="local" variability="continuous"><Real derivative="3"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="tau" valueReference="4" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
    <!-- 7 --><ScalarVariable name="J1.flange_a.tau" valueReference="4" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
    <!-- 8 --><ScalarVariable name="J" valueReference="5" causality="parameter" variability="fixed" initial="exact"><Real start="1"/></ScalarVariable>
    <!-- 9 --><ScalarVariable name="J1.J" valueReference="5" causality="parameter" variability="fixed" initial="exact"><Real start="1"/></ScalarVariable>
    <!-- 10 --><ScalarVariable name="d" valueReference="6" causality="parameter" variability="fixed" initial="exact"><Real start="0.5"/></ScalarVariable>
    <!-- 11 --><ScalarVariable name="L" valueReference="7" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="1"/><Unknown index="2"/><Unknown index="3"/><Unknown index="11"/></Outputs>
    <Derivatives><Unknown index="4"/><Unknown index="5"/></Derivatives>
    <InitialUnknowns><Unknown index="4"/><Unknown index="5"/><Unknown index="11"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
