within WMR;
package Control "Controllers for the WMR plants"
  annotation(Documentation(info="<html>
<p>The controllers of <code>wmr-cosim</code> written in Modelica, so that a closed loop can
be exported as one FMU by the project's own build and compared against the Python
co-simulation (<code>wmr-cosim compare --toolchain</code>, <code>orchestrate.studies.compiler_compare</code>).</p>
<ul>
<li><code>DixonRegulator</code>: the oscillator-based kinematic setpoint regulator,
eqs. (5)-(17), (30), (38) of Dixon, Jiang, Dawson, Automatica 36 (2000) 1741-1746, with the
practical floor of <code>delta_d</code> of the Python controller
<code>orchestrate.controllers.dixon</code>; inputs and outputs are <code>RealInput</code>/<code>RealOutput</code> connectors.</li>
<li><code>DixonGains</code>: the regulator's gains and setpoint, a record that the regulator and
<code>WMR.Examples.KinematicClosedLoop</code> both extend, so the defaults are written once.</li>
</ul>
</html>"));
end Control;
