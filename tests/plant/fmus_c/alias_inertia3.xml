<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="AliasInertia" instantiationToken="{6a1f7c2e-41b3-4d8a-9e65-0c7d2b3f4a10}"
  generationTool="wmr-cosim tests (hand-written C)" variableNamingConvention="structured">
  <ModelExchange modelIdentifier="alias_inertia3" needsCompletedIntegratorStep="false"/>
  <UnitDefinitions>
    <Unit name="rad"><BaseUnit rad="1"/><DisplayUnit name="deg" factor="57.29577951308232"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/><DisplayUnit name="rpm" factor="9.549296585513721"/></Unit>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="kg.m2"><BaseUnit kg="1" m="2"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="4" stepSize="0.01"/>
  <ModelVariables>
    <Float64 name="time" valueReference="999" causality="independent" variability="continuous"/>
    <Float64 name="phi" valueReference="0" causality="output" variability="continuous" initial="exact" start="0" unit="rad">
      <Alias name="J1.phi" description="the inertia's angle" displayUnit="deg"/>
      <Alias name="clutch1.flange_a.phi"/>
    </Float64>
    <Float64 name="w" valueReference="1" causality="output" variability="continuous" initial="exact" start="0" unit="rad/s">
      <Alias name="J1.w" displayUnit="rpm"/>
    </Float64>
    <Float64 name="der(phi)" valueReference="2" causality="local" variability="continuous" derivative="0" unit="rad/s"/>
    <Float64 name="der(w)" valueReference="3" causality="local" variability="continuous" derivative="1">
      <Alias name="J1.a"/>
    </Float64>
    <Float64 name="tau" valueReference="4" causality="input" variability="continuous" start="0" unit="N.m">
      <Alias name="J1.flange_a.tau"/>
    </Float64>
    <Float64 name="J" valueReference="5" causality="parameter" variability="fixed" start="1" unit="kg.m2">
      <Alias name="J1.J"/>
    </Float64>
    <Float64 name="d" valueReference="6" causality="parameter" variability="fixed" start="0.5"/>
    <Float64 name="L" valueReference="7" causality="output" variability="continuous"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="0"/>
    <Output valueReference="1"/>
    <Output valueReference="7"/>
    <ContinuousStateDerivative valueReference="2"/>
    <ContinuousStateDerivative valueReference="3"/>
    <InitialUnknown valueReference="2"/>
    <InitialUnknown valueReference="3"/>
    <InitialUnknown valueReference="7"/>
  </ModelStructure>
</fmiModelDescription>
