"""Aicardi et al. (1995) polar law on the kinematic plant FMU: V non-increasing, e, alpha, theta_e -> 0."""

from __future__ import annotations

import math

import numpy as np
import pytest

from orchestrate.controllers.baselines.aicardi import AicardiGains, AicardiRegulator, aicardi_polar
from orchestrate.cosim.master import simulate
from orchestrate.plant.adapter import open_plant

SP = (0.4, -0.3, 0.6)
# Start poses as (X, Y, phi) in the goal frame -- the paper covers every e > 0; e = 0 is the singular start.
STARTS_GOAL_FRAME = {
    "lateral": (0.0, 1.0, 0.0),
    "behind": (-2.0, 0.0, 0.0),
    "facing_away": (-1.0, 0.5, math.pi),
    "far": (-3.0, 2.0, 0.5),
    "ahead_reversed": (1.0, 0.3, 2.8),
    "generic": (1.5, -1.2, -2.0),
}


def to_world(X, Y, phi, sp=SP):
    c, s = math.cos(sp[2]), math.sin(sp[2])
    return (sp[0] + c * X - s * Y, sp[1] + s * X + c * Y, sp[2] + phi)


@pytest.fixture(scope="module")
def plant_path(built_fmus):
    return built_fmus["Kinematic"]["ME3"]


def polar_row_check(res, g):
    """Recorded e, alpha, theta_e, V agree with an independent evaluation of the pose columns."""
    for i in range(0, len(res), max(1, len(res) // 20)):
        pose = (res["x"][i], res["y"][i], res["theta"][i])
        e, a, th = aicardi_polar(pose, SP)
        assert (res["e"][i], res["alpha"][i], res["theta_e"][i]) == pytest.approx((e, a, th), abs=1e-12)


@pytest.mark.parametrize("start", sorted(STARTS_GOAL_FRAME))
def test_lyapunov_non_increasing_and_polar_coordinates_converge(plant_path, start):
    """Continuous mode (law inside the ODE, DOP853 rtol 1e-10): V(t) never increases beyond integration
    error (1e-8 of V(0)), dV/dt matches -lam gamma cos^2(alpha) e^2 - k alpha^2 (central differences of
    the 0.02 s samples, 4th order: O(h^4) ~ 1e-5 relative), and V, e, alpha, theta_e decay (below).
    The run stops at 12 s
    so that e stays far above the ~1e-16 m rounding of the pose, where theta_e is noise."""
    g = AicardiGains()
    ctrl = AicardiRegulator(g, SP)
    res = simulate(open_plant(plant_path), ctrl, stop_time=12.0, step=0.02, mode="continuous",
                   initial_pose=to_world(*STARTS_GOAL_FRAME[start]))
    assert res.status == "completed"
    polar_row_check(res, g)
    V = res["lyapunov"]
    assert np.all(np.diff(V) <= 1e-8 * V[0]), np.max(np.diff(V))
    e, a, h = res["e"], res["alpha"], 0.02
    dV = (-V[4:] + 8 * V[3:-1] - 8 * V[1:-3] + V[:-4]) / (12 * h)  # 4th-order central difference
    theory = (-g.lam * g.gamma * np.cos(a) ** 2 * e ** 2 - g.k * a ** 2)[2:-2]
    smooth = (np.abs(a) < 3.0) & (np.abs(res["theta_e"]) < 3.0)  # omega jumps where an angle wraps at +-pi
    mid = np.all([smooth[i:len(smooth) - 4 + i] for i in range(5)], axis=0)
    np.testing.assert_allclose(dV[mid], theory[mid], rtol=1e-3, atol=1e-6 * V[0])
    # convergence: V(12 s) <= 1e-5 V(0) (a double root at -gamma gives ~ (gamma t)^2 e^(-2 gamma t) ~ 5e-9;
    # the slowest start measured 1.3e-6), and each polar coordinate small
    assert V[-1] <= 1e-5 * V[0]
    assert e[-1] < 1e-3 * max(e[0], 1.0) and max(abs(a[-1]), abs(res["theta_e"][-1])) < 1e-2


@pytest.mark.parametrize("start", ["lateral", "far", "facing_away"])
def test_sampled_mode_settles_with_the_default_gains(plant_path, start):
    """The default scenario's use: zero-order hold, h = 0.02 s, RK4. Pose inside 1 cm and 1 deg (heading
    modulo 2 pi) within 20 s, V non-increasing up to the O(h) effect of the hold (1 % of V(0))."""
    res = simulate(open_plant(plant_path), AicardiRegulator(setpoint=SP), stop_time=20.0, step=0.02,
                   initial_pose=to_world(*STARTS_GOAL_FRAME[start]), solver="rk4")
    pos = np.hypot(res["x"] - SP[0], res["y"] - SP[1])
    head = np.remainder(res["theta"] - SP[2] + math.pi, 2 * math.pi) - math.pi
    assert pos[-1] < 1e-6 and abs(head[-1]) < 1e-6
    V = res["lyapunov"]
    assert np.all(np.diff(V) <= 1e-2 * V[0])


def test_goal_position_turns_on_the_spot(plant_path):
    """e = 0 (singular: theta_e undefined): u = 0 exactly, the robot only turns, to theta_d mod 2 pi."""
    res = simulate(open_plant(plant_path), AicardiRegulator(setpoint=SP), stop_time=15.0, step=0.02,
                   initial_pose=to_world(0.0, 0.0, 2.5))
    assert np.all(res["v"] == 0.0)
    np.testing.assert_allclose(res["x"], SP[0], atol=1e-14)
    assert abs(math.remainder(res["theta"][-1] - SP[2], 2 * math.pi)) < 1e-6


def test_law_at_hand_computed_points():
    """Behind the goal, heading at it: alpha = theta_e = 0, so u = gamma e, omega = 0; at alpha -> 0 the
    factor sin(alpha)/alpha is 1 (omega = k alpha + gamma (alpha + h theta_e) to first order)."""
    g = AicardiGains(gamma=1.5, k=3.0, h=2.0)
    ctrl = AicardiRegulator(g, (0.0, 0.0, 0.0))
    assert ctrl.commands(0.0, (-2.0, 0.0, 0.0)) == pytest.approx((3.0, 0.0), abs=1e-15)
    # on the y axis above the goal, heading straight down at it: theta_e = -pi/2, alpha = 0
    v, om = ctrl.commands(0.0, (0.0, 1.0, -0.5 * math.pi))
    assert v == pytest.approx(1.5) and om == pytest.approx(g.gamma * g.h * (-0.5 * math.pi))
    a = 1e-9
    v, om = ctrl.commands(0.0, (0.0, 1.0, -0.5 * math.pi - a))
    assert om == pytest.approx(g.k * a + g.gamma * (a + g.h * (-0.5 * math.pi)), rel=1e-9)
