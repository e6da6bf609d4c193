within WMR.Control;
block DixonRegulator "Oscillator-based global exponential setpoint regulator of Dixon, Jiang, Dawson (2000), eqs. (5)-(17), (38)"
  parameter Real k(unit="1/s") = 1.0 "Control gain k of (13)-(16); V(t) = V(0)exp(-2 k t) (33); must exceed alpha1 (29)";
  parameter Real alpha0(unit="1") = 3.0 "Initial oscillator radius delta_d(0) of (17), in the units of z (z1 in rad, z2 in m)";
  parameter Real alpha1(unit="1/s") = 0.4 "Decay rate of delta_d (17); the pose converges like exp(-alpha1 t) (39)";
  parameter Real delta_min(unit="1") = 1e-3 "Floor of delta_d = sqrt(alpha0^2 exp(-2 alpha1 t) + delta_min^2); 0 gives exactly (17)";
  parameter WMR.Units.Angle phase0 = 0.0 "Direction of z_d(0) = delta_d(0) [cos(phase0), sin(phase0)] (15)";
  parameter WMR.Units.Length x_d = 0.0 "Setpoint x coordinate x_cd (7)";
  parameter WMR.Units.Length y_d = 0.0 "Setpoint y coordinate y_cd (7)";
  parameter WMR.Units.Angle theta_d = 0.0 "Setpoint heading theta_d (7), used as given (no wrapping)";

  input WMR.Units.Length x "Measured x coordinate x_c of the robot";
  input WMR.Units.Length y "Measured y coordinate y_c of the robot";
  input WMR.Units.Angle theta "Measured heading theta of the robot";

  output WMR.Units.Velocity v "Commanded linear velocity v_l = u2 + u1 (x~ sin(theta) - y~ cos(theta)) (38)";
  output WMR.Units.AngularVelocity omega "Commanded angular velocity = u1 (38)";
  output WMR.Units.Length w "Transformed variable w = 2 (x~ sin(theta) - y~ cos(theta)) - theta~ z2 (5)-(6)";
  output WMR.Units.Angle z1 "Transformed variable z1 = theta~ (5)-(6)";
  output WMR.Units.Length z2 "Transformed variable z2 = x~ cos(theta) + y~ sin(theta) (5)-(6)";
  output Real zd1(unit="1") "First component of the oscillator z_d = delta_d [cos(phi), sin(phi)] (15)";
  output Real zd2(unit="1") "Second component of the oscillator z_d (15)";
  output Real delta_d(unit="1") "Oscillator radius delta_d(t) = |z_d| (17), (21), with the floor delta_min";
  output Real V(unit="1") "Lyapunov function V = w^2/2 + |z_d - z|^2/2 (30)";

  WMR.Units.Angle phi_rel(start=0) "Oscillator phase relative to phase0: phi = phase0 + phi_rel (state)";
  WMR.Units.Angle phi "Oscillator phase, z_d = delta_d [cos(phi), sin(phi)]";
  WMR.Units.Length x_err "Position error x~ = x - x_d (7)";
  WMR.Units.Length y_err "Position error y~ = y - y_d (7)";
  WMR.Units.Length lat "x~ sin(theta) - y~ cos(theta), the term of (9) and (38)";
  Real a(unit="1") "alpha0^2 exp(-2 alpha1 t), the unfloored delta_d^2 of (17)";
  Real rho(unit="1/s") "delta_d'/delta_d = -alpha1 a/(a + delta_min^2)";
  Real g(unit="1/s") "k w/delta_d^2, the gain of J z_d in (14) and (15)";
  Real Omega1(unit="1/s") "Omega_1 = k + delta_d'/delta_d + k w^2/delta_d^2 (16)";
  Real u1(unit="1/s") "Transformed input u1 = omega (9), (13)";
  Real u2(unit="m/s") "Transformed input u2 (9), (13)";
