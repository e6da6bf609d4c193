within WMR.Plants.Split;
model MotorStage "The two armature-controlled DC motors of MotorDriven, cut at their shafts"
  import SI = WMR.Units;
  extends WMR.Plants.BaseClasses.MotorParameters;
  input SI.Voltage V_R(start=0) "Armature voltage of the right motor";
  input SI.Voltage V_L(start=0) "Armature voltage of the left motor";
  input SI.AngularVelocity w_mR(start=0) "Right motor shaft speed (from the gearbox)";
  input SI.AngularVelocity w_mL(start=0) "Left motor shaft speed (from the gearbox)";
  output SI.Torque tau_mR "Torque of the right motor on its shaft";
  output SI.Torque tau_mL "Torque of the left motor on its shaft";
  output SI.Current i_R "Armature current of the right motor";
  output SI.Current i_L "Armature current of the left motor";
  WMR.Components.SignalVoltage source_R "Right armature voltage";
  WMR.Components.SignalVoltage source_L "Left armature voltage";
  WMR.Components.Ground ground "Common electrical ground";
  WMR.Components.DCMotor motR(R_a=R_a, L_a=L_a, k=k) "Right drive motor";
  WMR.Components.DCMotor motL(R_a=R_a, L_a=L_a, k=k) "Left drive motor";
  WMR.Plants.Split.ImposedSpeed shaft_R "Right shaft, turned by the gearbox";
  WMR.Plants.Split.ImposedSpeed shaft_L "Left shaft, turned by the gearbox";
equation
  source_R.V = V_R;
  source_L.V = V_L;
  connect(source_R.p, motR.p);
  connect(source_R.n, motR.n);
  connect(source_L.p, motL.p);
  connect(source_L.n, motL.n);
  connect(source_R.n, ground.p);
  connect(source_L.n, ground.p);
  connect(motR.flange, shaft_R.flange);
  connect(motL.flange, shaft_L.flange);
  shaft_R.w = w_mR;
  shaft_L.w = w_mL;
  tau_mR = shaft_R.tau;
  tau_mL = shaft_L.tau;
  i_R = motR.i;
  i_L = motL.i;
  annotation(Documentation(info="<html><p>The armature circuits of <code>MotorDriven</code>:
<code>L_a der(i_R) = V_R - R_a i_R - k w_mR</code>, shaft torque <code>tau_mR = k i_R</code>
(likewise left). States: <code>i_R, i_L</code>. The rotor inertia is reflected into
<code>DriveBody</code>, as in <code>MotorDriven</code>.</p></html>"));
end MotorStage;
