within WMR.Plants;
package BaseClasses "Parameter sets and outputs shared by the plant models"
  partial model BodyParameters "Parameters of the robot body (Pioneer 3-DX-sized defaults)"
    parameter WMR.Units.Mass m = 9 "Robot mass (Pioneer 3-DX data sheet: 9 kg)";
    parameter WMR.Units.MomentOfInertia I = 0.26 "Moment of inertia about the vertical axis through the axle midpoint (estimate: uniform 0.455 m x 0.381 m box of 9 kg)";
    parameter WMR.Units.Length d = 0 "Distance of the centre of mass ahead of the axle midpoint (estimate: on the axle)";
    parameter WMR.Units.Distance r = 0.0975 "Wheel radius (Pioneer 3-DX data sheet: 195 mm wheel diameter)";
    parameter WMR.Units.Distance L = 0.165 "Half the track, axle midpoint to wheel (estimate: 0.33 m track)";
    parameter WMR.Units.TranslationalDampingConstant f_v = 0.1 "Viscous friction coefficient of the forward motion (estimate)";
    parameter WMR.Units.RotationalDampingConstant f_omega = 0.01 "Viscous friction coefficient of the turning motion (estimate)";
    annotation(Documentation(info="<html><p>Mass, inertia, geometry and viscous friction of
the robot body. <code>I</code> is the inertia about the axle midpoint; the centre of mass is
a distance <code>d</code> ahead of it.</p></html>"));
  end BodyParameters;

  partial model MotorParameters "Parameters of the two identical drive trains"
    parameter WMR.Units.Resistance R_a = 0.71 "Armature resistance (estimate: 12 V brushed gearmotor of the Pittman GM9236 class)";
    parameter WMR.Units.Inductance L_a = 0.66e-3 "Armature inductance (estimate: 12 V brushed gearmotor of the Pittman GM9236 class)";
    parameter WMR.Units.ElectricalTorqueConstant k = 0.023 "Motor torque constant = back-EMF constant (estimate: gives a no-load wheel speed of 13.6 rad/s, 1.3 m/s, at 12 V)";
    parameter WMR.Units.MomentOfInertia J_m = 7.1e-6 "Rotor moment of inertia (estimate)";
    parameter WMR.Units.MomentOfInertia J_w = 2.4e-3 "Wheel moment of inertia about its axis (estimate: 0.5 kg disc of radius r)";
    parameter WMR.Units.TransmissionRatio N = 38.3 "Gear ratio motor speed/wheel speed (estimate: 38.3:1, the figure given for the Pioneer 3-DX gearmotor in the project brief, not verified against a data sheet)";
    parameter WMR.Units.Efficiency eta = 0.8 "Gear efficiency (estimate)";
    annotation(Documentation(info="<html><p>Armature, motor constant, inertias and gear of
each drive train (12 V armature-controlled DC motor, gearbox, wheel).</p></html>"));
  end MotorParameters;

  partial model FrictionParameters "Wheel friction and armature amplifier of the friction plant"
    parameter WMR.Units.Torque tau_C = 0.2 "Coulomb (sliding) friction torque at each wheel (estimate: rolling resistance 0.02 m g r/2 = 0.086 N.m plus a gearmotor no-load current of about 0.2 A, 0.14 N.m at the wheel)";
    parameter WMR.Units.Torque tau_S = 0.3 "Static (breakaway) friction torque at each wheel, tau_S >= tau_C (estimate: 1.5 tau_C)";
    parameter WMR.Units.RotationalDampingConstant c_w = 1e-3 "Viscous friction coefficient of each wheel bearing and gear, on top of f_v and f_omega of the body (estimate)";
    parameter WMR.Units.Voltage V_max = 12 "Armature amplifier limit |V| <= V_max (the 12 V rated voltage of the drive motors, MotorParameters)";
    annotation(Documentation(info="<html><p>Friction at each wheel as the Modelica Standard
Library's <code>Rotational.Components.BearingFriction</code> describes it (sliding friction
<code>tau_C + c_w |w|</code> against the motion, sticking while the holding torque stays within
<code>tau_S</code>), and the voltage limit of the armature amplifier. The friction values are
estimates for a Pioneer 3-DX-sized robot; measure breakaway and coast-down torques to replace
them.</p></html>"));
  end FrictionParameters;

  partial model BodyOutputs "Pose, velocities and wheel speeds as outputs"
    output WMR.Units.Length x "x coordinate of the axle midpoint in the world frame";
    output WMR.Units.Length y "y coordinate of the axle midpoint in the world frame";
    output WMR.Units.Angle theta "Heading angle (from the world x axis)";
    output WMR.Units.Velocity v "Forward velocity of the axle midpoint";
    output WMR.Units.AngularVelocity omega "Angular velocity of the body";
    output WMR.Units.AngularVelocity w_R "Right wheel angular velocity (v + L*omega)/r";
    output WMR.Units.AngularVelocity w_L "Left wheel angular velocity (v - L*omega)/r";
    annotation(Documentation(info="<html><p>The outputs of the dynamic plants; all states
start at zero.</p></html>"));
  end BodyOutputs;

  annotation(Documentation(info="<html><p>Partial models that declare the parameters and
outputs shared by <code>RigidBody</code>, <code>MotorDriven</code> and
<code>MotorDrivenFlat</code> and <code>MotorDrivenFriction</code>, so their defaults are defined once.</p></html>"));
end BaseClasses;
