"""A plant FMU "from another tool": other variable names and units, used through its interface file.

The test builds the kinematic plant as a foreign FMU would look -- OpenModelica-style names
(``chassis.x``, ``chassis.phi``, ``cmd.v``, ``cmd.w``) and the heading in degrees -- from the
project's own explicit ODE, then runs the regulator on it through an interface TOML and
checks the trajectory against the project's own FMU.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from orchestrate.compiler.fmu_writer import write_me_fmu
from orchestrate.compiler.frontend import load_explicit_ode
from orchestrate.compiler.ode import ExplicitODE, Variable
from orchestrate.controllers.dixon.regulator import DixonRegulator
from orchestrate.controllers.dixon.gains import DixonGains
from orchestrate.cosim.master import simulate
from orchestrate.plant.adapter import PlantError, open_plant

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


def test_renamed_fmu_runs_through_its_interface_file(built_fmus, foreign_fmu):
    gains, goal, start = DixonGains(k=1.0, alpha0=3.0, alpha1=0.4), (0.5, -0.3, 0.2), (-1.0, 0.7, 2.5)
    runs = {}
    for name, path in (("own", built_fmus["Kinematic"]["ME3"]), ("foreign", foreign_fmu)):
        plant = open_plant(path)     # the foreign one picks up Robot.toml beside it
        runs[name] = simulate(plant, DixonRegulator(gains, goal), stop_time=20.0, step=0.01, initial_pose=start)
    assert runs["foreign"].names == runs["own"].names
    np.testing.assert_allclose(runs["foreign"]["theta"][0], start[2], rtol=1e-15)   # start value went in as degrees
    # Same equations, the heading in degrees: agreement to rounding of the unit conversions.
    for c in ("x", "y", "theta", "v", "omega", "V"):
        assert np.max(np.abs(runs["foreign"][c] - runs["own"][c])) < 1e-9, c
    assert runs["foreign"].errors()["position_err"][-1] < 0.01


def test_renamed_fmu_without_interface_file_is_refused_with_a_hint(foreign_fmu, tmp_path):
    lone = tmp_path / "Robot.fmu"
    lone.write_bytes(foreign_fmu.read_bytes())
    with pytest.raises(PlantError, match="match no plant kind.*interface file"):
        open_plant(lone)
