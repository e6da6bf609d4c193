model Sample "A when-equation on sample(): time events are not supported"
  Real x(start=1) "State";
  discrete Real xs(start=0) "Sampled state";
equation
  der(x) = -x;
  when sample(0, 0.1) then
    xs = x;
  end when;
end Sample;
