"""A user's test file: checks of a plant FMU and of closed-loop runs with wmr-cosim's pytest helpers.

Run it with ``pytest examples/test_my_plant.py``. The fixtures ``project_fmu``, ``open_fmu`` and
``scenario_run`` come from the plugin that installing wmr-cosim registers with pytest (no
conftest.py needed); the assertions from ``orchestrate.testing``. Replace ``Kinematic_ME3.fmu``
with your own FMU (and give ``interface=`` if its variables are named differently).
"""

import math

import numpy as np

from orchestrate.testing import assert_converges, assert_exponential, assert_in_tube

K = 1.0   # the gain k of the scenarios below: Theorem 1 gives V(t) = V(0) exp(-2 k t), eq. (33)


def test_the_plant_is_the_unicycle(project_fmu, open_fmu):
    """der(x, y, theta) = (v cos(theta), v sin(theta), omega), eqs. (1)-(4)."""
    plant = open_fmu(project_fmu("Kinematic_ME3.fmu"))
    plant.initialize()
    xdot = plant.derivatives(0.0, np.array([0.5, -0.2, 0.7]), np.array([0.3, -0.4]))
    assert np.allclose(xdot, [0.3 * math.cos(0.7), 0.3 * math.sin(0.7), -0.4], rtol=1e-14)


def test_the_robot_reaches_the_setpoint(scenario_run):
    res = scenario_run({"initial": [2.0, 1.0, 3.0], "setpoint": [0.5, -0.5, 0.0], "stop_time": 40.0,
                        "controller": {"k": K, "alpha0": 1.0, "alpha1": 0.25}})
    assert_converges(res, position_tol=0.01, heading_tol=math.radians(1.0))


def test_the_lyapunov_function_decays_as_the_theorem_says(scenario_run):
    res = scenario_run({"mode": "continuous", "stop_time": 10.0, "controller": {"k": K}})
    assert_exponential(res, "V", rate=2 * K, rel_tol=1e-6)


def test_a_halved_step_stays_in_the_tube(scenario_run):
    """The zero-order hold of the sampled mode is first order in h: 0.02 s and 0.01 s differ by
    ~1e-3 of the range (measured 1.4e-3 on y), so the tube is 1e-2."""
    coarse = scenario_run({"stop_time": 10.0, "step": 0.02})
    fine = scenario_run({"stop_time": 10.0, "step": 0.01})
    assert_in_tube(coarse, fine, signals=["x", "y", "theta"], rel_tol=1e-2)
