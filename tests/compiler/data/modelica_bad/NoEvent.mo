model NoEvent "Uses noEvent, which pymoca's CasADi backend does not know"
  Real x(start=1) "State";
equation
  der(x) = noEvent(if x > 0 then -x else x);
end NoEvent;
