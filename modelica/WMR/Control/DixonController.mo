within WMR.Control;
block DixonController "Sampled Dixon-Jiang-Dawson (2000) setpoint regulator: at t_k = k sample_period it reads the pose, holds the commands and advances the oscillator phase exactly, eqs. (5)-(17), (38)"
  import SI = WMR.Units;
  extends WMR.Control.DixonGains;
  parameter Real sample_period(unit="s") = 0.01 "Sample period T: the pose is read and the commands are set at t_k = k T";

  WMR.Interfaces.RealInput x(unit="m") "Measured x coordinate x_c of the robot";
  WMR.Interfaces.RealInput y(unit="m") "Measured y coordinate y_c of the robot";
  WMR.Interfaces.RealInput theta(unit="rad") "Measured heading theta of the robot";

  WMR.Interfaces.RealOutput v(unit="m/s") "Commanded linear velocity v_l = u2 + u1 (x~ sin(theta) - y~ cos(theta)) (38), held from t_k";
  WMR.Interfaces.RealOutput omega(unit="rad/s") "Commanded angular velocity = u1 (38), held from t_k";
  WMR.Interfaces.RealOutput w(unit="m") "Transformed variable w = 2 (x~ sin(theta) - y~ cos(theta)) - theta~ z2 (5)-(6) at t_k";
  WMR.Interfaces.RealOutput z1(unit="rad") "Transformed variable z1 = theta~ (5)-(6) at t_k";
  WMR.Interfaces.RealOutput z2(unit="m") "Transformed variable z2 = x~ cos(theta) + y~ sin(theta) (5)-(6) at t_k";
  WMR.Interfaces.RealOutput zd1(unit="1") "First component of the oscillator z_d = delta_d [cos(phi), sin(phi)] (15) at t_k";
  WMR.Interfaces.RealOutput zd2(unit="1") "Second component of the oscillator z_d (15) at t_k";
  WMR.Interfaces.RealOutput delta_d(unit="1") "Oscillator radius delta_d(t_k) (17), with the floor delta_min";
  WMR.Interfaces.RealOutput V(unit="1") "Lyapunov function V = w^2/2 + |z_d - z|^2/2 (30) at t_k";

  discrete SI.Angle phi(start=0) "Oscillator phase phi_k used at t_k";
  discrete SI.Angle phi_next(start=0) "Oscillator phase phi_{k+1} for the next sample";
  Boolean started(start=false) "A sample has been taken (phi_k = phase0 at the first one)";

protected
  // the pose and time now (continuous); the when-equation samples them
  SI.Length x_err "x~ = x - x_d (7)";
  SI.Length y_err "y~ = y - y_d (7)";
  SI.Angle z1_now "theta~ = theta - theta_d";
  SI.Length z2_now "x~ cos(theta) + y~ sin(theta)";
  SI.Length lat "x~ sin(theta) - y~ cos(theta), the term of (9) and (38)";
  SI.Length w_now "2 lat - z1 z2 (5)-(6)";
  Real a(unit="1") "alpha0^2 exp(-2 alpha1 t)";
  Real dd2(unit="1") "delta_d^2 = a + delta_min^2 (17)";
  Real dd(unit="1") "delta_d (17)";
  Real rho(unit="1/s") "delta_d'/delta_d = -alpha1 a/(a + delta_min^2)";
  Real g(unit="1/s") "k w/delta_d^2, the coefficient of J z_d in (14)";
  Real Omega1(unit="1/s") "Omega_1 = k + rho + g w (16)";
  // the phase increment over [t, t + T] with w held, in closed form
  Real xs(unit="1") "2 alpha1 T";
  Real em1(unit="1") "expm1(2 alpha1 T) = 2 sinh(alpha1 T) exp(alpha1 T)";
  Real q(unit="1") "delta_min^2 expm1(2 alpha1 T)/delta_d(t)^2";
  Real ser(unit="1") "ln(1 + q)/q by its series to q^17, for q < 0.1 (truncation below 1e-18)";
  Real l1p(unit="1") "ln(1 + q), accurate for small q";
  Real l1p_q(unit="1") "ln(1 + q)/q (1 at q = 0)";
  Real d_ln(unit="1") "ln(delta_d(t+T)^2/delta_d(t)^2) = ln(1 + q) - 2 alpha1 T";
  Real integral(unit="s") "int_t^{t+T} ds/delta_d(s)^2";
  SI.Angle dphi "int_t^{t+T} phi' ds with w held";
