within WMR.Plants;
model MotorDrivenFlat "MotorDriven written as flat equations (reference for the component model)"
  import SI = WMR.Units;
  extends WMR.Plants.BaseClasses.BodyParameters;
  extends WMR.Plants.BaseClasses.MotorParameters;
  extends WMR.Plants.BaseClasses.BodyOutputs;
  parameter SI.MomentOfInertia J = J_w + N^2*J_m "Inertia rotating with each wheel: wheel plus reflected rotor (computed)";
  input SI.Voltage V_R(start=0) "Armature voltage of the right motor";
  input SI.Voltage V_L(start=0) "Armature voltage of the left motor";
  output SI.Current i_R(start=0) "Armature current of the right motor";
  output SI.Current i_L(start=0) "Armature current of the left motor";
  SI.Torque tau_R "Torque on the right wheel";
  SI.Torque tau_L "Torque on the left wheel";
equation
  der(x) = v*cos(theta);
  der(y) = v*sin(theta);
  der(theta) = omega;
  w_R = (v + L*omega)/r;
  w_L = (v - L*omega)/r;
  L_a*der(i_R) = V_R - R_a*i_R - k*N*w_R;
  L_a*der(i_L) = V_L - R_a*i_L - k*N*w_L;
  tau_R = eta*N*k*i_R;
  tau_L = eta*N*k*i_L;
  (m + 2*J/r^2)*der(v) - m*d*omega^2 + f_v*v = (tau_R + tau_L)/r;
  (I + 2*J*L^2/r^2)*der(omega) + m*d*omega*v + f_omega*omega = L*(tau_R - tau_L)/r;
  annotation(Documentation(info="<html>
<p>The equations of <code>MotorDriven</code> written directly, without components; used to
check the component-built model. See <code>MotorDriven</code> for the equations and
parameter sources.</p>
</html>"));
end MotorDrivenFlat;
