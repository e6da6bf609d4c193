within WMR.Plants;
model MotorDriven "Differential-drive robot driven by two armature-controlled DC motors through gears"
  import SI = WMR.Units;
  extends WMR.Plants.BaseClasses.BodyParameters;
  extends WMR.Plants.BaseClasses.MotorParameters;
  extends WMR.Plants.BaseClasses.BodyOutputs;
  input SI.Voltage V_R(start=0) "Armature voltage of the right motor";
  input SI.Voltage V_L(start=0) "Armature voltage of the left motor";
  output SI.Current i_R "Armature current of the right motor";
  output SI.Current i_L "Armature current of the left motor";
  WMR.Components.DiffDriveBody body(m=m, I=I, d=d, r=r, L=L, J=J_w + N^2*J_m, f_v=f_v, f_omega=f_omega) "Robot body with wheel and reflected rotor inertia";
  WMR.Components.SignalVoltage source_R "Right armature voltage";
  WMR.Components.SignalVoltage source_L "Left armature voltage";
  WMR.Components.Ground ground "Common electrical ground";
  WMR.Components.DCMotor motR(R_a=R_a, L_a=L_a, k=k) "Right drive motor";
  WMR.Components.DCMotor motL(R_a=R_a, L_a=L_a, k=k) "Left drive motor";
  WMR.Components.IdealGear gear_R(ratio=N, eta=eta) "Right gearbox";
  WMR.Components.IdealGear gear_L(ratio=N, eta=eta) "Left gearbox";
equation
  source_R.V = V_R;
  source_L.V = V_L;
  connect(source_R.p, motR.p);
  connect(source_R.n, motR.n);
  connect(source_L.p, motL.p);
  connect(source_L.n, motL.n);
  connect(source_R.n, ground.p);
  connect(source_L.n, ground.p);
  connect(motR.flange, gear_R.flange_a);
  connect(motL.flange, gear_L.flange_a);
  connect(gear_R.flange_b, body.flange_R);
  connect(gear_L.flange_b, body.flange_L);
  x = body.x;
  y = body.y;
  theta = body.theta;
  v = body.v;
  omega = body.omega;
  w_R = body.flange_R.w;
  w_L = body.flange_L.w;
  i_R = motR.i;
  i_L = motL.i;
  annotation(Documentation(info="<html>
<p>The body of <code>RigidBody</code> driven by two armature-controlled DC motors
(<code>Components.DCMotor</code>: resistor, inductor and EMF) through gears of ratio
<code>N</code> and efficiency <code>eta</code>. With the armature currents as states,</p>
<pre>
  L_a der(i_R) = V_R - R_a i_R - k N w_R,   L_a der(i_L) = V_L - R_a i_L - k N w_L
  w_R = (v + L omega)/r,                    w_L = (v - L omega)/r
  (m + 2 J/r^2) der(v) - m d omega^2 + f_v v = eta N k (i_R + i_L)/r
  (I + 2 J L^2/r^2) der(omega) + m d omega v + f_omega omega = L eta N k (i_R - i_L)/r
  J = J_w + N^2 J_m
</pre>
<p>The model is index 1: the motor shafts carry no inertia state; their speed
<code>N*w_R</code>, <code>N*w_L</code> follows algebraically from the body velocities, and the
rotor inertia is reflected into the body's effective mass matrix as <code>N^2 J_m</code> per
wheel (ideal reflection, the gear efficiency is not applied to it). States:
<code>x, y, theta, v, omega, i_R, i_L</code>.</p>
</html>"));
end MotorDriven;
