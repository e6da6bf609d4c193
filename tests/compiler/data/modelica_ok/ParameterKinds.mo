model ParameterKinds "Parameter kinds: literal, final, constant, Integer, start-only, and a start value from a parameter"
  constant Real c = 2 "A constant: substituted";
  parameter Real a = 3 "Literal binding: settable";
  final parameter Real f = 5 "Final: substituted";
  parameter Integer n = 4 "Integer: substituted";
  parameter Real s(start=7) "No binding, start only: settable";
  parameter Real x0 = 0.5 "Start value of x";
  Real x(start=2*x0) "State whose start value is a parameter expression";
equation
  der(x) = -(a + f + c + n + s)*x;
end ParameterKinds;