equation
  x_err = x - x_d;
  y_err = y - y_d;
  z1_now = theta - theta_d;
  z2_now = x_err*cos(theta) + y_err*sin(theta);
  lat = x_err*sin(theta) - y_err*cos(theta);
  w_now = 2.0*lat - z1_now*z2_now;
  a = alpha0^2*exp(-2.0*alpha1*time);
  dd2 = a + delta_min^2;
  dd = sqrt(dd2);
  rho = -alpha1*(a/dd2);
  g = k*w_now/dd2;
  Omega1 = k + rho + g*w_now;
  xs = 2.0*alpha1*sample_period;
  em1 = 2.0*sinh(0.5*xs)*exp(0.5*xs);
  q = delta_min^2*em1/dd2;
  ser = 1.0 - q*(1.0/2.0 - q*(1.0/3.0 - q*(1.0/4.0 - q*(1.0/5.0 - q*(1.0/6.0 - q*(1.0/7.0 -
    q*(1.0/8.0 - q*(1.0/9.0 - q*(1.0/10.0 - q*(1.0/11.0 - q*(1.0/12.0 - q*(1.0/13.0 - q*(1.0/14.0 -
    q*(1.0/15.0 - q*(1.0/16.0 - q*(1.0/17.0 - q*(1.0/18.0)))))))))))))))));
  l1p = noEvent(if q < 0.1 then q*ser else log(1.0 + q));
  l1p_q = noEvent(if q < 0.1 then ser else l1p/q);
  d_ln = l1p - xs;
  integral = noEvent(if q > 1.0 then l1p/(2.0*alpha1*delta_min^2) else em1/(2.0*alpha1*dd2)*l1p_q);
  dphi = w_now*(k*sample_period + 0.5*d_ln) + k*w_now*(1.0 + w_now*w_now)*integral;

  when sample(0, sample_period) then
    started = true;
    phi = if pre(started) then pre(phi_next) else phase0;
    // (13)-(14): u = g J z_d + Omega1 z_d - k z, J z_d = [-zd2, zd1]; (38)
    v = g*zd1 + Omega1*zd2 - k*z2_now + omega*lat;
    omega = -g*zd2 + Omega1*zd1 - k*z1_now;
    w = w_now;
    z1 = z1_now;
    z2 = z2_now;
    zd1 = dd*cos(phi);
    zd2 = dd*sin(phi);
    delta_d = dd;
    V = 0.5*(w_now*w_now + (zd1 - z1_now)*(zd1 - z1_now) + (zd2 - z2_now)*(zd2 - z2_now));
    phi_next = phi + dphi;
  end when;
  annotation(Documentation(info="<html>
<p>The sampled form of <code>WMR.Control.DixonRegulator</code>, the law the project's sampled master
runs (<code>orchestrate.controllers.dixon.regulator.DixonRegulator</code> with <code>signals</code> and
<code>advance</code>, or its C kernel): at each sample instant <code>t_k = k sample_period</code>
the block reads the pose <code>x, y, theta</code>, sets and holds until <code>t_{k+1}</code> the
commands <code>v, omega</code> and the signals <code>w, z1, z2, zd1, zd2, delta_d, V</code>, all
evaluated with the phase <code>phi_k</code>, and computes the phase of the next sample
<code>phi_{k+1} = phi_k + int_{t_k}^{t_{k+1}} phi' dt</code> with the pose (so <code>w</code>) held
at its sampled value: with <code>x = 2 alpha1 T</code>, <code>m = delta_min^2</code> and
<code>q = m expm1(x)/delta_d(t_k)^2</code></p>
<pre>
  phi' = w (k + rho) + k w (1 + w^2)/delta_d^2                    (15)-(16), polar form
  int phi' dt = w (k T + ln(delta_d(t_k+T)/delta_d(t_k))) + k w (1 + w^2) int dt/delta_d^2
  ln(delta_d(t_k+T)^2/delta_d(t_k)^2) = ln(1 + q) - x
  int dt/delta_d^2 = ln(1 + q)/(2 alpha1 m)               (q > 1)
                   = expm1(x)/(2 alpha1 delta_d(t_k)^2) ln(1 + q)/q   (q <= 1; exact for m = 0)
</pre>
<p>with <code>phi_0 = phase0</code>. <code>expm1</code> and <code>ln(1 + q)</code> are written so
that they keep full precision for small arguments (<code>expm1(x) = 2 sinh(x/2) exp(x/2)</code>;
<code>ln(1 + q)/q</code> by its series to <code>q^17</code> for <code>q &lt; 0.1</code>, truncation
below <code>1e-18</code>, so that no <code>1 + q</code> is rounded where it matters; Goldberg's <code>ln(u) q/(u - 1)</code> would not survive the symbolic
simplification of <code>(1 + q) - 1</code> to <code>q</code>).
The outputs at <code>t_k</code> depend directly on the inputs at <code>t_k</code> (the sample is
taken with the inputs set for that instant); between samples they do not depend on the inputs.
<code>alpha1</code> and <code>sample_period</code> must be positive.</p>
</html>"));
end DixonController;
