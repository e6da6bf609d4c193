model Underdetermined "An algebraic variable without an equation"
  Real x(start=1) "State";
  Real z "Algebraic variable without an equation";
equation
  der(x) = -x*z;
end Underdetermined;
