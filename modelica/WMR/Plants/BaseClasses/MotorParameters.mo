within WMR.Plants.BaseClasses;
partial model MotorParameters "Parameters of the two identical drive trains"
  import SI = WMR.Units;
  parameter SI.Resistance R_a = 0.71 "Armature resistance (estimate: 12 V brushed gearmotor of the Pittman GM9236 class)";
  parameter SI.Inductance L_a = 0.66e-3 "Armature inductance (estimate: 12 V brushed gearmotor of the Pittman GM9236 class)";
  parameter SI.ElectricalTorqueConstant k = 0.023 "Motor torque constant = back-EMF constant (estimate: gives a no-load wheel speed of 13.6 rad/s, 1.3 m/s, at 12 V)";
  parameter SI.MomentOfInertia J_m = 7.1e-6 "Rotor moment of inertia (estimate)";
  parameter SI.MomentOfInertia J_w = 2.4e-3 "Wheel moment of inertia about its axis (estimate: 0.5 kg disc of radius r)";
  parameter SI.TransmissionRatio N = 38.3 "Gear ratio motor speed/wheel speed (estimate: 38.3:1, the figure given for the Pioneer 3-DX gearmotor in the project brief, not verified against a data sheet)";
  parameter SI.Efficiency eta = 0.8 "Gear efficiency (estimate)";
  annotation(Documentation(info="<html><p>Armature, motor constant, inertias and gear of
each drive train (12 V armature-controlled DC motor, gearbox, wheel).</p></html>"));
end MotorParameters;
