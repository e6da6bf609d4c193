within StiffModels.Electrical;
partial model OnePort "Component with two electrical pins p and n and current i from p to n"
  StiffModels.Units.Voltage v "Voltage drop between the two pins (= p.v - n.v)";
  StiffModels.Units.Current i "Current flowing from pin p to pin n";
  StiffModels.Electrical.Pin p "Positive electrical pin";
  StiffModels.Electrical.Pin n "Negative electrical pin";
equation
  v = p.v - n.v;
  0 = p.i + n.i;
  i = p.i;
  annotation(Documentation(info="<html><p>Superclass of elements with two electrical pins,
as <code>Modelica.Electrical.Analog.Interfaces.OnePort</code>.</p></html>"));
end OnePort;
