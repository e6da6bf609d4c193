within WMR.Plants.Split;
model Gearbox "The two gears of MotorDriven between motor shafts and wheels, with wheel encoders"
  import SI = WMR.Units;
  extends WMR.Plants.BaseClasses.MotorParameters;
  input SI.Torque tau_mR(start=0) "Torque of the right motor on its shaft";
  input SI.Torque tau_mL(start=0) "Torque of the left motor on its shaft";
  input SI.AngularVelocity w_R(start=0) "Right wheel speed (from the body)";
  input SI.AngularVelocity w_L(start=0) "Left wheel speed (from the body)";
  output SI.Torque tau_R "Torque driving the right wheel";
  output SI.Torque tau_L "Torque driving the left wheel";
  output SI.AngularVelocity w_mR "Right motor shaft speed";
  output SI.AngularVelocity w_mL "Left motor shaft speed";
  output SI.Angle phi_R(start=0) "Right wheel angle (the encoder on the gear output shaft)";
  output SI.Angle phi_L(start=0) "Left wheel angle (the encoder on the gear output shaft)";
  WMR.Components.TorqueSource motor_R "Right motor torque on the gear input";
  WMR.Components.TorqueSource motor_L "Left motor torque on the gear input";
  WMR.Components.IdealGear gear_R(ratio=N, eta=eta) "Right gearbox";
  WMR.Components.IdealGear gear_L(ratio=N, eta=eta) "Left gearbox";
  WMR.Plants.Split.ImposedSpeed wheel_R "Right wheel, turned by the body";
  WMR.Plants.Split.ImposedSpeed wheel_L "Left wheel, turned by the body";
equation
  motor_R.tau = tau_mR;
  motor_L.tau = tau_mL;
  connect(motor_R.flange, gear_R.flange_a);
  connect(motor_L.flange, gear_L.flange_a);
  connect(gear_R.flange_b, wheel_R.flange);
  connect(gear_L.flange_b, wheel_L.flange);
  wheel_R.w = w_R;
  wheel_L.w = w_L;
  tau_R = wheel_R.tau;
  tau_L = wheel_L.tau;
  w_mR = gear_R.flange_a.w;
  w_mL = gear_L.flange_a.w;
  der(phi_R) = w_R;
  der(phi_L) = w_L;
  annotation(Documentation(info="<html><p>The actuator between motor stage and body:
<code>tau_R = eta N tau_mR</code>, <code>w_mR = N w_R</code> (likewise left), the
<code>IdealGear</code> of <code>MotorDriven</code>. Only <code>N</code> and <code>eta</code> of
the motor parameters enter. The wheel encoders on the gear output shafts integrate the wheel
speeds to the wheel angles <code>phi_R</code>, <code>phi_L</code> (the states; the odometry of
a real robot counts them); they do not act back on the drive train.</p></html>"));
end Gearbox;
