within WMR.Interfaces;
connector Pin "Pin of an electrical component"
  import SI = WMR.Units;
  SI.Voltage v "Potential at the pin";
  flow SI.Current i "Current flowing into the pin";
  annotation(Documentation(info="<html><p>Electrical pin with the potential as potential
variable and the current into the component as flow variable (as
<code>Modelica.Electrical.Analog.Interfaces.Pin</code>).</p></html>"));
end Pin;
