within WMR.Components;
model DiffDriveBody "Planar rigid body of a differential-drive robot on two driven wheels"
  import SI = WMR.Units;
  parameter SI.Mass m = 9 "Total mass of the robot";
  parameter SI.MomentOfInertia I = 0.26 "Moment of inertia of the robot about the vertical axis through the axle midpoint";
  parameter SI.Length d = 0 "Distance of the centre of mass ahead of the axle midpoint";
  parameter SI.Distance r = 0.0975 "Wheel radius";
  parameter SI.Distance L = 0.165 "Half the track (axle midpoint to each wheel)";
  parameter SI.MomentOfInertia J = 0 "Moment of inertia about the wheel axis of everything that rotates with one wheel (wheel plus reflected rotor)";
  parameter SI.TranslationalDampingConstant f_v = 0 "Viscous friction coefficient of the forward motion";
  parameter SI.RotationalDampingConstant f_omega = 0 "Viscous friction coefficient of the turning motion";
  SI.Length x(start=0) "x coordinate of the axle midpoint in the world frame";
  SI.Length y(start=0) "y coordinate of the axle midpoint in the world frame";
  SI.Angle theta(start=0) "Heading angle (from the world x axis)";
  SI.Velocity v(start=0) "Forward velocity of the axle midpoint";
  SI.AngularVelocity omega(start=0) "Angular velocity of the body (= der(theta))";
  SI.Torque tau_R "Torque driving the right wheel";
  SI.Torque tau_L "Torque driving the left wheel";
  WMR.Interfaces.Flange flange_R "Right wheel axle";
  WMR.Interfaces.Flange flange_L "Left wheel axle";
equation
  // kinematics of the axle midpoint, eqs. (1)-(4) of Dixon, Jiang, Dawson (2000)
  der(x) = v*cos(theta);
  der(y) = v*sin(theta);
  der(theta) = omega;
  // rolling without slipping
  flange_R.w = (v + L*omega)/r;
  flange_L.w = (v - L*omega)/r;
  tau_R = flange_R.tau;
  tau_L = flange_L.tau;
  // M_eff der([v; omega]) + V_m(omega) [v; omega] + F [v; omega] = B [tau_R; tau_L]
  (m + 2*J/r^2)*der(v) - m*d*omega^2 + f_v*v = (tau_R + tau_L)/r;
  (I + 2*J*L^2/r^2)*der(omega) + m*d*omega*v + f_omega*omega = L*(tau_R - tau_L)/r;
  annotation(Documentation(info="<html>
<p>Dynamics of a differential-drive robot (Fierro and Lewis 1997 form), with the state
<code>[x, y, theta, v, omega]</code>:</p>
<pre>
der(x) = v cos(theta),  der(y) = v sin(theta),  der(theta) = omega
M_eff der([v; omega]) + V_m [v; omega] + diag(f_v, f_omega) [v; omega] = B [tau_R; tau_L]
M_eff = [m + 2 J/r^2, 0; 0, I + 2 J L^2/r^2],  V_m = [0, -m d omega; m d omega, 0],
B = (1/r) [1, 1; L, -L]
</pre>
<p><code>(x, y)</code> is the axle midpoint: the point that obeys the unicycle
(nonholonomic) kinematics. The centre of mass lies a distance <code>d</code> ahead of it
(<code>d = 0</code>: on the axle); <code>I</code> is the inertia about the axle midpoint
(<code>I = I_c + m d^2</code> with <code>I_c</code> about the centre of mass).
<code>J</code> is the inertia of the parts that spin with each wheel (wheel and reflected
rotor); it adds <code>2 J/r^2</code> to the mass and <code>2 J L^2/r^2</code> to the
inertia. The wheel speeds are set by the body (rolling without slipping), the wheel torques
arrive through the flanges.</p>
</html>"));
end DiffDriveBody;
