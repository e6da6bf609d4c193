within StiffModels.Electrical;
model Diode "Piecewise-linear diode: on resistance above the knee voltage, leakage conductance below"
  extends StiffModels.Electrical.OnePort;
  parameter StiffModels.Units.Voltage Vknee = 0.7 "Forward (knee) voltage where the diode starts to conduct";
  parameter StiffModels.Units.Resistance Ron = 0.01 "Forward resistance when conducting";
  parameter StiffModels.Units.Conductance Goff = 1e-6 "Leakage conductance when blocking";
  Boolean on "The diode conducts (v > Vknee)";
equation
  on = v > Vknee;
  i = if on then Goff*Vknee + (v - Vknee)/Ron else Goff*v;
  annotation(Documentation(info="<html>
<p>The characteristic of <code>Modelica.Electrical.Analog.Ideal.IdealDiode</code> written
with the voltage as the argument: <code>i = Goff*v</code> while blocking and
<code>i = Goff*Vknee + (v - Vknee)/Ron</code> while conducting. The current is continuous at
the knee, its slope jumps from <code>Goff</code> to <code>1/Ron</code>; the relation
<code>v &gt; Vknee</code> makes the switch a state event (indicator <code>v - Vknee</code>),
so an integrator steps over the kink only after locating it.</p>
</html>"));
end Diode;
