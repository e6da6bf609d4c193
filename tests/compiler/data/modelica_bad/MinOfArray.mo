model MinOfArray "min() of one argument"
  Real x(start=1) "State";
equation
  der(x) = -min(x);
end MinOfArray;
