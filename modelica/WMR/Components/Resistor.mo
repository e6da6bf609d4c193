within WMR.Components;
model Resistor "Ideal linear electrical resistor"
  import SI = WMR.Units;
  extends WMR.Interfaces.OnePort;
  parameter SI.Resistance R = 1 "Resistance";
equation
  v = R*i;
  annotation(Documentation(info="<html><p>Ohm's law <code>v = R*i</code>.</p></html>"));
end Resistor;
