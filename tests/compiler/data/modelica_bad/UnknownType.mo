model UnknownType "Declares a variable of a type that does not exist"
  Real x(start=1) "State";
  Foo.Bar z "Variable of an unknown type";
equation
  der(x) = -x;
end UnknownType;
