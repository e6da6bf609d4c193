within WMR.Components;
model EMF "Electromotive force (electrical/rotational energy converter)"
  import SI = WMR.Units;
  parameter SI.ElectricalTorqueConstant k = 1 "Transformation coefficient (torque constant = back-EMF constant)";
  SI.Voltage v "Voltage drop between the two pins";
  SI.Current i "Current flowing from the positive to the negative pin";
  SI.AngularVelocity w "Angular velocity of the flange";
  WMR.Interfaces.PositivePin p "Positive electrical pin";
  WMR.Interfaces.NegativePin n "Negative electrical pin";
  WMR.Interfaces.Flange flange "Shaft flange";
equation
  v = p.v - n.v;
  0 = p.i + n.i;
  i = p.i;
  w = flange.w;
  k*w = v;
  flange.tau = -k*i;
  annotation(Documentation(info="<html><p>Ideal converter: back EMF
<code>v = k*w</code>, torque on the shaft <code>k*i</code> (as
<code>Modelica.Electrical.Analog.Basic.EMF</code>, with a velocity flange).</p></html>"));
end EMF;
