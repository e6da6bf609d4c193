model Unparsable "A missing semicolon after the declaration of x"
  Real x(start=1) "state"
equation
  der(x) = -x;
end Unparsable;
