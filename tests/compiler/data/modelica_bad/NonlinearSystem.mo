model NonlinearSystem "Two algebraic variables coupled nonlinearly"
  Real x(start=1) "State";
  Real a "Algebraic variable";
  Real b "Algebraic variable";
equation
  der(x) = -a;
  a + b = x;
  a*b = 1;
end NonlinearSystem;
