package Modifiers "Modifiers on the components of a top-level model (pymoca mis-scopes them unless wrapped)"
  model Decay "First-order decay der(x) = -rate*x"
    parameter Real rate = 1 "Decay rate";
    Real x(start=1, unit="m") "Decaying state";
  equation
    der(x) = -rate*x;
  end Decay;

  model Top "Two decays whose rates are bound to top-level parameters"
    parameter Real R(unit="1/s") = 3 "Rate of decay a";
    parameter Real half = R/2 "Rate of decay b: a parameter bound to another parameter";
    Decay a(rate=R) "Decay bound to R";
    Decay b(rate=half) "Decay bound to a dependent parameter";
    output Real xa(unit="m") "State of decay a";
  equation
    xa = a.x;
  end Top;
end Modifiers;
