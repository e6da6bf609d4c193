within;
package StiffModels "Stiff test models for the integrators: Van der Pol (mu = 1000), Robertson's kinetics, a diode bridge rectifier"
  annotation(Documentation(info="<html>
<p>Three classic stiff initial-value problems, written for the tests of <code>wmr-cosim</code>
(not a plant of the robot). Each is small, has a known behaviour and an independent
reference (the same equations solved by SciPy's Radau and BDF at tight tolerances), and is
stiff for a different reason:</p>
<ul>
<li><code>VanDerPol</code>: the relaxation oscillator with <code>mu = 1000</code>. Long slow
phases (time scale <code>mu</code>) alternate with jumps of time scale <code>1/mu</code>;
during the slow phases the fast eigenvalue is about <code>-mu*(x1^2 - 1)</code>.</li>
<li><code>Robertson</code>: the chemical kinetics of H. H. Robertson (1966), rate constants
spanning nine decades; the intermediate species stays near <code>1e-5</code> and
relaxes in microseconds while the run lasts <code>1e5 s</code>.</li>
<li><code>DiodeBridge</code>: a full-wave rectifier with four piecewise-linear diodes, a
smoothing capacitor and a load; the on resistance and the parasitic capacitances give time
constants of nanoseconds against the load's 0.1 s, and every diode switch is a state
event.</li>
</ul>
<p>The build chain (pymoca without the Modelica Standard Library, no index reduction) sets
the style: SI types are declared locally in <code>Units</code>, the electrical components
in <code>Electrical</code> follow <code>Modelica.Electrical.Analog</code>, and every model is
an ODE after flattening (no capacitor loops).</p>
</html>"));
end StiffModels;
