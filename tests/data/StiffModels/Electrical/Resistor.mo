within StiffModels.Electrical;
model Resistor "Ideal linear electrical resistor"
  extends StiffModels.Electrical.OnePort;
  parameter StiffModels.Units.Resistance R = 1 "Resistance";
equation
  v = R*i;
  annotation(Documentation(info="<html><p>Ohm's law <code>v = R*i</code> (as
<code>Modelica.Electrical.Analog.Basic.Resistor</code> without the thermal port).</p></html>"));
end Resistor;
