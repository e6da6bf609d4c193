within WMR.Examples;
model KinematicClosedLoop "Kinematic WMR regulated to a setpoint by the Dixon-Jiang-Dawson (2000) regulator"
  import SI = WMR.Units;
  extends WMR.Control.DixonGains;
  parameter SI.Length x0 = -1.0 "Initial x coordinate of the robot";
  parameter SI.Length y0 = -1.0 "Initial y coordinate of the robot";
  parameter SI.Angle theta0 = 1.5707963267948966 "Initial heading of the robot";

  output SI.Length x "x coordinate of the robot in the world frame";
  output SI.Length y "y coordinate of the robot in the world frame";
  output SI.Angle theta "Heading of the robot (from the world x axis)";
  output SI.Velocity v "Commanded (= actual) linear velocity (38)";
  output SI.AngularVelocity omega "Commanded (= actual) angular velocity (38)";
  output SI.Length w "Transformed variable w (5)-(6)";
  output SI.Angle z1 "Transformed variable z1 = theta~ (5)-(6)";
  output SI.Length z2 "Transformed variable z2 (5)-(6)";
  output Real zd1(unit="1") "First component of the oscillator z_d (15)";
  output Real zd2(unit="1") "Second component of the oscillator z_d (15)";
  output Real delta_d(unit="1") "Oscillator radius delta_d(t) = |z_d| (17), (21)";
  output Real V(unit="1") "Lyapunov function V = w^2/2 + |z_d - z|^2/2 (30)";

  WMR.Plants.Kinematic plant "Unicycle (1)-(4), integrated in a frame placed at the initial pose";
  WMR.Control.DixonRegulator regulator(k=k, alpha0=alpha0, alpha1=alpha1, delta_min=delta_min, phase0=phase0, x_d=x_d, y_d=y_d, theta_d=theta_d) "Setpoint regulator (13)-(17), (38)";
equation
  // world pose = initial pose composed with the plant's pose in its own frame (starts at 0)
  x = x0 + cos(theta0)*plant.x - sin(theta0)*plant.y;
  y = y0 + sin(theta0)*plant.x + cos(theta0)*plant.y;
  theta = theta0 + plant.theta;
  regulator.x = x;
  regulator.y = y;
  regulator.theta = theta;
  plant.v = regulator.v;
  plant.omega = regulator.omega;
  v = regulator.v;
  omega = regulator.omega;
  w = regulator.w;
  z1 = regulator.z1;
  z2 = regulator.z2;
  zd1 = regulator.zd1;
  zd2 = regulator.zd2;
  delta_d = regulator.delta_d;
  V = regulator.V;
  annotation(Documentation(info="<html>
<p><code>WMR.Plants.Kinematic</code> in closed loop with
<code>WMR.Control.DixonRegulator</code>: the Modelica counterpart of the Python
co-simulation of the regulator on the kinematic plant FMU. The model has no inputs; every
signal the Python co-simulation records (<code>x, y, theta, v, omega, w, z1, z2, zd1, zd2,
delta_d, V</code>) is an output, and every gain, the setpoint and the initial pose are
parameters (settable FMU start values).</p>
<p><b>Initial pose.</b> The plant is integrated in a frame placed at the initial pose
<code>(x0, y0, theta0)</code>: its states start at zero and the world pose is</p>
<pre>
  x = x0 + cos(theta0) plant.x - sin(theta0) plant.y
  y = y0 + sin(theta0) plant.x + cos(theta0) plant.y
  theta = theta0 + plant.theta
</pre>
<p>This is exact, not an approximation: the unicycle (1)-(4) is invariant under rigid
motions of the plane (differentiating gives <code>x' = v cos(theta)</code>,
<code>y' = v sin(theta)</code>). It replaces the start modifiers
<code>plant(x(start=x0), ...)</code> because the project's front end evaluates a start value
given by a parameter at the parameter's default: with a start binding the FMU parameter
<code>x0</code> would not move the initial pose. The FMU's states are
<code>plant.x, plant.y, plant.theta</code> and the oscillator phase
<code>regulator.phi_rel</code>.</p>
<p>The closed loop is time-dependent (<code>delta_d(t)</code>). Theorem 1 of the paper
holds for it: <code>V(t) = V(0) exp(-2 k t)</code> (33) for any <code>delta_min</code>.</p>
</html>"),
    experiment(StartTime=0, StopTime=40, Tolerance=1e-9, Interval=0.01));
end KinematicClosedLoop;
