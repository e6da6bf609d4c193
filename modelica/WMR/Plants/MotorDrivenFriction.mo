within WMR.Plants;
model MotorDrivenFriction "MotorDriven with Coulomb, viscous and static friction at each wheel and a voltage-limited armature amplifier"
  extends WMR.Plants.BaseClasses.BodyParameters;
  extends WMR.Plants.BaseClasses.MotorParameters;
  extends WMR.Plants.BaseClasses.FrictionParameters;
  extends WMR.Plants.BaseClasses.BodyOutputs;
  parameter WMR.Units.MomentOfInertia J = J_w + N^2*J_m "Inertia rotating with each wheel: wheel plus reflected rotor (computed)";
  parameter WMR.Units.MomentOfInertia M_s = r^2/4*((m + 2*J/r^2) + (I + 2*J*L^2/r^2)/L^2) "Diagonal entry of the mass matrix in wheel speeds (computed)";
  parameter WMR.Units.MomentOfInertia M_c = r^2/4*((m + 2*J/r^2) - (I + 2*J*L^2/r^2)/L^2) "Off-diagonal entry of the mass matrix in wheel speeds (computed)";
  input WMR.Units.Voltage V_R(start=0) "Armature voltage command of the right motor (before the amplifier limit)";
  input WMR.Units.Voltage V_L(start=0) "Armature voltage command of the left motor (before the amplifier limit)";
  output WMR.Units.Current i_R(start=0) "Armature current of the right motor";
  output WMR.Units.Current i_L(start=0) "Armature current of the left motor";
  output WMR.Units.Voltage V_R_applied "Armature voltage of the right motor after the amplifier limit";
  output WMR.Units.Voltage V_L_applied "Armature voltage of the left motor after the amplifier limit";
  output WMR.Units.Torque tau_f_R "Friction torque at the right wheel, against its rotation (the holding torque while it sticks)";
  output WMR.Units.Torque tau_f_L "Friction torque at the left wheel, against its rotation (the holding torque while it sticks)";
  output Real stuck_R "1 while the right wheel sticks, else 0";
  output Real stuck_L "1 while the left wheel sticks, else 0";
  WMR.Units.Torque tau_R "Motor torque at the right wheel";
  WMR.Units.Torque tau_L "Motor torque at the left wheel";
  WMR.Units.Torque u_R "Motor torque at the right wheel less the body's viscous and Coriolis terms (generalized force)";
  WMR.Units.Torque u_L "Motor torque at the left wheel less the body's viscous and Coriolis terms (generalized force)";
  WMR.Units.Torque g_R "Sliding friction of the right wheel, breakaway direction from u_R (used for the left wheel's holding torque)";
  WMR.Units.Torque g_L "Sliding friction of the left wheel, breakaway direction from u_L (used for the right wheel's holding torque)";
  WMR.Units.Torque h_R "Torque the right wheel's friction must exert to hold it at rest";
  WMR.Units.Torque h_L "Torque the left wheel's friction must exert to hold it at rest";
  WMR.Units.Torque s_R "Sliding friction torque of the right wheel";
  WMR.Units.Torque s_L "Sliding friction torque of the left wheel";
  Real a_R(unit="rad/s2") "Angular acceleration of the right wheel";
  Real a_L(unit="rad/s2") "Angular acceleration of the left wheel";
