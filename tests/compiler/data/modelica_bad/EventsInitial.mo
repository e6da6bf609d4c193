model EventsInitial "Initial equations in a model with events"
  Real x "State";
equation
  der(x) = if x > 1 then -x else 1 - x;
initial equation
  der(x) = 0;
end EventsInitial;
