model WhenEquation "A when-equation with reinit"
  Real x(start=1) "State";
equation
  der(x) = -x;
  when x < 0.5 then
    reinit(x, 1);
  end when;
end WhenEquation;