equation
  // (7) setpoint error and (5)-(6) transformation
  x_err = x - x_d;
  y_err = y - y_d;
  z1 = theta - theta_d;
  z2 = x_err*cos(theta) + y_err*sin(theta);
  lat = x_err*sin(theta) - y_err*cos(theta);
  w = 2*lat - z1*z2;
  // (17) with the floor, and the ratio delta_d'/delta_d that (15) and (16) share
  a = alpha0^2*exp(-2*alpha1*time);
  delta_d = sqrt(a + delta_min^2);
  rho = -alpha1*a/(a + delta_min^2);
  g = k*w/(a + delta_min^2);
  Omega1 = k + rho + g*w;
  // (15) in polar form: z_d' = rho z_d + (g + w Omega1) J z_d  <=>  phi' = g + w Omega1
  der(phi_rel) = g + w*Omega1;
  phi = phase0 + phi_rel;
  zd1 = delta_d*cos(phi);
  zd2 = delta_d*sin(phi);
  // (13)-(14): u = g J z_d + Omega1 z_d - k z, with J z_d = [-zd2, zd1]
  u1 = -g*zd2 + Omega1*zd1 - k*z1;
  u2 = g*zd1 + Omega1*zd2 - k*z2;
  // (38)
  omega = u1;
  v = u2 + u1*lat;
  // (30), z~ = z_d - z (12)
  V = 0.5*(w^2 + (zd1 - z1)^2 + (zd2 - z2)^2);
  annotation(Documentation(info="<html>
<p>The kinematic setpoint regulator of W. E. Dixon, Z. P. Jiang, D. M. Dawson, &quot;Global
exponential setpoint control of wheeled mobile robots: a Lyapunov approach&quot;, Automatica
36 (2000) 1741-1746, the same law as the Python block
<code>orchestrate.controllers.dixon.DixonRegulator</code> (same parameters, same defaults,
same signals). Inputs: the pose <code>x, y, theta</code>; outputs: the commands
<code>v, omega</code> and the diagnostics <code>w, z1, z2, zd1, zd2, delta_d, V</code>.</p>
<pre>
  [z1, z2, w] = T(theta) [x~, y~, theta~]                        (5)-(7)
  u      = u_a - k z,  u_a = (k w/delta_d^2) J z_d + Omega_1 z_d (13)-(14)
  z_d'   = (delta_d'/delta_d) z_d + (k w/delta_d^2 + w Omega_1) J z_d, |z_d(0)| = delta_d(0)  (15)
  Omega_1 = k + delta_d'/delta_d + k w^2/delta_d^2               (16)
  delta_d = sqrt(alpha0^2 exp(-2 alpha1 t) + delta_min^2)         (17) with a floor
  omega  = u1,  v = u2 + u1 (x~ sin(theta) - y~ cos(theta))       (38)
</pre>
<p><b>Oscillator state: the phase, not z_d.</b> (15) is a rotation of <code>z_d</code> at
the rate <code>k w/delta_d^2 + w Omega_1</code> plus a radial scaling at the rate
<code>delta_d'/delta_d</code>. Writing <code>z_d = delta_d [cos(phi), sin(phi)]</code> turns
it exactly into <code>phi' = k w/delta_d^2 + w Omega_1</code> with
<code>delta_d</code> a known function of time. The phase is chosen over the two states
<code>zd1, zd2</code> because (i) <code>|z_d| = delta_d</code> (21), on which the cancellation
<code>u_a^T J z_d = k w</code> in (23) and so the whole Lyapunov result (33) rest, then holds
to rounding instead of to the integrator's tolerance, (ii) the radial
scaling, known in closed form, is not integrated at all, and (iii) the Python controller uses
the same state, so both implementations integrate the same ODE and can be compared inside
a tight tube. The state is <code>phi_rel = phi - phase0</code> starting at 0, not
<code>phi</code> with <code>start = phase0</code>: the project's front end evaluates a start
value given by a parameter at the parameter's default, so a start binding would not follow
<code>phase0</code> when it is set in the FMU; with the offset form it does.</p>
<p><b>The floor</b> <code>delta_min</code> (Remark 4 in the Python controller's
documentation) keeps every <code>1/delta_d^2</code> at most <code>1/delta_min^2</code>; the
proof of (33) uses only (21) and the same <code>delta_d'/delta_d</code> in (15) and (16), so
<code>V(t) = V(0) exp(-2 k t)</code> still holds exactly, and the pose converges to a
<code>delta_min</code>-neighbourhood of the setpoint. <code>delta_min = 0</code> is exactly
(17); then <code>alpha0^2 exp(-2 alpha1 t)</code> underflows to 0 and the law divides by zero
after <code>t ~ 370/alpha1</code> s, and it is ill-conditioned long before that (the Python
block evaluates <code>delta_d</code> in log space; here the direct form is used because the
build chain has no Modelica functions).</p>
<p>Units: the paper's <code>z</code> mixes an angle (<code>z1</code>, rad) and a length
(<code>z2</code>, m), so <code>alpha0, delta_min, zd1, zd2, delta_d, V</code> are declared
with unit <code>\"1\"</code> (SI values, rad counted as 1).</p>
</html>"));
end DixonRegulator;
