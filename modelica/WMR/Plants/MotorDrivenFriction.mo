within WMR.Plants;
model MotorDrivenFriction "MotorDriven with Coulomb, viscous and static friction at each wheel and a voltage-limited armature amplifier"
  import SI = WMR.Units;
  extends WMR.Plants.BaseClasses.BodyParameters;
  extends WMR.Plants.BaseClasses.MotorParameters;
  extends WMR.Plants.BaseClasses.FrictionParameters;
  extends WMR.Plants.BaseClasses.BodyOutputs;
  parameter SI.MomentOfInertia J = J_w + N^2*J_m "Inertia rotating with each wheel: wheel plus reflected rotor (computed)";
  parameter SI.MomentOfInertia M_s = r^2/4*((m + 2*J/r^2) + (I + 2*J*L^2/r^2)/L^2) "Diagonal entry of the mass matrix in wheel speeds (computed)";
  parameter SI.MomentOfInertia M_c = r^2/4*((m + 2*J/r^2) - (I + 2*J*L^2/r^2)/L^2) "Off-diagonal entry of the mass matrix in wheel speeds (computed)";
  input SI.Voltage V_R(start=0) "Armature voltage command of the right motor (before the amplifier limit)";
  input SI.Voltage V_L(start=0) "Armature voltage command of the left motor (before the amplifier limit)";
  output SI.Current i_R(start=0) "Armature current of the right motor";
  output SI.Current i_L(start=0) "Armature current of the left motor";
  output SI.Voltage V_R_applied "Armature voltage of the right motor after the amplifier limit";
  output SI.Voltage V_L_applied "Armature voltage of the left motor after the amplifier limit";
  output SI.Torque tau_f_R "Friction torque at the right wheel, against its rotation (the holding torque while it sticks)";
  output SI.Torque tau_f_L "Friction torque at the left wheel, against its rotation (the holding torque while it sticks)";
  output Boolean stuck_R(start=true) "true (1) while the right wheel sticks, else false (0): the mode of its friction element; at rest at the start";
  output Boolean stuck_L(start=true) "true (1) while the left wheel sticks, else false (0): the mode of its friction element; at rest at the start";
  SI.Torque tau_R "Motor torque at the right wheel";
  SI.Torque tau_L "Motor torque at the left wheel";
  SI.Torque u_R "Motor torque at the right wheel less the body's viscous and Coriolis terms (generalized force)";
  SI.Torque u_L "Motor torque at the left wheel less the body's viscous and Coriolis terms (generalized force)";
  SI.Torque h_R "Torque the right wheel's friction must exert to hold it at rest";
  SI.Torque h_L "Torque the left wheel's friction must exert to hold it at rest";
  SI.Torque s_R "Sliding friction torque of the right wheel";
  SI.Torque s_L "Sliding friction torque of the left wheel";
  Real a_R(unit="rad/s2") "Angular acceleration of the right wheel";
  Real a_L(unit="rad/s2") "Angular acceleration of the left wheel";
  Boolean forward_R "The right wheel turns forward";
  Boolean forward_L "The left wheel turns forward";
