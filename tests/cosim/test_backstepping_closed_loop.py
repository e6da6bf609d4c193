"""Backstepping controller in closed loop with the RigidBody plant FMUs, through the master.

Continuous mode (DOP853, rtol 1e-10) with the pure law (delta_min = 0): the Lyapunov bound
V2(t) <= V2(0) exp(-2 min(k, lambda) t), the identity for K_a = k M, v_c' against finite
differences of v_c, the pose decay rate alpha1. Sampled mode (h = 1 ms): convergence to the
floor of Remark 4 on ME3 (master RK4), CS3 and CS2, which agree within 1e-9, and a 20 % mass
mismatch between plant and controller.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from orchestrate.controllers.dynamic.backstepping import make_backstepping
from orchestrate.cosim.master import simulate
from orchestrate.plant.adapter import open_plant
from orchestrate.results.result import fitted_rate

START = (-1.0, -1.0, math.pi / 2)  # the default scenario's start: 1.41 m and 90 degrees off
PURE = {"k": 2.0, "alpha0": 1.0, "alpha1": 0.5, "delta_min": 0.0}
FLOOR = {"k": 3.0, "alpha0": 1.0, "alpha1": 1.0, "delta_min": 1e-3}  # floor reached after ~ln(1e3) s
V2_FLOOR = 1e-10  # below this V2 is dominated by the solver's atol = 1e-12 on v, omega ~ sqrt(V2)


def _run(path, params, *, mode, stop_time, step, start_values=None, matched=True):
    plant = open_plant(path)
    ctrl = make_backstepping(params, (0.0, 0.0, 0.0), plant, start_values=start_values if matched else None)
    # sampled mode on ME: the fixed-step RK4 of h that the CS FMUs' own RK4 repeats (compared below)
    res = simulate(plant, ctrl, stop_time=stop_time, step=step, mode=mode, initial_pose=START,
                   start_values=start_values, rtol=1e-10, atol=1e-12,
                   solver="rk4" if mode == "sampled" else None)
    assert res.status == "completed"
    return res, ctrl


@pytest.fixture(scope="module")
def rigid(built_fmus):
    return built_fmus["RigidBody"]


@pytest.fixture(scope="module")
def continuous_runs(rigid):
    """10 s at 1 ms records: default K_a = k M; K_a = diag(18, 9) (lambda_min(M^-1 K_a) = k = 2,
    lambda_min(K_a)/lambda_max(M) = 1); and default K_a on a plant with d, friction changed."""
    runs = {}
    runs["kM"] = _run(rigid["ME3"], PURE, mode="continuous", stop_time=10.0, step=1e-3)
    runs["diag"] = _run(rigid["ME3"], PURE | {"ka": [18.0, 9.0]}, mode="continuous", stop_time=10.0, step=1e-3)
    runs["coriolis"] = _run(rigid["ME3"], PURE, mode="continuous", stop_time=10.0, step=1e-3,
                            start_values={"d": 0.05, "f_v": 0.5, "f_omega": 0.05})
    return runs


@pytest.mark.parametrize("name", ["kM", "coriolis"])
def test_default_ka_gives_the_lyapunov_identity(continuous_runs, name):
    """K_a = k M: V2' = -2kV - k eta^T M eta = -2k V2 exactly, so V2(t) = V2(0) e^{-2kt}.
    Measured deviation 3e-9 down to V2 = 1e-10 (the integration tolerance)."""
    res, ctrl = continuous_runs[name]
    t, V2 = res.time, res["V2"]
    ratio = V2 / (V2[0] * np.exp(-2 * ctrl.gains.k * t))
    above = V2 > V2_FLOOR
    assert t[above][-1] > 6.0  # the check spans 10 decades of V2
    assert np.max(np.abs(ratio[above] - 1.0)) < 1e-6
    assert V2[-1] < V2_FLOOR


def test_lyapunov_bound_with_a_diagonal_ka(continuous_runs):
    """V2(t) <= 1.01 V2(0) exp(-2 min(k, lambda_min(K_a)/lambda_max(M)) t) (the bound of the brief,
    conservative), and the sharp one with lambda_min(M^-1 K_a) (measured ratio <= 1 + 1e-9)."""
    res, ctrl = continuous_runs["diag"]
    t, V2 = res.time, res["V2"]
    M = np.diag([ctrl.model.m, ctrl.model.I])
    Ka = np.diag(ctrl.ka)
    coarse = min(ctrl.gains.k, np.linalg.eigvalsh(Ka)[0] / np.linalg.eigvalsh(M)[-1])
    assert coarse == pytest.approx(1.0)
    assert np.all(V2 <= 1.01 * V2[0] * np.exp(-2 * coarse * t))
    sharp = min(ctrl.gains.k, np.min(np.linalg.eigvals(np.linalg.solve(M, Ka)).real))
    above = V2 > V2_FLOOR
    assert np.all(V2[above] <= (1 + 1e-6) * V2[0] * np.exp(-2 * sharp * t[above]))
    assert V2[-1] < V2_FLOOR
    # not trivially satisfied: K_a != k M makes V2 fall faster than the sharp bound somewhere
    assert np.min(V2[above] / (V2[0] * np.exp(-2 * sharp * t[above]))) < 0.95


@pytest.mark.parametrize("name", ["kM", "diag"])
def test_command_rate_matches_finite_differences_of_v_c(continuous_runs, name):
    """The v_c' the law used (recorded) against a 4th-order central difference of the recorded
    v_c (h = 1 ms): truncation h^4 |v_c^(5)|/30 and dense-output noise ~rtol/h give ~1e-7;
    measured 3e-8 .. 1.5e-7 relative to max |v_c'|."""
    res, _ = continuous_runs[name]
    h = res.time[1] - res.time[0]
    for name_c, name_d in (("v_c", "v_c_dot"), ("omega_c", "omega_c_dot")):
        f, used = res[name_c], res[name_d][2:-2]
        fd = (-f[4:] + 8 * f[3:-1] - 8 * f[1:-3] + f[:-4]) / (12 * h)
        assert np.max(np.abs(fd - used)) <= 1e-6 * np.max(np.abs(used)), name_c


