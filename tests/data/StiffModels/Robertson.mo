within StiffModels;
model Robertson "Robertson's chemical kinetics (three species, rate constants over nine decades)"
  parameter Units.RateConstant k1 = 0.04 "Rate constant of A -> B";
  parameter Units.RateConstant k2 = 3e7 "Rate constant of B + B -> C + B";
  parameter Units.RateConstant k3 = 1e4 "Rate constant of B + C -> A + C";
  output Units.MoleFraction y1(start=1, fixed=true) "Mole fraction of species A";
  output Units.MoleFraction y2(start=0, fixed=true, nominal=1e-5) "Mole fraction of species B (the fast intermediate, below 3.7e-5)";
  output Units.MoleFraction y3(start=0, fixed=true) "Mole fraction of species C";
equation
  der(y1) = -k1*y1 + k3*y2*y3;
  der(y2) = k1*y1 - k3*y2*y3 - k2*y2^2;
  der(y3) = k2*y2^2;
  annotation(experiment(StartTime=0, StopTime=100000, Interval=100, Tolerance=1e-6),
    Documentation(info="<html>
<p>H. H. Robertson's autocatalytic reaction (1966), the stiff test problem ROBER of
E. Hairer, G. Wanner, <em>Solving Ordinary Differential Equations II</em>, 1996, section IV.1:</p>
<pre>
  y1' = -k1*y1 + k3*y2*y3
  y2' =  k1*y1 - k3*y2*y3 - k2*y2^2
  y3' =  k2*y2^2
</pre>
<p>with <code>k1 = 0.04</code>, <code>k2 = 3e7</code>, <code>k3 = 1e4</code> and
<code>y(0) = (1, 0, 0)</code>. The sum <code>y1 + y2 + y3 = 1</code> is conserved. The
intermediate <code>y2</code> rises to its peak of <code>3.65e-5</code> at <code>t = 4.6 ms</code>
and then follows the slow decay of <code>y1</code> quasi-statically (<code>7.3e-8</code> at
<code>t = 1e5 s</code>); the behaviour is logarithmic in time (<code>y1</code> has fallen to 0.5
near <code>t = 268 s</code> and to 0.018 at <code>t = 1e5 s</code>). The Jacobian's fast eigenvalue is about
<code>-2*k2*y2</code>, i.e. <code>-1e4 s-1</code> and below.</p>
<p><code>y2</code> has the nominal value <code>1e-5</code>: a solver that scales its
absolute tolerance by the nominal values (as CVode in fmpy does) then controls
<code>y2</code> to the same relative accuracy as the other two.</p>
</html>"));
end Robertson;
