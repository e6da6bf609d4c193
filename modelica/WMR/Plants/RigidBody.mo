within WMR.Plants;
model RigidBody "Differential-drive robot driven by wheel torques"
  import SI = WMR.Units;
  extends WMR.Plants.BaseClasses.BodyParameters;
  extends WMR.Plants.BaseClasses.BodyOutputs;
  input SI.Torque tau_R(start=0) "Torque on the right wheel";
  input SI.Torque tau_L(start=0) "Torque on the left wheel";
  WMR.Components.DiffDriveBody body(m=m, I=I, d=d, r=r, L=L, J=0, f_v=f_v, f_omega=f_omega) "Robot body (wheel inertia neglected)";
  WMR.Components.TorqueSource torque_R "Right wheel drive torque";
  WMR.Components.TorqueSource torque_L "Left wheel drive torque";
equation
  torque_R.tau = tau_R;
  torque_L.tau = tau_L;
  connect(torque_R.flange, body.flange_R);
  connect(torque_L.flange, body.flange_L);
  x = body.x;
  y = body.y;
  theta = body.theta;
  v = body.v;
  omega = body.omega;
  w_R = body.flange_R.w;
  w_L = body.flange_L.w;
  annotation(Documentation(info="<html>
<p>Rigid-body dynamics <code>M der(v) + V_m(v) v + F v = B tau</code> of a differential-drive
robot with <code>v = [v, omega]</code>, <code>M = diag(m, I)</code>,
<code>V_m = [0, -m d omega; m d omega, 0]</code>, <code>F = diag(f_v, f_omega)</code> and
<code>B = (1/r) [1, 1; L, -L]</code>, followed by the kinematics of eqs. (1)-(4) of Dixon,
Jiang, Dawson (2000). Written out:</p>
<pre>
  m der(v) - m d omega^2 + f_v v           = (tau_R + tau_L)/r
  I der(omega) + m d omega v + f_omega omega = L (tau_R - tau_L)/r
</pre>
<p><code>(x, y)</code> is the axle midpoint, the point that obeys the unicycle kinematics;
the centre of mass is a distance <code>d</code> ahead of it and <code>I</code> is the inertia
about the axle midpoint. The wheel inertia is neglected (see <code>MotorDriven</code> for a
model that includes it).</p>
</html>"));
end RigidBody;
