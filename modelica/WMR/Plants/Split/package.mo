within WMR.Plants;
package Split "MotorDriven split into drive-train FMUs that a co-simulation master connects"
  annotation(Documentation(info="<html>
<p>The plant <code>WMR.Plants.MotorDriven</code> cut at its two gearboxes into three models,
each exported as its own FMU and connected by an SSP (<code>wmr-cosim run LOOP.ssp</code>):</p>
<ul>
<li><code>MotorStage</code>: the two armature circuits; inputs the armature voltages and the
motor shaft speeds, outputs the shaft torques and the currents.</li>
<li><code>Gearbox</code>: the two gears between motors and wheels and the wheel encoders on their output shafts (states: the wheel angles); inputs the
shaft torques and the wheel speeds, outputs the wheel torques and the shaft speeds.</li>
<li><code>DriveBody</code>: the robot body with the wheel and reflected rotor inertia
<code>J_w + N^2 J_m</code> per wheel; inputs the wheel torques, outputs pose, velocities and
wheel speeds.</li>
</ul>
<p>Connected without delay the three give the equations of <code>MotorDriven</code>; a
co-simulation master holds each coupling variable over a communication step, which makes the
split plant differ from the one-FMU plant by a coupling error that shrinks with the step.</p>
</html>"));
end Split;
