within WMR.Plants;
model Kinematic "Unicycle kinematics of the WMR, eqs. (1)-(4) of Dixon, Jiang, Dawson (2000)"
  import SI = WMR.Units;
  input SI.Velocity v(start=0) "Forward (linear) velocity v_l of the robot";
  input SI.AngularVelocity omega(start=0) "Angular velocity der(theta) of the robot";
  output SI.Length x(start=0) "x coordinate x_c of the robot in the world frame";
  output SI.Length y(start=0) "y coordinate y_c of the robot in the world frame";
  output SI.Angle theta(start=0) "Heading angle of the robot (from the world x axis)";
equation
  der(x) = v*cos(theta);
  der(y) = v*sin(theta);
  der(theta) = omega;
  annotation(Documentation(info="<html>
<p>Kinematic model <code>der(q) = S(q) v</code> of eqs. (1)-(4) of W. E. Dixon, Z. P. Jiang,
D. M. Dawson, &quot;Global exponential setpoint control of wheeled mobile robots: a Lyapunov
approach&quot;, Automatica 36 (2000) 1741-1746, with <code>q = [x, y, theta]</code>,
<code>v = [v_l, omega]</code> and <code>S(q) = [cos(theta), 0; sin(theta), 0; 0, 1]</code>.
The inputs are the velocities, the outputs the pose.</p>
</html>"));
end Kinematic;
