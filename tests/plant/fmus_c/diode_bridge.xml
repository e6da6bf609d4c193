<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="DiodeBridge" guid="{9a3f6d18-2c5e-4b07-8e41-d7b0c26a9f53}"
  description="Full-wave diode bridge rectifier, 50 Hz, piecewise-linear diodes (stiff test FMU with state events)"
  generationTool="wmr-cosim tests (hand-written C)" numberOfEventIndicators="4" variableNamingConvention="flat">
  <ModelExchange modelIdentifier="diode_bridge" completedIntegratorStepNotNeeded="true"/>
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
    <ScalarVariable name="v_in" valueReference="0" description="Voltage of the bridge's AC input node" causality="output" variability="continuous" initial="exact"><Real start="0" unit="V"/></ScalarVariable>
    <ScalarVariable name="v_load" valueReference="1" description="Rectified voltage across the load (positive rail minus negative rail)" causality="output" variability="continuous" initial="exact"><Real start="0" unit="V"/></ScalarVariable>
    <ScalarVariable name="v_neg" valueReference="2" description="Voltage of the negative rail" causality="output" variability="continuous" initial="exact"><Real start="0" unit="V"/></ScalarVariable>
    <ScalarVariable name="der(v_in)" valueReference="3" causality="local" variability="continuous"><Real derivative="1" unit="V/s"/></ScalarVariable>
    <ScalarVariable name="der(v_load)" valueReference="4" causality="local" variability="continuous"><Real derivative="2" unit="V/s"/></ScalarVariable>
    <ScalarVariable name="der(v_neg)" valueReference="5" causality="local" variability="continuous"><Real derivative="3" unit="V/s"/></ScalarVariable>
    <ScalarVariable name="i_source" valueReference="6" description="Current delivered by the source" causality="output" variability="continuous" initial="calculated"><Real unit="A"/></ScalarVariable>
    <ScalarVariable name="V" valueReference="7" description="Amplitude of the source voltage" causality="parameter" variability="fixed" initial="exact"><Real start="10" unit="V"/></ScalarVariable>
    <ScalarVariable name="f" valueReference="8" description="Frequency of the source voltage" causality="parameter" variability="fixed" initial="exact"><Real start="50" unit="Hz"/></ScalarVariable>
    <ScalarVariable name="R_s" valueReference="9" description="Series resistance of the source" causality="parameter" variability="fixed" initial="exact"><Real start="0.1" unit="Ohm"/></ScalarVariable>
    <ScalarVariable name="C_in" valueReference="10" description="Parasitic capacitance of the AC input node to ground" causality="parameter" variability="fixed" initial="exact"><Real start="1e-8" unit="F"/></ScalarVariable>
    <ScalarVariable name="V_knee" valueReference="11" description="Forward (knee) voltage of each diode" causality="parameter" variability="fixed" initial="exact"><Real start="0.7" unit="V"/></ScalarVariable>
    <ScalarVariable name="R_on" valueReference="12" description="Forward resistance of a conducting diode" causality="parameter" variability="fixed" initial="exact"><Real start="0.01" unit="Ohm"/></ScalarVariable>
    <ScalarVariable name="G_off" valueReference="13" description="Leakage conductance of a blocking diode" causality="parameter" variability="fixed" initial="exact"><Real start="1e-6" unit="S"/></ScalarVariable>
    <ScalarVariable name="C" valueReference="14" description="Smoothing capacitor across the DC rails" causality="parameter" variability="fixed" initial="exact"><Real start="1e-3" unit="F"/></ScalarVariable>
    <ScalarVariable name="R_L" valueReference="15" description="Load resistor across the DC rails" causality="parameter" variability="fixed" initial="exact"><Real start="100" unit="Ohm"/></ScalarVariable>
    <ScalarVariable name="C_p" valueReference="16" description="Parasitic capacitance of the negative rail to ground" causality="parameter" variability="fixed" initial="exact"><Real start="1e-8" unit="F"/></ScalarVariable>
    <ScalarVariable name="v_hyst" valueReference="17" description="Hysteresis of the diodes' switching on either side of the knee" causality="parameter" variability="fixed" initial="exact"><Real start="1e-9" unit="V"/></ScalarVariable>
    <ScalarVariable name="z_D1" valueReference="18" description="Event indicator of diode D1 (its voltage less the knee, shifted by the hysteresis)" causality="local" variability="continuous"><Real unit="V"/></ScalarVariable>
    <ScalarVariable name="z_D2" valueReference="19" description="Event indicator of diode D2 (its voltage less the knee, shifted by the hysteresis)" causality="local" variability="continuous"><Real unit="V"/></ScalarVariable>
    <ScalarVariable name="z_D3" valueReference="20" description="Event indicator of diode D3 (its voltage less the knee, shifted by the hysteresis)" causality="local" variability="continuous"><Real unit="V"/></ScalarVariable>
    <ScalarVariable name="z_D4" valueReference="21" description="Event indicator of diode D4 (its voltage less the knee, shifted by the hysteresis)" causality="local" variability="continuous"><Real unit="V"/></ScalarVariable>
    <ScalarVariable name="R_g" valueReference="22" description="Bleeder from the negative rail to ground" causality="parameter" variability="fixed" initial="exact"><Real start="1000" unit="Ohm"/></ScalarVariable>
    <ScalarVariable name="D1_on" valueReference="0" description="Diode D1 conducts" causality="output" variability="discrete" initial="calculated"><Boolean/></ScalarVariable>
    <ScalarVariable name="D2_on" valueReference="1" description="Diode D2 conducts" causality="output" variability="discrete" initial="calculated"><Boolean/></ScalarVariable>
    <ScalarVariable name="D3_on" valueReference="2" description="Diode D3 conducts" causality="output" variability="discrete" initial="calculated"><Boolean/></ScalarVariable>
    <ScalarVariable name="D4_on" valueReference="3" description="Diode D4 conducts" causality="output" variability="discrete" initial="calculated"><Boolean/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="1"/><Unknown index="2"/><Unknown index="3"/><Unknown index="7"/><Unknown index="24"/><Unknown index="25"/><Unknown index="26"/><Unknown index="27"/></Outputs>
    <Derivatives><Unknown index="4"/><Unknown index="5"/><Unknown index="6"/></Derivatives>
    <InitialUnknowns><Unknown index="4"/><Unknown index="5"/><Unknown index="6"/><Unknown index="7"/><Unknown index="24"/><Unknown index="25"/><Unknown index="26"/><Unknown index="27"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
