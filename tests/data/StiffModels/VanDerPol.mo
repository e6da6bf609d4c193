within StiffModels;
model VanDerPol "Van der Pol oscillator with mu = 1000 (a relaxation oscillation)"
  parameter Units.DampingCoefficient mu = 1000 "Strength of the nonlinear damping";
  parameter Units.AngularFrequency omega0 = 1 "Angular frequency of the undamped oscillator";
  output Real x1(start=2, fixed=true, unit="1") "Oscillator coordinate";
  output Real x2(start=0, fixed=true, unit="s-1") "Rate of the oscillator coordinate, der(x1)";
equation
  der(x1) = x2;
  der(x2) = mu*(1 - x1^2)*x2 - omega0^2*x1;
  annotation(experiment(StartTime=0, StopTime=3000, Interval=3, Tolerance=1e-6),
    Documentation(info="<html>
<p>The Van der Pol equation <code>x1'' - mu*(1 - x1^2)*x1' + omega0^2*x1 = 0</code> as two
first-order equations, the classic stiff test problem (E. Hairer, G. Wanner, <em>Solving
Ordinary Differential Equations II</em>, 1996, section IV.1) with <code>mu = 1000</code>,
<code>omega0 = 1</code>, <code>x1(0) = 2</code>, <code>x2(0) = 0</code>.</p>
<p>The solution is a relaxation oscillation of period about
<code>(3 - 2*ln 2)*mu = 1614 s</code>: <code>x1</code> creeps from <code>+-2</code> to
<code>+-1</code> (while <code>x2 = x1/(mu*(1 - x1^2))</code> stays of order
<code>1e-3</code>) and then jumps to <code>-+2</code> within milliseconds, where
<code>|x2|</code> peaks near 1334. In <code>[0, 3000] s</code> it jumps three times (near
<code>t = 807 s</code>, <code>1614 s</code> and <code>2421 s</code>). On the slow phase the Jacobian has an
eigenvalue near <code>-mu*(x1^2 - 1)</code> (down to <code>-3000 s-1</code>), so an explicit
method is stable only for steps below about <code>1e-3 s</code>.</p>
</html>"));
end VanDerPol;
