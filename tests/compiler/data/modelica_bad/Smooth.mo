model Smooth "Uses smooth()"
  Real x(start=1) "State";
equation
  der(x) = smooth(1, -x);
end Smooth;
