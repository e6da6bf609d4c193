model LinearLoop "A 2x2 linear algebraic loop, solved symbolically: a = (2u + x)/3, b = (u - x)/3"
  parameter Real c = 2 "Coefficient of b in the second equation";
  input Real u(start=0) "Input";
  output Real a "Algebraic output";
  output Real b "Algebraic output";
  Real x(start=1) "State";
equation
  a + b = u;
  a - c*b = x;
  der(x) = -a;
end LinearLoop;
