"""The PI cascade and the voltage-level law in closed loop with the MotorDriven FMUs, through the master.

Sampled (h = 1 ms: the PI's ZOH design at 300 rad/s needs bandwidth x h < 1, the master's RK4 on the
1076 rad/s armature pole needs h < 2.6 ms, and the CS FMUs are stepped at 1 ms): convergence to the
delta_min floor of Remark 4, |V| <= v_max in every row, also with the rated 12 V limit active.
Continuous (DOP853, rtol 1e-9, atol 1e-10): V3(t) <= V3(0) exp(-2 c t), the identity for K_i = k L_a,
i_d' against finite differences of the recorded i_d, the pose decay rate alpha1.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from orchestrate.controllers.dynamic.cascade import make_backstepping_current
from orchestrate.controllers.dixon.regulator import aligned_phase
from orchestrate.controllers.dynamic.voltage_backstepping import make_voltage_backstepping
from orchestrate.cosim.master import simulate
from orchestrate.plant.adapter import open_plant
from orchestrate.results.result import fitted_rate

START = (-1.0, -1.0, math.pi / 2)  # the default scenario: 1.41 m and 90 degrees off
SETPOINT = (0.0, 0.0, 0.0)
# the default scenario's gains (orchestrate/scenario/data/default_scenario.toml), delta_min = 1e-3 (DixonGains default)
DEFAULT = {"k": 1.0, "alpha0": 3.0, "alpha1": 0.4, "phase0": aligned_phase(START, SETPOINT)}
H = 1e-3
V3_FLOOR = 1e-9  # below this V3 is dominated by the solver's atol = 1e-10 on the currents and velocities
REQUIRED = ("V_R", "V_L", "i_R", "i_L", "i_R_ref", "i_L_ref")


def _run(path, make, params, *, mode="sampled", stop_time, step=H, solver=None):
    plant = open_plant(path)
    ctrl = make(params | ({"sample_time": step} if mode == "sampled" else {}), SETPOINT, plant)
    res = simulate(plant, ctrl, stop_time=stop_time, step=step, mode=mode, initial_pose=START,
                   rtol=1e-9, atol=1e-10, solver=solver)
    assert res.status == "completed"
    return res, ctrl


@pytest.fixture(scope="module")
def motor(built_fmus):
    return built_fmus["MotorDriven"]


@pytest.fixture(scope="module")
def sampled_runs(motor):
    """25 s at h = 1 ms, default gains: the PI cascade on ME3 (master RK4), the voltage law on CS2 (its own integrator).

    RK4 named: since the master's sampled-mode default became CVode, this run was CVode restarted at
    each of the 25 000 samples (56 evaluations of the FMU per step, 10 CPU-s against RK4's 3.5); the
    figures in the tests' docstrings agree on both (V3 2.2e-12 of V3(0), current error 5.8 %); CVode on
    the closed loop of this plant is tests/cosim/test_integrators.py's."""
    return {"cascade": _run(motor["ME3"], make_backstepping_current, DEFAULT, stop_time=25.0, solver="rk4"),
            "voltage": _run(motor["CS2"], make_voltage_backstepping, DEFAULT, stop_time=25.0)}


def _assert_at_the_floor(res, v_max):
    """(37): |theta~| <= |z|, |(x~, y~)| = sqrt(z2^2 + (w + z1 z2)^2/4) ~ |z2| <= |z|; z -> z_d, |z_d| = delta_d."""
    for name in REQUIRED:
        assert name in res, name
    dd = res["delta_d"][-1]
    pos, head = math.hypot(res["x"][-1], res["y"][-1]), abs(res["theta"][-1])
    assert pos <= 1.05 * dd and head <= 1.05 * dd
    assert math.hypot(pos, head) >= 0.5 * dd  # it stops at the floor, not at the setpoint
    assert math.hypot(res["z1"][-1], res["z2"][-1]) == pytest.approx(dd, rel=1e-2)
    assert np.max(np.abs(res["V_R"])) <= v_max and np.max(np.abs(res["V_L"])) <= v_max  # every row


@pytest.mark.parametrize("law", ["cascade", "voltage"])
def test_sampled_runs_reach_the_floor_within_the_voltage_limit(sampled_runs, law):
    """delta_d(25 s) = 1.0e-3: measured final |(x~, y~)| 0.6e-3 m, |theta~| 0.8e-3 rad, peak |V| 3.9 V (cascade),
    4.3 V (voltage law), so the 12 V limit is inactive here (the next test makes it active). V3 falls 11 decades
    (cascade, measured 2e-12: the PI's current error) or more (voltage law, 5e-17)."""
    res, ctrl = sampled_runs[law]
    assert ctrl.v_max == 12.0
    _assert_at_the_floor(res, 12.0)
    assert res["V3"][-1] < 1e-10 * res["V3"][0]


def test_cascade_currents_follow_their_references(sampled_runs):
    """After the first 50 ms (i(0) = 0, i_ref(0) != 0) the PI keeps |i - i_ref| within 10 % of max |i_ref|: the
    1/bandwidth = 3 ms lag plus the ~5 % plateau of an uncompensated back-EMF ramp (current_loop docstring);
    measured 6 %."""
    res, _ = sampled_runs["cascade"]
    late = res.time >= 0.05
    for s in ("R", "L"):
        err = np.abs(res[f"i_{s}_ref"] - res[f"i_{s}"])[late]
        assert err.max() <= 0.1 * np.max(np.abs(res[f"i_{s}_ref"]))


def test_cascade_with_the_rated_limit_active(motor):
    """k = 2, alpha0 = 1, alpha1 = 0.5 asks for more than 12 V at start-up (unclipped PI output up to ~15 V): the
    voltage is clipped for ~0.09 s, the back-calculation anti-windup unwinds the integrators, and the run still
    reaches delta_min = 5e-3 by 14 s. On CS3 (RK4 inside the FMU at 1 ms)."""
    res, ctrl = _run(motor["CS3"], make_backstepping_current,
                     {"k": 2.0, "alpha0": 1.0, "alpha1": 0.5, "delta_min": 5e-3}, stop_time=14.0)
    clipped = np.maximum(np.abs(res["V_R_unsat"]), np.abs(res["V_L_unsat"])) > 12.0
    assert clipped.sum() * H >= 0.02
    assert np.all(np.maximum(np.abs(res["V_R"]), np.abs(res["V_L"]))[clipped] == 12.0)
    _assert_at_the_floor(res, 12.0)


@pytest.fixture(scope="module")
def continuous_runs(motor):
    """10 s, recorded every 1 ms: K_i = bandwidth L_a (default, 300 rad/s, c = k) and K_i = k L_a (c = k exactly)."""
    return {"default": _run(motor["ME3"], make_voltage_backstepping, DEFAULT, mode="continuous", stop_time=10.0),
            "identity": _run(motor["ME3"], make_voltage_backstepping, DEFAULT | {"bandwidth": DEFAULT["k"]},
                             mode="continuous", stop_time=10.0)}


def test_voltage_law_lyapunov_bound(continuous_runs):
    """V3' = -2kV - eta^T K_a eta - eta_i^T K_i eta_i <= -2 c V3, c = min(k, lambda_min(M^-1 K_a), K_i/L_a) = k = 1:
    V3(t) <= 1.01 V3(0) e^{-2ct} while V3 is above the solver's V3_FLOOR (9 decades, to t > 8 s);
    not trivially: the faster current loop makes V3 fall below the bound (measured ratio down to 0.55)."""
    res, ctrl = continuous_runs["default"]
    assert ctrl.rate == pytest.approx(ctrl.gains.k)
    t, V3 = res.time, res["V3"]
    bound = V3[0] * np.exp(-2 * ctrl.rate * t)
    above = V3 > V3_FLOOR
    assert t[above][-1] > 8.0
    assert np.all(V3[above] <= 1.01 * bound[above])
    assert np.min(V3[above] / bound[above]) < 0.9


def test_voltage_law_lyapunov_identity(continuous_runs):
    """K_a = k M, K_i = k L_a: V3' = -2k V3 exactly, V3(t) = V3(0) e^{-2kt}; measured deviation 2e-7 while V3 > 1e-9
    (rtol 1e-9 on a 10 s run)."""
    res, ctrl = continuous_runs["identity"]
    t, V3 = res.time, res["V3"]
    ratio = V3 / (V3[0] * np.exp(-2 * ctrl.gains.k * t))
    above = V3 > V3_FLOOR
    assert t[above][-1] > 8.0
    assert np.max(np.abs(ratio[above] - 1.0)) < 1e-5


@pytest.mark.parametrize("run", ["default", "identity"])
def test_pose_converges_at_the_kinematic_rate(continuous_runs, run):
    """|pose error| ~ exp(-alpha1 t) (39): fitted rate over 3..10 s >= 0.9 alpha1, and at 10 s the error is below
    1.2 alpha0 e^{-alpha1 t} (measured 0.044 rad against 0.055)."""
    res, ctrl = continuous_runs[run]
    t = res.time
    err = np.maximum(np.hypot(res["x"], res["y"]), np.abs(res["theta"]))
    late = t >= 3.0
    g = ctrl.gains
    assert fitted_rate(t[late], err[late]) >= 0.9 * g.alpha1
    assert err[-1] <= 1.2 * g.alpha0 * math.exp(-g.alpha1 * t[-1])


@pytest.mark.parametrize("run", ["default", "identity"])
def test_reference_rate_matches_finite_differences(continuous_runs, run):
    """The i_d' the law used (recorded i_R_ref_dot, i_L_ref_dot) against a 4th-order central difference of the
    recorded i_d (h = 1 ms), after the first 50 ms (the 300 rad/s start-up transient, where truncation
    h^4 |i_d^(5)|/30 reaches 1.5e-4). Then: 5e-5 of max |i_d'| (measured 4e-8 default; 6e-6 with the identity
    gains, whose velocity/current exchange is lightly damped at ~100 rad/s)."""
    res, _ = continuous_runs[run]
    h = res.time[1] - res.time[0]
    keep = res.time[2:-2] >= 0.05
    for s in ("R", "L"):
        f, used = res[f"i_{s}_ref"], res[f"i_{s}_ref_dot"][2:-2]
        fd = (-f[4:] + 8 * f[3:-1] - 8 * f[1:-3] + f[:-4]) / (12 * h)
        assert np.max(np.abs(fd - used)[keep]) <= 5e-5 * np.max(np.abs(used)), s
