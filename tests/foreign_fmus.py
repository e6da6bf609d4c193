"""A plant FMU "from another tool", made at test time: the kinematic plant with OpenModelica-style
names (``chassis.x``, ``chassis.phi``, ``cmd.v``, ``cmd.w``) and the heading in degrees, written from
the project's own explicit ODE, with the interface TOML beside it (fixture ``foreign_fmu``)."""

from __future__ import annotations

import math

import casadi as ca
import pytest

from orchestrate.compiler.fmu_writer import write_me_fmu
from orchestrate.compiler.frontend import load_explicit_ode
from orchestrate.compiler.ode import ExplicitODE, Variable

from conftest import MODELICA_DIR

DEG = math.pi / 180.0
INTERFACE = """
plant = "kinematic"
[inputs]
v = "cmd.v"
omega = { name = "cmd.w", unit = "deg/s" }
[outputs]
x = "chassis.x"
y = "chassis.y"
theta = { name = "chassis.phi", unit = "deg" }
"""


def _foreign_kinematic() -> ExplicitODE:
    """The project's Kinematic ODE with renamed variables and theta, omega in degrees."""
    ode = load_explicit_ode(MODELICA_DIR, "WMR.Plants.Kinematic")
    assert [s.name for s in ode.states] == ["x", "y", "theta"] and [u.name for u in ode.inputs] == ["v", "omega"]
    t, x, u = ca.SX.sym("t"), ca.SX.sym("x", 3), ca.SX.sym("u", 2)
    p = ca.SX.sym("p", len(ode.parameters))
    to_si = ca.diag(ca.vertcat(1, 1, DEG))
    xdot_si, _ = ode.rhs(t, to_si @ x, ca.vertcat(u[0], u[1] * DEG), p)
    rhs = ca.Function("rhs", [t, x, u, p], [ca.solve(to_si, xdot_si), x], ["t", "x", "u", "p"], ["xdot", "y"])
    states = [Variable("chassis.x", "m", "chassis position x"), Variable("chassis.y", "m", "chassis position y"),
              Variable("chassis.phi", "deg", "chassis heading")]
    inputs = [Variable("cmd.v", "m/s", "speed command"), Variable("cmd.w", "deg/s", "turn-rate command")]
    return ExplicitODE("Foreign.Robot", "kinematic robot with foreign names", states, inputs, states,
                       list(ode.parameters), rhs)


@pytest.fixture(scope="module")
def foreign_fmu(tmp_path_factory):
    d = tmp_path_factory.mktemp("foreign")
    fmu = write_me_fmu(_foreign_kinematic(), d / "Robot.fmu")
    (d / "Robot.toml").write_text(INTERFACE)
    return fmu