def test_pose_error_decays_at_the_kinematic_rate(continuous_runs):
    """|pose error| ~ exp(-alpha1 t) (39): fitted over 3..10 s, measured 0.485 and 0.493 for
    alpha1 = 0.5; 5.7e-3 at 10 s against alpha0 e^{-5} = 6.7e-3."""
    for name in ("kM", "diag"):
        res, ctrl = continuous_runs[name]
        t = res.time
        err = np.maximum(np.hypot(res["x"], res["y"]), np.abs(res["theta"]))
        late = t >= 3.0
        assert fitted_rate(t[late], err[late]) >= 0.9 * ctrl.gains.alpha1
        # (39): |z| <= |Psi(0)| e^{-ct} + alpha0 e^{-alpha1 t}, the first term ~1e-8 by 10 s
        g = ctrl.gains
        assert err[-1] <= 1.2 * g.alpha0 * math.exp(-g.alpha1 * t[-1])


@pytest.fixture(scope="module")
def sampled_runs(rigid):
    return {v: _run(rigid[v], FLOOR, mode="sampled", stop_time=10.0, step=1e-3)[0] for v in ("ME3", "CS3", "CS2")}


def _final_errors(res):
    return math.hypot(res["x"][-1], res["y"][-1]), abs(res["theta"][-1])


def test_sampled_converges_to_the_floor_on_me_and_cs_plants(sampled_runs):
    """h = 1 ms, delta_min = 1e-3: the pose ends inside the delta_min neighbourhood (37):
    |theta~| <= |z| ~ delta_min, |(x~, y~)| ~ |z2| (measured 0.94e-3 m, 0.35e-3 rad), z -> z_d,
    and V2 falls 17 decades. ME3 (master RK4, h = 1 ms) and CS3/CS2 (stepped at 1 ms, their own
    error-controlled integrator inside at tolerance 1e-9) agree within 1e-9 (measured 6e-13)."""
    dmin = FLOOR["delta_min"]
    for variant, res in sampled_runs.items():
        pos, head = _final_errors(res)
        assert pos <= 1.05 * dmin and head <= 1.05 * dmin, variant
        assert pos >= 0.5 * dmin  # it really stops at the floor, not at the setpoint
        assert res["V2"][-1] < 1e-12 * res["V2"][0], variant
        assert math.hypot(res["z1"][-1], res["z2"][-1]) == pytest.approx(res["delta_d"][-1], rel=1e-2)
    ref = sampled_runs["ME3"]
    cols = [ref.names.index(n) for n in ("x", "y", "theta", "v", "omega", "tau_R", "tau_L")]
    for variant in ("CS3", "CS2"):
        assert np.max(np.abs(sampled_runs[variant].data[:, cols] - ref.data[:, cols])) < 1e-9, variant


def test_mass_mismatch_still_converges(rigid, sampled_runs):
    """Plant mass 1.2 m_nominal, controller model nominal: M eta' gets (M - M^) v_c', which decays
    with v_c', so the loop still reaches the floor. Measured at 10 s: |(x~, y~)| = 0.99e-3 m,
    |theta~| = 0.16e-3 rad, V2 = 1.2e-12 (matched: 5e-17)."""
    plant = open_plant(rigid["ME3"])
    heavy = {"m": 1.2 * plant.start_value("m")}
    res, ctrl = _run(rigid["ME3"], FLOOR, mode="sampled", stop_time=10.0, step=1e-3,
                     start_values=heavy, matched=False)
    assert ctrl.model.m == plant.start_value("m")
    dmin = FLOOR["delta_min"]
    pos, head = _final_errors(res)
    assert pos <= 1.1 * dmin and head <= 1.1 * dmin
    assert res["V2"][-1] < 1e-10
    # the mismatch is real: V2 ends far above the matched run's
    assert res["V2"][-1] > 1e3 * sampled_runs["ME3"]["V2"][-1]