equation
  // amplifier: the applied armature voltage is the command limited to +-V_max, with an event at each
  // limit; the noEvent clip in the linear branch keeps |V| <= V_max also while a crossing is being
  // located (the held branch of a relation lags the command by the event tolerance)
  V_R_applied = if V_R > V_max then V_max elseif V_R < -V_max then -V_max else noEvent(min(max(V_R, -V_max), V_max));
  V_L_applied = if V_L > V_max then V_max elseif V_L < -V_max then -V_max else noEvent(min(max(V_L, -V_max), V_max));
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
  // sliding friction: against the motion; from exactly zero speed (a wheel that never moved) against the drive
  forward_R = w_R > 0;
  forward_L = w_L > 0;
  s_R = (if forward_R then tau_C elseif w_R < 0 then -tau_C elseif u_R >= 0 then tau_C else -tau_C) + c_w*w_R;
  s_L = (if forward_L then tau_C elseif w_L < 0 then -tau_C elseif u_L >= 0 then tau_C else -tau_C) + c_w*w_L;
  // holding torques: with the other wheel in its (previous) mode, held or sliding
  h_R = u_R - M_c*(if pre(stuck_L) then 0 else (u_L - s_L)/M_s);
  h_L = u_L - M_c*(if pre(stuck_R) then 0 else (u_R - s_R)/M_s);
  // modes (BearingFriction): stuck stays stuck while |h| <= tau_S; a sliding wheel sticks when its speed
  // crosses zero with |h| <= tau_S; the event iteration settles the two wheels' modes together
  stuck_R = (pre(stuck_R) or change(forward_R)) and abs(h_R) <= tau_S;
  stuck_L = (pre(stuck_L) or change(forward_L)) and abs(h_L) <= tau_S;
  a_R = if stuck_R then 0 elseif stuck_L then (u_R - s_R)/M_s
        else (M_s*(u_R - s_R) - M_c*(u_L - s_L))/(M_s^2 - M_c^2);
  a_L = if stuck_L then 0 elseif stuck_R then (u_L - s_L)/M_s
        else (M_s*(u_L - s_L) - M_c*(u_R - s_R))/(M_s^2 - M_c^2);
  tau_f_R = if stuck_R then u_R - M_c*a_L else s_R;
  tau_f_L = if stuck_L then u_L - M_c*a_R else s_L;
  der(w_R) = a_R;
  der(w_L) = a_L;
  annotation(Documentation(info="<html>
<p>The motor-driven robot of <code>MotorDriven</code> (same parameters, inputs and outputs)
with friction at each wheel and an armature amplifier that limits the voltage. Written as
flat equations with the wheel speeds as states, so that a stuck wheel has exactly zero
acceleration and keeps its speed (zero when it never moved).</p>
<pre>
  V_applied = min(max(V, -V_max), V_max)                       (amplifier, events at the limits)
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
A stuck wheel (<code>stuck_R</code>, <code>stuck_L</code>: Boolean discrete states with <code>pre</code>) stays stuck while the
torque its friction must exert to hold it, <code>h</code>, stays within <code>+-tau_S</code>; it
breaks away when <code>|h| &gt; tau_S</code> and slides the way it is pushed (the friction against
it); a sliding wheel sticks again
when its speed crosses zero with <code>|h| &lt;= tau_S</code>, else it reverses. The wheels are
coupled by the mass matrix: the holding torque of a stuck wheel is
<code>h_R = u_R - M_c der(w_L)</code> with the other wheel's acceleration from its own equation
(zero if it sticks too), solved here in closed form for the four combinations of modes (no
algebraic loop); each wheel's holding torque uses the other's mode before the event, and the event
iteration repeats until neither changes.</p>
<p><b>Limitations.</b> The front end has no <code>reinit</code>: a wheel that sticks after sliding
keeps the speed it had when its crossing of zero was detected, about 1e-10 rad/s past zero (the
build's event hysteresis on relations; 0.01 nm/s at the rim), where the ideal element would hold it
at exactly zero; a wheel that never moved stays at zero. There is no
breakaway hysteresis (the Standard Library keeps a starting wheel sliding while the torque exceeds
<code>tau_C</code>, and has a <code>peak</code> torque): a wheel that broke away and whose speed
crosses zero again with <code>|h| &lt;= tau_S</code> sticks.</p>
<p>The gear efficiency <code>eta</code> is applied in both directions as in
<code>MotorDriven</code>. Outputs beyond <code>MotorDriven</code>'s: the applied voltages, the
friction torques and the stuck flags (Boolean; the FMUs give them as Float64 1 while stuck, else 0). States: <code>x, y, theta, w_R, w_L, i_R, i_L</code>.</p>
</html>"));
end MotorDrivenFriction;
