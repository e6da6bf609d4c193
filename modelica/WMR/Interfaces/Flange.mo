within WMR.Interfaces;
connector Flange "Rotational flange described by its angular velocity"
  import SI = WMR.Units;
  SI.AngularVelocity w "Absolute angular velocity of the flange";
  flow SI.Torque tau "Cut torque in the flange (acting on the component)";
  annotation(Documentation(info="<html><p>Rotational connector with the angular
<em>velocity</em> as potential variable and the cut torque as flow variable. Unlike
<code>Modelica.Mechanics.Rotational.Interfaces.Flange</code> it carries no angle: with the
angle, connecting a motor shaft to a wheel whose speed is fixed by the body would give a
constraint between states (a higher-index DAE), and the build chain has no index
reduction. Power into the component through the flange is <code>w*tau</code>.</p></html>"));
end Flange;
