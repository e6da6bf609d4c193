model NonlinearLoop "An algebraic variable defined implicitly by a nonlinear equation"
  Real x(start=1) "State";
  Real z "Algebraic variable: z + z^3 = x";
equation
  der(x) = -z;
  z + z^3 = x;
end NonlinearLoop;
