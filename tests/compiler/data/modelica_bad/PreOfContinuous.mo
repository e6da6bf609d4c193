model PreOfContinuous "pre() of a continuous state"
  Real x(start=1) "State";
  Real y "Algebraic";
equation
  der(x) = -x;
  y = pre(x);
end PreOfContinuous;
