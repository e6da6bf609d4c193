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

  model Released "A level released from h0 (an initial equation instead of a start value)"
    parameter Real a = 0.5 "Decay rate";
    parameter Real h0 = 2.0 "Initial level";
    input Real q(start = 0) "Inflow";
    output Real h "Level";
  initial equation
    h = h0;
  equation
    der(h) = q - a*h;
  end Released;

  model Settled "A nonlinear spring-damper that starts at rest in its equilibrium under gravity"
    parameter Real m = 2.0 "Mass";
    parameter Real c = 3.0 "Linear stiffness";
    parameter Real c3 = 1.5 "Cubic stiffness";
    parameter Real g = 9.81 "Gravity";
    input Real F(start = 0) "Extra force";
    output Real s "Position (down)";
    output Real v "Velocity";
  initial equation
    der(s) = 0;
    der(v) = 0;
  equation
    der(s) = v;
    m*der(v) = m*g - c*s - c3*s^3 - 0.4*v + F*(1 - exp(-time));
  end Settled;

  model SlipUnicycle "A unicycle whose wheels slip: only a fraction of the commanded velocities reaches the body"
    parameter Real slip = 0.9 "Fraction of the commanded velocities that moves the robot";
    input Real v(start = 0) "Commanded forward velocity";
    input Real omega(start = 0) "Commanded angular velocity";
    output Real x(start = 0) "x coordinate";
    output Real y(start = 0) "y coordinate";
    output Real theta(start = 0) "Heading";
  equation
    der(x) = slip*v*cos(theta);
    der(y) = slip*v*sin(theta);
    der(theta) = slip*omega;
  end SlipUnicycle;
end UserLib;
