within WMR.Interfaces;
connector RealOutput = output Real "'output Real' as connector (as Modelica.Blocks.Interfaces.RealOutput)"
  annotation(Documentation(info="<html><p>A signal output of a block. Give the unit on the component,
<code>RealOutput v(unit=\"m/s\")</code>.</p></html>"));
