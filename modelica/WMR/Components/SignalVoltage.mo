within WMR.Components;
model SignalVoltage "Voltage source with the voltage as input signal"
  import SI = WMR.Units;
  extends WMR.Interfaces.OnePort;
  input SI.Voltage V "Prescribed voltage drop p.v - n.v";
equation
  v = V;
  annotation(Documentation(info="<html><p>Ideal voltage source; the voltage between
its pins equals the input <code>V</code> (as
<code>Modelica.Electrical.Analog.Sources.SignalVoltage</code>).</p></html>"));
end SignalVoltage;
