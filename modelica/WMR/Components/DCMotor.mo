within WMR.Components;
model DCMotor "Armature-controlled DC motor built from resistor, inductor and EMF"
  import SI = WMR.Units;
  parameter SI.Resistance R_a = 1 "Armature resistance";
  parameter SI.Inductance L_a = 1e-3 "Armature inductance";
  parameter SI.ElectricalTorqueConstant k = 0.01 "Torque constant = back-EMF constant";
  SI.Current i "Armature current (state of the inductor)";
  SI.AngularVelocity w "Rotor angular velocity";
  WMR.Interfaces.PositivePin p "Positive armature terminal";
  WMR.Interfaces.NegativePin n "Negative armature terminal";
  WMR.Interfaces.Flange flange "Rotor shaft";
  Resistor resistor(R=R_a) "Armature resistance";
  Inductor inductor(L=L_a) "Armature inductance";
  EMF emf(k=k) "Electromechanical conversion";
equation
  connect(p, resistor.p);
  connect(resistor.n, inductor.p);
  connect(inductor.n, emf.p);
  connect(emf.n, n);
  connect(emf.flange, flange);
  i = inductor.i;
  w = flange.w;
  annotation(Documentation(info="<html><p>Armature circuit
<code>V = R_a*i + L_a*der(i) + k*w</code>, shaft torque <code>k*i</code>. The rotor inertia
is not modelled here (it would be a second rigid inertia on a shaft whose speed the body
already fixes, i.e. an index-2 constraint); the driving model reflects it into the body
as <code>N^2*J_m</code> per wheel.</p></html>"));
end DCMotor;
