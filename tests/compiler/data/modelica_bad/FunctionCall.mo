package FunctionCall "A function inside a package"
  function twice "Doubles its argument"
    input Real a "Argument";
    output Real b "Result";
  algorithm
    b := 2*a;
  end twice;
  model M "Calls a package function"
    Real x(start=1) "State";
  equation
    der(x) = -twice(x);
  end M;
end FunctionCall;
