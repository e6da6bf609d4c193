within WMR.Plants.BaseClasses;
partial model BodyParameters "Parameters of the robot body (Pioneer 3-DX-sized defaults)"
  import SI = WMR.Units;
  parameter SI.Mass m = 9 "Robot mass (Pioneer 3-DX data sheet: 9 kg)";
  parameter SI.MomentOfInertia I = 0.26 "Moment of inertia about the vertical axis through the axle midpoint (estimate: uniform 0.455 m x 0.381 m box of 9 kg)";
  parameter SI.Length d = 0 "Distance of the centre of mass ahead of the axle midpoint (estimate: on the axle)";
  parameter SI.Distance r = 0.0975 "Wheel radius (Pioneer 3-DX data sheet: 195 mm wheel diameter)";
  parameter SI.Distance L = 0.165 "Half the track, axle midpoint to wheel (estimate: 0.33 m track)";
  parameter SI.TranslationalDampingConstant f_v = 0.1 "Viscous friction coefficient of the forward motion (estimate)";
  parameter SI.RotationalDampingConstant f_omega = 0.01 "Viscous friction coefficient of the turning motion (estimate)";
  annotation(Documentation(info="<html><p>Mass, inertia, geometry and viscous friction of
the robot body. <code>I</code> is the inertia about the axle midpoint; the centre of mass is
a distance <code>d</code> ahead of it.</p></html>"));
end BodyParameters;
