within StiffModels.Electrical;
model Capacitor "Ideal linear electrical capacitor"
  extends StiffModels.Electrical.OnePort(v(start=0, fixed=true));
  parameter StiffModels.Units.Capacitance C = 1 "Capacitance";
equation
  i = C*der(v);
  annotation(Documentation(info="<html><p><code>i = C*der(v)</code>; the voltage
<code>v</code> is a state, zero at the start unless modified (as
<code>Modelica.Electrical.Analog.Basic.Capacitor</code>).</p></html>"));
end Capacitor;
