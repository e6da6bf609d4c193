model ArrayLiteral "An array parameter with an array literal"
  parameter Real a[2] = {1, 2} "Coefficients";
  Real x(start=1) "State";
equation
  der(x) = -a[1]*x;
end ArrayLiteral;
