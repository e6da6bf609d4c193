within StiffModels.Electrical;
model SineVoltage "Sine voltage source"
  extends StiffModels.Electrical.OnePort;
  constant Real pi = 3.14159265358979323846 "Ratio of a circle's circumference to its diameter";
  parameter StiffModels.Units.Voltage V = 1 "Amplitude of the sine wave";
  parameter StiffModels.Units.Frequency f = 1 "Frequency of the sine wave";
equation
  v = V*sin(2*pi*f*time);
  annotation(Documentation(info="<html><p><code>v = V*sin(2*pi*f*time)</code> (as
<code>Modelica.Electrical.Analog.Sources.SineVoltage</code> with zero phase, offset and
start time).</p></html>"));
end SineVoltage;
