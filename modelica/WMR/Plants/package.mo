within WMR;
package Plants "WMR plant models exported as FMUs"
  annotation(Documentation(info="<html>
<p>Plant models of a Pioneer&nbsp;3-DX-sized differential-drive robot, from the kinematic
model of the paper to a model driven by armature voltages. The default parameters and their
sources are listed in each parameter's description; figures marked <em>(estimate)</em> are
engineering estimates, not measured data.</p>
<ul>
<li><code>Kinematic</code>: unicycle, inputs <code>v</code>, <code>omega</code>.</li>
<li><code>RigidBody</code>: inputs wheel torques <code>tau_R</code>, <code>tau_L</code>.</li>
<li><code>MotorDriven</code>: inputs armature voltages <code>V_R</code>, <code>V_L</code>,
composed of components.</li>
<li><code>MotorDrivenFlat</code>: the same plant as <code>MotorDriven</code> written as
flat equations.</li>
<li><code>MotorDrivenFriction</code>: <code>MotorDriven</code> with Coulomb, viscous and static
friction at each wheel and an amplifier that limits the armature voltages to
<code>+-V_max</code>.</li>
</ul>
</html>"));
end Plants;
