within WMR.Control;
record DixonGains "Gains of the Dixon-Jiang-Dawson (2000) regulator (13)-(17) and its setpoint (7)"
  import SI = WMR.Units;
  parameter Real k(unit="1/s") = 1.0 "Control gain k of (13)-(16); V(t) = V(0)exp(-2 k t) (33); must exceed alpha1 (29)";
  parameter Real alpha0(unit="1") = 3.0 "Initial oscillator radius delta_d(0) of (17), in the units of z (z1 in rad, z2 in m)";
  parameter Real alpha1(unit="1/s") = 0.4 "Decay rate of delta_d (17); the pose converges like exp(-alpha1 t) (39)";
  parameter Real delta_min(unit="1") = 1e-3 "Floor of delta_d = sqrt(alpha0^2 exp(-2 alpha1 t) + delta_min^2); 0 gives exactly (17)";
  parameter SI.Angle phase0 = 0.0 "Direction of z_d(0) = delta_d(0) [cos(phase0), sin(phase0)] (15)";
  parameter SI.Length x_d = 0.0 "Setpoint x coordinate x_cd (7)";
  parameter SI.Length y_d = 0.0 "Setpoint y coordinate y_cd (7)";
  parameter SI.Angle theta_d = 0.0 "Setpoint heading theta_d (7), used as given (no wrapping)";
  annotation(Documentation(info="<html><p>The parameters of <code>DixonRegulator</code>, declared once:
the regulator and <code>WMR.Examples.KinematicClosedLoop</code> both extend this record, so the
defaults (those of the Python controller <code>orchestrate.controllers.dixon.regulator.DixonRegulator</code>)
live in one place.</p></html>"));
end DixonGains;
