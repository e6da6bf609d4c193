<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="BouncingBall" instantiationToken="{8c4e810f-3df3-4a00-8276-176fa3c9f000}"
  generationTool="wmr-cosim tests (hand-written C)" variableNamingConvention="flat">
  <ModelExchange modelIdentifier="bouncing_ball3" needsCompletedIntegratorStep="false"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="3" stepSize="0.001"/>
  <ModelVariables>
    <Float64 name="time" valueReference="999" causality="independent" variability="continuous"/>
    <Float64 name="h" valueReference="0" causality="output" variability="continuous" initial="exact" start="1" unit="m"/>
    <Float64 name="v" valueReference="1" causality="output" variability="continuous" initial="exact" start="0" unit="m/s"/>
    <Float64 name="der(h)" valueReference="2" causality="local" variability="continuous" derivative="0"/>
    <Float64 name="der(v)" valueReference="3" causality="local" variability="continuous" derivative="1"/>
    <Float64 name="g" valueReference="4" causality="parameter" variability="fixed" start="9.81"/>
    <Float64 name="e" valueReference="5" causality="parameter" variability="tunable" start="0.8"/>
    <Float64 name="fail_time" valueReference="6" causality="parameter" variability="fixed" start="1e30"/>
    <Float32 name="h_f32" valueReference="7" causality="output" variability="continuous" unit="m"/>
    <Int32 name="bounces" valueReference="100" causality="output" variability="discrete" initial="exact" start="0"/>
    <Int32 name="max_bounces" valueReference="101" causality="parameter" variability="fixed" start="1000000"/>
    <Boolean name="falling" valueReference="200" causality="output" variability="discrete"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="0"/>
    <Output valueReference="1"/>
    <Output valueReference="7"/>
    <Output valueReference="100"/>
    <Output valueReference="200"/>
    <ContinuousStateDerivative valueReference="2"/>
    <ContinuousStateDerivative valueReference="3"/>
    <InitialUnknown valueReference="7"/>
    <InitialUnknown valueReference="200"/>
    <InitialUnknown valueReference="2"/>
    <InitialUnknown valueReference="3"/>
    <EventIndicator valueReference="0"/>
  </ModelStructure>
</fmiModelDescription>
