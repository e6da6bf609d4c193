model Switching "If-expressions (no events) on a state, on time, and on an algebraic variable"
  parameter Real t_switch(unit="s") = 1 "Time at which the source switches";
  input Real u(start=0) "Input";
  output Real y "Algebraic output depending on a condition on the algebraic variable s";
  Real x(start=0) "State";
  Real s "Algebraic variable used only inside a condition";
equation
  s = u - x;
  y = if s > 0 then x else -x;
  der(x) = (if time < t_switch then 1 else -1) + (if x > 2 then -x else 0);
end Switching;
