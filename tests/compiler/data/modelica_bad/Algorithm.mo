model Algorithm "An algorithm section"
  Real x(start=1) "State";
  Real y "Assigned in an algorithm";
equation
  der(x) = -y;
algorithm
  y := x;
end Algorithm;
