within WMR.Plants.BaseClasses;
partial model FrictionParameters "Wheel friction and armature amplifier of the friction plant"
  import SI = WMR.Units;
  parameter SI.Torque tau_C = 0.2 "Coulomb (sliding) friction torque at each wheel (estimate: rolling resistance 0.02 m g r/2 = 0.086 N.m plus a gearmotor no-load current of about 0.2 A, 0.14 N.m at the wheel)";
  parameter SI.Torque tau_S = 0.3 "Static (breakaway) friction torque at each wheel, tau_S >= tau_C (estimate: 1.5 tau_C)";
  parameter SI.RotationalDampingConstant c_w = 1e-3 "Viscous friction coefficient of each wheel bearing and gear, on top of f_v and f_omega of the body (estimate)";
  parameter SI.Voltage V_max = 12 "Armature amplifier limit |V| <= V_max (the 12 V rated voltage of the drive motors, MotorParameters)";
  annotation(Documentation(info="<html><p>Friction at each wheel as the Modelica Standard
Library's <code>Rotational.Components.BearingFriction</code> describes it (sliding friction
<code>tau_C + c_w |w|</code> against the motion, sticking while the holding torque stays within
<code>tau_S</code>), and the voltage limit of the armature amplifier. The friction values are
estimates for a Pioneer 3-DX-sized robot; measure breakaway and coast-down torques to replace
them.</p></html>"));
end FrictionParameters;
