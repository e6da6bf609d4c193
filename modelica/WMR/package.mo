within;
package WMR "Wheeled mobile robot plant models for the Dixon-Jiang-Dawson setpoint regulator"
  annotation(version="0.1.0", Documentation(info="<html>
<p>Plant models of a differential-drive wheeled mobile robot (WMR) sized like a
Pioneer&nbsp;3-DX, written for the <code>wmr-cosim</code> toolkit. They are flattened by
pymoca, solved into an explicit ODE by <code>orchestrate.compiler.frontend</code> and exported
as FMI&nbsp;3.0 / 2.0 FMUs.</p>
<ul>
<li><code>Units</code>: SI unit types in the style of <code>Modelica.Units.SI</code>
(declared locally; the Modelica Standard Library is not loaded).</li>
<li><code>Interfaces</code>: electrical pins, a rotational flange and the signal connectors
<code>RealInput</code>, <code>RealOutput</code>.</li>
<li><code>Components</code>: resistor, inductor, EMF, DC motor, gear, torque and voltage
sources, the planar body of a differential-drive robot.</li>
<li><code>Plants</code>: the kinematic model (eqs. (1)-(4) of Dixon, Jiang, Dawson,
Automatica 36 (2000) 1741-1746), the rigid-body model and the motor-driven model.</li>
<li><code>Control</code>: the Dixon-Jiang-Dawson regulator and its gains record.</li>
<li><code>Examples</code>: closed loops with an <code>experiment</code> annotation.</li>
</ul>
<p>Restrictions imposed by the build chain (pymoca 0.12 without index reduction): every
model must be index 1 after flattening, so rotational connectors carry an angular
<em>velocity</em>, not an angle, and no inertia is attached rigidly to a shaft whose speed
is already fixed by the body. The front end takes events (relations, <code>noEvent</code>,
<code>smooth</code>, <code>when</code>/<code>elsewhen</code>, <code>pre</code>, <code>edge</code>,
<code>change</code>), enumerations, package constants and conditional components; a construct it
cannot take is refused in one line naming the file and the line. One class per file, each
package a folder with <code>package.mo</code> and <code>package.order</code>, types as
<code>import SI = WMR.Units</code>, as in the Modelica Standard Library.</p>
</html>"));
end WMR;
