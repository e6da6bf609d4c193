within WMR.Plants.BaseClasses;
partial model BodyOutputs "Pose, velocities and wheel speeds as outputs"
  import SI = WMR.Units;
  output SI.Length x "x coordinate of the axle midpoint in the world frame";
  output SI.Length y "y coordinate of the axle midpoint in the world frame";
  output SI.Angle theta "Heading angle (from the world x axis)";
  output SI.Velocity v "Forward velocity of the axle midpoint";
  output SI.AngularVelocity omega "Angular velocity of the body";
  output SI.AngularVelocity w_R "Right wheel angular velocity (v + L*omega)/r";
  output SI.AngularVelocity w_L "Left wheel angular velocity (v - L*omega)/r";
  annotation(Documentation(info="<html><p>The outputs of the dynamic plants; all states
start at zero.</p></html>"));
end BodyOutputs;
