within WMR.Plants;
package BaseClasses "Parameter sets and outputs shared by the plant models"
  annotation(Documentation(info="<html><p>Partial models that declare the parameters and
outputs shared by <code>RigidBody</code>, <code>MotorDriven</code> and
<code>MotorDrivenFlat</code> and <code>MotorDrivenFriction</code>, so their defaults are defined once.</p></html>"));
end BaseClasses;
