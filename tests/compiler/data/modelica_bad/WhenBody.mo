model WhenBody "A when-equation whose body is not 'v = expression'"
  Real x(start=1) "State";
  discrete Real a(start=0) "Sampled";
  discrete Real b(start=0) "Sampled";
equation
  der(x) = -x;
  when x < 0.5 then
    a + b = x;
    a = 2*b;
  end when;
end WhenBody;
