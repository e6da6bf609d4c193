within StiffModels;
package Electrical "Analog electrical components in the style of Modelica.Electrical.Analog"
  annotation(Documentation(info="<html>
<p>The few components the diode bridge needs: a pin, the two-pin base class, ground, a
resistor, a capacitor, a piecewise-linear diode and a sine voltage source. Names, pins and
sign conventions are those of <code>Modelica.Electrical.Analog</code> (the current of a
two-pin component flows from <code>p</code> to <code>n</code> inside it).</p>
</html>"));
end Electrical;
