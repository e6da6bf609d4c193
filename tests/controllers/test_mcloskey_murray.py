"""M'Closkey & Murray (1997) homogeneous law on the plant FMU: homogeneity and rho-exponential convergence."""

from __future__ import annotations

import math

import numpy as np
import pytest

from orchestrate.controllers.baselines.common import chained_coordinates, pose_from_chained
from orchestrate.controllers.baselines.mcloskey_murray import ChainedGains, McCloskeyMurrayRegulator, homogeneous_norm
from orchestrate.cosim.master import simulate
from orchestrate.plant.adapter import open_plant
from orchestrate.testing import assert_converges

SP = (0.3, -0.2, 0.4)
PERIOD = 2 * math.pi  # frequency 1 rad/s
CHAINED_STARTS = {"x3_dominant": (0.2, -0.3, 1.0), "heading": (1.2, 0.1, -0.2), "mixed": (-0.6, 0.8, 0.5)}


@pytest.fixture(scope="module")
def plant_path(built_fmus):
    return built_fmus["Kinematic"]["ME3"]


def run_from_chained(plant_path, x0, stop_time, mode="continuous", step=0.05):
    res = simulate(open_plant(plant_path), McCloskeyMurrayRegulator(setpoint=SP), stop_time=stop_time, step=step,
                   mode=mode, initial_pose=pose_from_chained(*x0, SP))
    assert res.status == "completed"
    return res


def test_norm_is_homogeneous_of_degree_one():
    rng = np.random.default_rng(3)
    for x in rng.normal(size=(20, 3)):
        for lam in (1e-3, 0.1, 7.0):
            assert homogeneous_norm(lam * x[0], lam * x[1], lam ** 2 * x[2]) == pytest.approx(lam * homogeneous_norm(*x), rel=1e-13)


def test_commands_are_homogeneous_of_degree_one():
    """u(delta_l x, t) = l u(x, t) (the closed loop is homogeneous of degree 0) -- checked on the chained inputs."""
    ctrl = McCloskeyMurrayRegulator(setpoint=SP)
    rng = np.random.default_rng(4)
    for x in rng.normal(size=(10, 3)):
        for t in (0.0, 0.7, 4.0):
            v, om = ctrl.commands(t, pose_from_chained(*x, SP))
            u1, u2 = om, v - om * x[2]
            for lam in (0.01, 0.5):
                xs = (lam * x[0], lam * x[1], lam ** 2 * x[2])
                vs, oms = ctrl.commands(t, pose_from_chained(*xs, SP))
                assert (oms, vs - oms * xs[2]) == pytest.approx((lam * u1, lam * u2), rel=1e-8, abs=1e-15)


def test_trajectories_from_dilated_starts_are_dilated(plant_path):
    """Homogeneity of the closed loop on the FMU: from delta_l(x0) the chained state is delta_l(x(t)), for
    l = 0.1 and 0.01 (continuous mode; agreement to 1e-6 of the scale, far above the rtol 1e-10 integration)."""
    x0 = CHAINED_STARTS["mixed"]
    ref = run_from_chained(plant_path, x0, 20.0)
    ref_c = np.array([chained_coordinates((x, y, th), SP) for x, y, th in zip(ref["x"], ref["y"], ref["theta"])])
    for lam in (0.1, 0.01):
        res = run_from_chained(plant_path, (lam * x0[0], lam * x0[1], lam ** 2 * x0[2]), 20.0)
        c = np.array([chained_coordinates((x, y, th), SP) for x, y, th in zip(res["x"], res["y"], res["theta"])])
        np.testing.assert_allclose(c[:, 0] / lam, ref_c[:, 0], atol=1e-6)
        np.testing.assert_allclose(c[:, 1] / lam, ref_c[:, 1], atol=1e-6)
        np.testing.assert_allclose(c[:, 2] / lam ** 2, ref_c[:, 2], atol=1e-6)


@pytest.mark.parametrize("start", sorted(CHAINED_STARTS))
def test_rho_decays_exponentially_by_the_same_factor_every_period(plant_path, start):
    """rho-exponential stability: sampled once per period, rho(t + T)/rho(t) settles to one factor q < 1 that
    is the same from every start and at every scale (1 and 1e-2), so rho(t) <= C rho(0) e^(-lambda t) with
    lambda = -ln(q)/T. lambda is within 10 % of the first-order averaging estimate w/(4 (k^2 + w^2)) = 1/8."""
    qs = []
    for scale in (1.0, 0.01):
        x0 = CHAINED_STARTS[start]
        res = run_from_chained(plant_path, (scale * x0[0], scale * x0[1], scale ** 2 * x0[2]), 8 * PERIOD,
                               step=PERIOD / 200)
        rho = res["rho"][::200]
        q = rho[1:] / rho[:-1]
        np.testing.assert_allclose(q[3:], q[-1], rtol=2e-3)
        qs.append(q[-1])
        lam = -math.log(q[-1]) / PERIOD
        envelope = rho[0] * np.exp(-lam * PERIOD * np.arange(len(rho)))
        assert np.all(rho <= 3.0 * envelope)  # C = 3 holds for these starts (first periods contract faster or slower)
    assert qs[0] == pytest.approx(qs[1], rel=1e-3)
    g = ChainedGains()
    assert -math.log(qs[0]) / PERIOD == pytest.approx(g.frequency / (4 * (g.k ** 2 + g.frequency ** 2)), rel=0.10)


@pytest.mark.parametrize("pose", [(0.3, 0.8, 0.4), (-1.7, -2.2, 1.0), (1.3, -0.2, 0.4 + math.pi)])
def test_sampled_mode_settles_with_the_default_gains(plant_path, pose):
    """Zero-order hold, h = 0.05 s: inside 1 cm and 1 deg of the setpoint (theta exactly theta_d, no wrapping)
    within 60 s (rho ~ e^(-0.12 t): from rho ~ 1.5 to the ~0.01-0.1 band takes ~40-55 s)."""
    res = simulate(open_plant(plant_path), McCloskeyMurrayRegulator(setpoint=SP), stop_time=60.0, step=0.05,
                   initial_pose=pose)
    assert_converges(res, position_tol=0.01, heading_tol=math.radians(1))
