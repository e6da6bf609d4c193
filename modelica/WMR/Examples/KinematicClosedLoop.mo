within WMR.Examples;
model KinematicClosedLoop "Kinematic WMR regulated to a setpoint by the Dixon-Jiang-Dawson (2000) regulator"
  parameter WMR.Units.Length x0 = -1.0 "Initial x coordinate of the robot";
  parameter WMR.Units.Length y0 = -1.0 "Initial y coordinate of the robot";
  parameter WMR.Units.Angle theta0 = 1.5707963267948966 "Initial heading of the robot";
  parameter Real k(unit="1/s") = 1.0 "Control gain k of (13)-(16); must exceed alpha1 (29)";
  parameter Real alpha0(unit="1") = 3.0 "Initial oscillator radius delta_d(0) of (17)";
  parameter Real alpha1(unit="1/s") = 0.4 "Decay rate of delta_d (17)";
  parameter Real delta_min(unit="1") = 1e-3 "Floor of delta_d; 0 gives exactly (17)";
  parameter WMR.Units.Angle phase0 = 0.0 "Direction of z_d(0) (15)";
  parameter WMR.Units.Length x_d = 0.0 "Setpoint x coordinate (7)";
  parameter WMR.Units.Length y_d = 0.0 "Setpoint y coordinate (7)";
  parameter WMR.Units.Angle theta_d = 0.0 "Setpoint heading (7)";

  output WMR.Units.Length x "x coordinate of the robot in the world frame";
  output WMR.Units.Length y "y coordinate of the robot in the world frame";
  output WMR.Units.Angle theta "Heading of the robot (from the world x axis)";
  output WMR.Units.Velocity v "Commanded (= actual) linear velocity (38)";
  output WMR.Units.AngularVelocity omega "Commanded (= actual) angular velocity (38)";
  output WMR.Units.Length w "Transformed variable w (5)-(6)";
  output WMR.Units.Angle z1 "Transformed variable z1 = theta~ (5)-(6)";
  output WMR.Units.Length z2 "Transformed variable z2 (5)-(6)";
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
</html>"));
end KinematicClosedLoop;
