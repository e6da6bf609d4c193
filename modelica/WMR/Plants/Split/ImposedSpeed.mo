within WMR.Plants.Split;
model ImposedSpeed "Flange turned at a given speed; reports the torque it takes"
  import SI = WMR.Units;
  input SI.AngularVelocity w "Speed imposed on the flange";
  output SI.Torque tau "Torque acting on the flange from the connected shaft";
  WMR.Interfaces.Flange flange "Flange whose speed is imposed";
equation
  flange.w = w;
  tau = flange.tau;
  annotation(Documentation(info="<html><p>The load a cut drive train sees: the speed of the
flange comes from the other side of the cut (another FMU), and the torque the shaft exerts on it
is reported back (the sign of <code>DiffDriveBody</code>'s <code>tau_R = flange_R.tau</code>).</p></html>"));
end ImposedSpeed;
