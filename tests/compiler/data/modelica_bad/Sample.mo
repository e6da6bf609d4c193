model Sample "A when-equation on sample() whose interval is a state: start and interval must be parameter expressions"
  Real x(start=1) "State";
  discrete Real xs(start=0) "Sampled state";
equation
  der(x) = -x;
  when sample(0, x) then
    xs = x;
  end when;
end Sample;
