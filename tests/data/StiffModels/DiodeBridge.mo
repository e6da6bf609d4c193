within StiffModels;
model DiodeBridge "Full-wave diode bridge rectifier on a 50 Hz sine source with a smoothing capacitor and a resistive load"
  StiffModels.Electrical.SineVoltage source(V=10, f=50) "AC source, 10 V amplitude, 50 Hz";
  StiffModels.Electrical.Resistor Rs(R=0.1) "Series resistance of the source";
  StiffModels.Electrical.Capacitor Cin(C=1e-8) "Parasitic capacitance of the bridge's AC input node to ground";
  StiffModels.Electrical.Diode D1 "Upper diode from the AC input to the positive rail";
  StiffModels.Electrical.Diode D2 "Upper diode from the source's return (ground) to the positive rail";
  StiffModels.Electrical.Diode D3 "Lower diode from the negative rail to the AC input";
  StiffModels.Electrical.Diode D4 "Lower diode from the negative rail to the source's return (ground)";
  StiffModels.Electrical.Capacitor C(C=1e-3) "Smoothing capacitor across the DC rails";
  StiffModels.Electrical.Resistor RL(R=100) "Load resistor across the DC rails";
  StiffModels.Electrical.Capacitor Cp(C=1e-8) "Parasitic capacitance of the negative rail to ground";
  StiffModels.Electrical.Resistor Rg(R=1000) "Bleeder from the negative rail to ground (fixes the rails' common mode)";
  StiffModels.Electrical.Ground ground "Ground at the source's return";
  output StiffModels.Units.Voltage v_in "Voltage of the bridge's AC input node";
  output StiffModels.Units.Voltage v_load "Rectified voltage across the load (positive rail minus negative rail)";
  output StiffModels.Units.Voltage v_neg "Voltage of the negative rail";
  output StiffModels.Units.Current i_source "Current delivered by the source";
equation
  connect(source.p, Rs.p);
  connect(source.n, ground.p);
  connect(Rs.n, Cin.p);
  connect(Cin.n, ground.p);
  connect(Rs.n, D1.p);
  connect(D3.n, Rs.n);
  connect(D2.p, ground.p);
  connect(D4.n, ground.p);
  connect(D1.n, C.p);
  connect(D2.n, C.p);
  connect(D3.p, C.n);
  connect(D4.p, C.n);
  connect(RL.p, C.p);
  connect(RL.n, C.n);
  connect(Cp.p, C.n);
  connect(Cp.n, ground.p);
  connect(Rg.p, C.n);
  connect(Rg.n, ground.p);
  v_in = Cin.v;
  v_load = C.v;
  v_neg = Cp.v;
  i_source = Rs.i;
  annotation(experiment(StartTime=0, StopTime=0.1, Interval=1e-4, Tolerance=1e-6),
    Documentation(info="<html>
<p>A full-wave rectifier: the sine source (10 V, 50 Hz) drives the bridge's AC input
through <code>Rs</code>; the diodes <code>D1</code> and <code>D4</code> conduct on the
positive half-wave, <code>D2</code> and <code>D3</code> on the negative one, and charge the
smoothing capacitor <code>C</code> that feeds the load <code>RL</code>. Everything starts
discharged, so the first quarter-wave charges <code>C</code> to about
<code>10 - 2*0.7 V</code>; then the load discharges it with the time constant
<code>RL*C = 0.1 s</code> between the short charging pulses near each peak.</p>
<p>The two parasitic capacitances <code>Cin</code> (AC input to ground) and
<code>Cp</code> (negative rail to ground) make every node voltage a state: with them the
model is an ODE in <code>Cin.v</code>, <code>C.v</code> and <code>Cp.v</code> (the three
capacitors form a tree, no capacitor loop), without them the bridge would be an algebraic
loop of piecewise-linear diodes. They add time constants of
<code>Ron*Cp = 1e-10 s</code>, <code>Rs*Cin = 1e-9 s</code> and <code>Rg*Cp = 1e-5 s</code>; with the charging time
constant <code>(Rs + 2*Ron)*C = 1.2e-4 s</code> and <code>RL*C = 0.1 s</code> the model
is stiff by eight decades. Each diode switch is a state event (eight per period: each diode
turns on and off once).</p>
<p>The bleeder <code>Rg</code> ties the rails to ground. Without it they float on the
diodes' leakage: when the first diode of a conducting pair (<code>D1</code> and
<code>D4</code>, or <code>D2</code> and <code>D3</code>) blocks, the other one is left
carrying only leakage current, near its knee, and blocks on a crossing that is tangential
(its switching time then depends on the integrator's hysteresis: 40 microseconds between a
hysteresis of 1 nV and 0.24 nV). With <code>Rg</code> the second diode carries the
bleeder's milliamperes and switches transversally.</p>
</html>"));
end DiodeBridge;
