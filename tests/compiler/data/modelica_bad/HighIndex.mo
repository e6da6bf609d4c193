model HighIndex "Two rigidly coupled inertias: an index-2 DAE (needs index reduction)"
  parameter Real J1 = 1 "Inertia 1";
  parameter Real J2 = 2 "Inertia 2";
  input Real tau "Torque on inertia 1";
  Real w1(start=0) "Speed of inertia 1";
  Real w2(start=0) "Speed of inertia 2";
  Real tau_c "Coupling torque";
equation
  J1*der(w1) = tau - tau_c;
  J2*der(w2) = tau_c;
  w1 = w2;
end HighIndex;
