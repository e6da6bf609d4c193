<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="DiodeBridge" instantiationToken="{9a3f6d18-2c5e-4b07-8e41-d7b0c26a9f53}"
  description="Full-wave diode bridge rectifier, 50 Hz, piecewise-linear diodes (stiff test FMU with state events)"
  generationTool="wmr-cosim tests (hand-written C)" variableNamingConvention="flat">
  <ModelExchange modelIdentifier="diode_bridge3" needsCompletedIntegratorStep="false"/>
  <UnitDefinitions>
    <Unit name="A"><BaseUnit A="1"/></Unit>
    <Unit name="F"><BaseUnit kg="-1" m="-2" s="4" A="2"/></Unit>
    <Unit name="Hz"><BaseUnit s="-1"/></Unit>
    <Unit name="Ohm"><BaseUnit kg="1" m="2" s="-3" A="-2"/></Unit>
    <Unit name="S"><BaseUnit kg="-1" m="-2" s="3" A="2"/></Unit>
    <Unit name="V"><BaseUnit kg="1" m="2" s="-3" A="-1"/></Unit>
    <Unit name="V/s"><BaseUnit kg="1" m="2" s="-4" A="-1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="0.1" stepSize="0.0001" tolerance="1e-6"/>
  <ModelVariables>
    <Float64 name="time" valueReference="999" causality="independent" variability="continuous"/>
    <Float64 name="v_in" valueReference="0" description="Voltage of the bridge's AC input node" causality="output" variability="continuous" initial="exact" start="0" unit="V"/>
    <Float64 name="v_load" valueReference="1" description="Rectified voltage across the load (positive rail minus negative rail)" causality="output" variability="continuous" initial="exact" start="0" unit="V"/>
    <Float64 name="v_neg" valueReference="2" description="Voltage of the negative rail" causality="output" variability="continuous" initial="exact" start="0" unit="V"/>
    <Float64 name="der(v_in)" valueReference="3" causality="local" variability="continuous" derivative="0" unit="V/s"/>
    <Float64 name="der(v_load)" valueReference="4" causality="local" variability="continuous" derivative="1" unit="V/s"/>
    <Float64 name="der(v_neg)" valueReference="5" causality="local" variability="continuous" derivative="2" unit="V/s"/>
    <Float64 name="i_source" valueReference="6" description="Current delivered by the source" causality="output" variability="continuous" unit="A"/>
    <Float64 name="V" valueReference="7" description="Amplitude of the source voltage" causality="parameter" variability="fixed" start="10" unit="V"/>
    <Float64 name="f" valueReference="8" description="Frequency of the source voltage" causality="parameter" variability="fixed" start="50" unit="Hz"/>
    <Float64 name="R_s" valueReference="9" description="Series resistance of the source" causality="parameter" variability="fixed" start="0.1" unit="Ohm"/>
    <Float64 name="C_in" valueReference="10" description="Parasitic capacitance of the AC input node to ground" causality="parameter" variability="fixed" start="1e-8" unit="F"/>
    <Float64 name="V_knee" valueReference="11" description="Forward (knee) voltage of each diode" causality="parameter" variability="fixed" start="0.7" unit="V"/>
    <Float64 name="R_on" valueReference="12" description="Forward resistance of a conducting diode" causality="parameter" variability="fixed" start="0.01" unit="Ohm"/>
    <Float64 name="G_off" valueReference="13" description="Leakage conductance of a blocking diode" causality="parameter" variability="fixed" start="1e-6" unit="S"/>
    <Float64 name="C" valueReference="14" description="Smoothing capacitor across the DC rails" causality="parameter" variability="fixed" start="1e-3" unit="F"/>
    <Float64 name="R_L" valueReference="15" description="Load resistor across the DC rails" causality="parameter" variability="fixed" start="100" unit="Ohm"/>
    <Float64 name="C_p" valueReference="16" description="Parasitic capacitance of the negative rail to ground" causality="parameter" variability="fixed" start="1e-8" unit="F"/>
    <Float64 name="v_hyst" valueReference="17" description="Hysteresis of the diodes' switching on either side of the knee" causality="parameter" variability="fixed" start="1e-9" unit="V"/>
    <Float64 name="z_D1" valueReference="18" description="Event indicator of diode D1 (its voltage less the knee, shifted by the hysteresis)" causality="local" variability="continuous" unit="V"/>
    <Float64 name="z_D2" valueReference="19" description="Event indicator of diode D2 (its voltage less the knee, shifted by the hysteresis)" causality="local" variability="continuous" unit="V"/>
    <Float64 name="z_D3" valueReference="20" description="Event indicator of diode D3 (its voltage less the knee, shifted by the hysteresis)" causality="local" variability="continuous" unit="V"/>
    <Float64 name="z_D4" valueReference="21" description="Event indicator of diode D4 (its voltage less the knee, shifted by the hysteresis)" causality="local" variability="continuous" unit="V"/>
    <Float64 name="R_g" valueReference="22" description="Bleeder from the negative rail to ground" causality="parameter" variability="fixed" start="1000" unit="Ohm"/>
    <Boolean name="D1_on" valueReference="200" description="Diode D1 conducts" causality="output" variability="discrete"/>
    <Boolean name="D2_on" valueReference="201" description="Diode D2 conducts" causality="output" variability="discrete"/>
    <Boolean name="D3_on" valueReference="202" description="Diode D3 conducts" causality="output" variability="discrete"/>
    <Boolean name="D4_on" valueReference="203" description="Diode D4 conducts" causality="output" variability="discrete"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="0"/>
    <Output valueReference="1"/>
    <Output valueReference="2"/>
    <Output valueReference="6"/>
    <Output valueReference="200"/>
    <Output valueReference="201"/>
    <Output valueReference="202"/>
    <Output valueReference="203"/>
    <ContinuousStateDerivative valueReference="3"/>
    <ContinuousStateDerivative valueReference="4"/>
    <ContinuousStateDerivative valueReference="5"/>
    <InitialUnknown valueReference="3"/>
    <InitialUnknown valueReference="4"/>
    <InitialUnknown valueReference="5"/>
    <InitialUnknown valueReference="6"/>
    <InitialUnknown valueReference="200"/>
    <InitialUnknown valueReference="201"/>
    <InitialUnknown valueReference="202"/>
    <InitialUnknown valueReference="203"/>
    <EventIndicator valueReference="18"/>
    <EventIndicator valueReference="19"/>
    <EventIndicator valueReference="20"/>
    <EventIndicator valueReference="21"/>
  </ModelStructure>
</fmiModelDescription>
