within StiffModels.Electrical;
model Ground "Electrical ground node"
  StiffModels.Electrical.Pin p "Pin at zero potential";
equation
  p.v = 0;
  annotation(Documentation(info="<html><p>Sets the potential of its pin to zero (as
<code>Modelica.Electrical.Analog.Basic.Ground</code>).</p></html>"));
end Ground;
