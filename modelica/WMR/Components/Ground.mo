within WMR.Components;
model Ground "Electrical ground node"
  WMR.Interfaces.Pin p "Pin at zero potential";
equation
  p.v = 0;
  annotation(Documentation(info="<html><p>Sets the potential of its pin to zero.</p></html>"));
end Ground;
