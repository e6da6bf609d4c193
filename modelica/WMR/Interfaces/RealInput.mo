within WMR.Interfaces;
connector RealInput = input Real "'input Real' as connector (as Modelica.Blocks.Interfaces.RealInput)"
  annotation(Documentation(info="<html><p>A signal input of a block. Give the unit on the component,
<code>RealInput x(unit=\"m\")</code>.</p></html>"));
