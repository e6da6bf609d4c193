"""Samson's time-varying feedback on the chained form: the form against an independent evaluation,
W = k2 x3^2 + x2^2 never increasing, the exact turn on the spot, and convergence on the plant FMU."""

from __future__ import annotations

import cmath
import math

import numpy as np
import pytest

from orchestrate.controllers.baselines.common import GainError, make_baseline
from orchestrate.controllers.baselines.samson import SamsonGains, SamsonRegulator
from orchestrate.cosim.master import simulate
from orchestrate.plant.adapter import open_plant

SP = (-0.4, 0.25, -0.3)


@pytest.fixture(scope="module")
def plant_path(built_fmus):
    return built_fmus["Kinematic"]["ME3"]


def _independent_commands(g: SamsonGains, t, pose, sp):
    """The law written out in the world frame with complex numbers, without the package's chained helpers:
    the position error seen from the robot, (p - p_d) e^(-i theta) = x2 - i x3."""
    x, y, th = pose
    e = complex(x - sp[0], y - sp[1]) * cmath.exp(-1j * th)
    x1, x2, x3 = th - sp[2], e.real, -e.imag
    u1 = -g.k1 * x1 + g.c * abs(e) ** 2 * math.sin(g.frequency * t)
    u2 = -g.k2 * u1 * x3 - g.k3 * abs(u1) * x2
    return u2 + u1 * x3, u1


def test_commands_are_the_stated_form_against_an_independent_evaluation():
    rng = np.random.default_rng(7)
    for _ in range(50):
        g = SamsonGains(*np.exp(rng.uniform(-1, 1, 5)))
        pose, t = rng.uniform(-2, 2, 3), rng.uniform(0, 30)
        assert SamsonRegulator(g, SP).commands(t, pose) == pytest.approx(_independent_commands(g, t, pose, SP), rel=1e-12,
                                                                         abs=1e-14)


def test_registered_and_gains_checked():
    assert isinstance(make_baseline("samson", SP, c=2.0), SamsonRegulator)
    for bad in ({"k3": 0.0}, {"c": -1.0}, {"frequency": math.nan}):
        with pytest.raises(GainError):
            SamsonGains(**bad)


def test_w_never_increases_and_the_pose_converges_on_the_plant(plant_path):
    """Continuous mode (DOP853 at rtol 1e-10, no hold): W' = -2 k3 |u1| x2^2 <= 0, so W never rises by more
    than the integration error (1e-9 W(0)); it falls over every 20 s window, and so does the distance."""
    g = SamsonGains(c=3.0)
    res = simulate(open_plant(plant_path), SamsonRegulator(g, SP), stop_time=80.0, step=0.05, mode="continuous",
                   initial_pose=(SP[0] + 0.2, SP[1] - 0.6, SP[2] + 1.0))
    assert res.status == "completed"
    W = res["W"]
    assert np.max(np.diff(W)) <= 1e-9 * W[0]
    idx = [np.searchsorted(res.time, T) for T in (0.0, 20.0, 40.0, 60.0, 80.0 - 1e-9)]
    assert all(W[j] < W[i] for i, j in zip(idx, idx[1:]))
    dist = np.hypot(res["x"] - SP[0], res["y"] - SP[1])
    assert dist[idx[-1]] < 0.5 * dist[0]
    assert W[-1] < 0.25 * W[0]


def test_at_the_position_it_turns_on_the_spot_exactly(plant_path):
    """x2 = x3 = 0: h = 0, u2 = 0, v = 0, so theta~ = theta~(0) e^(-k1 t) exactly (continuous mode)."""
    g = SamsonGains(k1=0.8)
    res = simulate(open_plant(plant_path), SamsonRegulator(g, SP), stop_time=5.0, step=0.05, mode="continuous",
                   initial_pose=(SP[0], SP[1], SP[2] + 2.0))
    np.testing.assert_allclose(res["theta"] - SP[2], 2.0 * np.exp(-0.8 * res.time), rtol=1e-8)
    assert np.max(np.abs(res["v"])) == 0.0


def test_w_signal_is_samsons_weighting_at_k2_not_one():
    """W = k2 x3^2 + x2^2 (Samson's path-following Lyapunov function; the weight k2 sits on the lateral error x3,
    the one multiplied by k2 in u2). Written again here from the world-frame errors (complex arithmetic, not the
    package's chained helpers) at k2 far from 1, where a swap of the two weights shows; the default k2 = 1 hides it."""
    rng = np.random.default_rng(11)
    for k2 in (0.2, 3.0, 7.5):
        g = SamsonGains(k2=k2)
        pose = rng.uniform(-2, 2, 3)
        e = complex(pose[0] - SP[0], pose[1] - SP[1]) * cmath.exp(-1j * pose[2])
        x2, x3 = e.real, -e.imag
        row = SamsonRegulator(g, SP).signals(1.3, pose, np.empty(0))
        assert row[5] == pytest.approx(k2 * x3 ** 2 + x2 ** 2, rel=1e-12)


def test_w_never_increases_at_k2_not_one_on_an_independent_unicycle():
    """The derivation W' = -2 k3 |u1| x2^2 <= 0 holds for the weighting k2 x3^2 + x2^2 only. The unicycle
    x' = v cos th, y' = v sin th, th' = omega is integrated by scipy (DOP853, rtol 1e-11) with k2 = 4, and the
    W signal the block reports must not rise by more than the integration error (1e-8 W(0)); with the weights
    swapped it rises by a large fraction of W(0) early in the run."""
    from scipy.integrate import solve_ivp
    g = SamsonGains(k2=4.0, c=2.0)
    reg = SamsonRegulator(g, SP)

    def rhs(t, s):
        v, w = reg.commands(t, s)
        return [v * math.cos(s[2]), v * math.sin(s[2]), w]

    t_eval = np.linspace(0.0, 20.0, 2001)
    sol = solve_ivp(rhs, (0.0, 20.0), [SP[0] + 0.3, SP[1] - 0.5, SP[2] + 0.8], method="DOP853", rtol=1e-11,
                    atol=1e-13, t_eval=t_eval)
    assert sol.success
    W = np.array([reg.signals(t, s, np.empty(0))[5] for t, s in zip(sol.t, sol.y.T)])
    assert np.max(np.diff(W)) <= 1e-8 * W[0]
    assert W[-1] < W[0]
