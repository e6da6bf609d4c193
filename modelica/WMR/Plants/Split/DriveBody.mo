within WMR.Plants.Split;
model DriveBody "The body of MotorDriven: wheel torques in, pose, velocities and wheel speeds out"
  import SI = WMR.Units;
  extends WMR.Plants.BaseClasses.BodyParameters;
  extends WMR.Plants.BaseClasses.MotorParameters;
  extends WMR.Plants.BaseClasses.BodyOutputs;
  input SI.Torque tau_R(start=0) "Torque on the right wheel (from the gearbox)";
  input SI.Torque tau_L(start=0) "Torque on the left wheel (from the gearbox)";
  WMR.Components.DiffDriveBody body(m=m, I=I, d=d, r=r, L=L, J=J_w + N^2*J_m, f_v=f_v, f_omega=f_omega) "Robot body with wheel and reflected rotor inertia";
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
  annotation(Documentation(info="<html><p>The <code>DiffDriveBody</code> of
<code>MotorDriven</code> with the same inertia per wheel <code>J = J_w + N^2 J_m</code>
(the motor parameters enter through <code>J_w</code>, <code>J_m</code> and <code>N</code>
only), driven by the wheel torques of <code>Gearbox</code>. States:
<code>x, y, theta, v, omega</code>.</p></html>"));
end DriveBody;