equation
  // amplifier: the applied armature voltage is the command limited to +-V_max
  V_R_applied = min(max(V_R, -V_max), V_max);
  V_L_applied = min(max(V_L, -V_max), V_max);
  L_a*der(i_R) = V_R_applied - R_a*i_R - k*N*w_R;
  L_a*der(i_L) = V_L_applied - R_a*i_L - k*N*w_L;
  tau_R = eta*N*k*i_R;
  tau_L = eta*N*k*i_L;
  // body: the wheel speeds are the states (rolling without slipping)
  v = r*(w_R + w_L)/2;
  omega = r*(w_R - w_L)/(2*L);
  der(x) = v*cos(theta);
  der(y) = v*sin(theta);
  der(theta) = omega;
  // M_w der([w_R; w_L]) = [u_R - tau_f_R; u_L - tau_f_L], M_w = [M_s, M_c; M_c, M_s]
  u_R = tau_R - r/2*((f_v*v - m*d*omega^2) + (f_omega*omega + m*d*omega*v)/L);
  u_L = tau_L - r/2*((f_v*v - m*d*omega^2) - (f_omega*omega + m*d*omega*v)/L);
  // holding torques: the other wheel held (if it is at rest and its own torque is within tau_S) or sliding
  g_R = (if w_R >= w_small then tau_C elseif w_R <= -w_small then -tau_C elseif u_R >= 0 then tau_C else -tau_C) + c_w*w_R;
  g_L = (if w_L >= w_small then tau_C elseif w_L <= -w_small then -tau_C elseif u_L >= 0 then tau_C else -tau_C) + c_w*w_L;
  h_R = u_R - M_c*(if w_L > -w_small and w_L < w_small and abs(u_L) <= tau_S then 0 else (u_L - g_L)/M_s);
  h_L = u_L - M_c*(if w_R > -w_small and w_R < w_small and abs(u_R) <= tau_S then 0 else (u_R - g_R)/M_s);
  // sliding friction: against the motion, or against the holding torque at breakaway
  s_R = (if w_R >= w_small then tau_C elseif w_R <= -w_small then -tau_C elseif h_R >= 0 then tau_C else -tau_C) + c_w*w_R;
  s_L = (if w_L >= w_small then tau_C elseif w_L <= -w_small then -tau_C elseif h_L >= 0 then tau_C else -tau_C) + c_w*w_L;
  // modes: stuck while at rest and the holding torque is within the static limit
  stuck_R = if w_R > -w_small and w_R < w_small and abs(h_R) <= tau_S then 1 else 0;
  stuck_L = if w_L > -w_small and w_L < w_small and abs(h_L) <= tau_S then 1 else 0;
  a_R = if w_R > -w_small and w_R < w_small and abs(h_R) <= tau_S then 0
        elseif w_L > -w_small and w_L < w_small and abs(h_L) <= tau_S then (u_R - s_R)/M_s
        else (M_s*(u_R - s_R) - M_c*(u_L - s_L))/(M_s^2 - M_c^2);
  a_L = if w_L > -w_small and w_L < w_small and abs(h_L) <= tau_S then 0
        elseif w_R > -w_small and w_R < w_small and abs(h_R) <= tau_S then (u_L - s_L)/M_s
        else (M_s*(u_L - s_L) - M_c*(u_R - s_R))/(M_s^2 - M_c^2);
  tau_f_R = if w_R > -w_small and w_R < w_small and abs(h_R) <= tau_S then u_R - M_c*a_L else s_R;
  tau_f_L = if w_L > -w_small and w_L < w_small and abs(h_L) <= tau_S then u_L - M_c*a_R else s_L;
  der(w_R) = a_R;
  der(w_L) = a_L;
  annotation(Documentation(info="<html>
<p>The motor-driven robot of <code>MotorDriven</code> (same parameters, inputs and outputs)
with friction at each wheel and an armature amplifier that limits the voltage. Written as
flat equations with the wheel speeds as states, so that a stuck wheel's speed stays exactly
where it stuck (exactly zero when it never moved).</p>
<pre>
  V_applied = min(max(V, -V_max), V_max)                       (amplifier)
  L_a der(i) = V_applied - R_a i - k N w,   tau = eta N k i      (each armature)
  [M_s, M_c; M_c, M_s] der([w_R; w_L]) = [u_R - tau_f_R; u_L - tau_f_L]
  u_R, u_L = tau_R, tau_L - (r/2) (c_v +- c_omega/L),  c_v = f_v v - m d omega^2,
                                                      c_omega = f_omega omega + m d omega v
  M_s, M_c = (r^2/4) (m + 2 J/r^2 +- (I + 2 J L^2/r^2)/L^2),   J = J_w + N^2 J_m
  v = r (w_R + w_L)/2,   omega = r (w_R - w_L)/(2 L)
</pre>
<p>This is <code>MotorDriven</code>'s body in wheel coordinates (the transformation of its
mass matrix with <code>[v; omega] = T [w_R; w_L]</code>; <code>T' B = I</code>).</p>
<p><b>Friction</b> (as <code>Modelica.Mechanics.Rotational.Components.BearingFriction</code>:
sliding forward, stuck, sliding backward). Sliding: <code>tau_f = tau_C sign(w) + c_w w</code>.
A wheel sticks while it is at rest and the torque its friction must exert to hold it,
<code>h</code>, stays within <code>+-tau_S</code>; it breaks away, against <code>h</code>, when
<code>|h| &gt; tau_S</code>; a sliding wheel sticks again when its speed reaches zero with
<code>|h| &lt;= tau_S</code>. The wheels are coupled by the mass matrix: the holding torque of
a stuck wheel is <code>h_R = u_R - M_c der(w_L)</code> with the other wheel's acceleration
from its own equation (zero if it sticks too), solved here in closed form for the four
combinations of modes (no algebraic loop).</p>
<p><b>Limitations.</b> The front end has no discrete states, so the mode is not stored
(no <code>pre</code>): it is decided from the state at every instant with if-expressions on
relations (event indicators). &quot;At rest&quot; is therefore the band
<code>|w| &lt; w_small</code> (a Karnopp model): a wheel that stops from sliding sticks on
entering the band and keeps the speed it had there (at most <code>w_small</code>, 0.1 mm/s at
the rim), where the ideal element would hold it at exactly zero; a wheel that never moved stays
at exactly zero. There is no breakaway hysteresis (the Standard Library keeps a starting wheel
sliding while the torque exceeds <code>tau_C</code>): here it sticks again if the holding torque
falls back below <code>tau_S</code> inside the band. When both wheels are at rest, each one's
holding torque is computed with the other held if the other's own torque is within
<code>tau_S</code>, else sliding; the mass-matrix coupling <code>M_c/M_s</code> is 2 % with the
default parameters, so this decides a mode differently from the exact complementarity
problem only for torques within about 2 % of the static limit on both wheels at once.</p>
<p>The gear efficiency <code>eta</code> is applied in both directions as in
<code>MotorDriven</code>. Outputs beyond <code>MotorDriven</code>'s: the applied voltages, the
friction torques and the stuck flags. States: <code>x, y, theta, w_R, w_L, i_R, i_L</code>.</p>
</html>"));
end MotorDrivenFriction;
