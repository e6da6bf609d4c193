within WMR.Components;
model TorqueSource "Torque source with the torque as input signal"
  import SI = WMR.Units;
  input SI.Torque tau "Torque applied to the connected shaft";
  WMR.Interfaces.Flange flange "Flange the torque acts on";
equation
  flange.tau = -tau;
  annotation(Documentation(info="<html><p>Exerts the input torque <code>tau</code> on
the shaft connected to <code>flange</code> (as
<code>Modelica.Mechanics.Rotational.Sources.Torque</code> without support).</p></html>"));
end TorqueSource;
