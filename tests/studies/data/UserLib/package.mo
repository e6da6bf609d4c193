package UserLib "A user's library, not the project's: two small plants with states, inputs and parameters"
  model Tank "Tank with a linear outlet: A der(h) = q_in - c h"
    parameter Real A = 2.0 "Cross-section area";
    parameter Real c = 0.5 "Outlet coefficient";
    input Real q_in(start = 0) "Inflow";
    output Real h(start = 1) "Level";
    output Real q_out "Outflow";
  equation
    A*der(h) = q_in - q_out;
    q_out = c*h;
  end Tank;

  model Oscillator "Mass-spring-damper driven by a force"
    parameter Real m = 1.5 "Mass";
    parameter Real k = 4.0 "Spring constant";
    parameter Real d = 0.3 "Damping";
    input Real F(start = 0) "Force";
    output Real s(start = 0.2) "Position";
    output Real v(start = 0) "Velocity";
    output Real a "Acceleration";
  equation
    der(s) = v;
    m*der(v) = F - k*s - d*v;
    a = der(v);
  end Oscillator;
end UserLib;
