"""Teel, Murray & Walsh (1995) smooth time-varying law on the plant FMU: asymptotic, with the t^(-1/2) rate of averaging."""

from __future__ import annotations

import math

import numpy as np
import pytest

from orchestrate.controllers.baselines.common import chained_coordinates, pose_from_chained
from orchestrate.controllers.baselines.mcloskey_murray import McCloskeyMurrayRegulator
from orchestrate.controllers.baselines.teel import ChainedGains, TeelRegulator, averaged_x3
from orchestrate.cosim.master import simulate
from orchestrate.plant.adapter import open_plant

SP = (-0.4, 0.25, -0.3)
PERIOD = 2 * math.pi


@pytest.fixture(scope="module")
def plant_path(built_fmus):
    return built_fmus["Kinematic"]["ME3"]


def test_commands_are_the_smooth_law():
    """u1 = -k x1 + x3 cos(w t), u2 = -k x2 + x3^2 sin(w t), mapped by omega = u1, v = u2 + u1 x3."""
    g = ChainedGains(k=0.7, frequency=1.3)
    ctrl = TeelRegulator(g, SP)
    x1, x2, x3, t = 0.3, -0.4, 0.9, 2.1
    v, om = ctrl.commands(t, pose_from_chained(x1, x2, x3, SP))
    u1 = -g.k * x1 + x3 * math.cos(g.frequency * t)
    u2 = -g.k * x2 + x3 ** 2 * math.sin(g.frequency * t)
    assert (om, v) == pytest.approx((u1, u2 + u1 * x3), rel=1e-12)


@pytest.mark.parametrize("x3_0", [1.0, -0.6])
def test_lateral_error_follows_the_averaged_t_to_the_minus_half_law(plant_path, x3_0):
    """Sampled once per period over 400 s (h = T/100 ~ 0.063 s), |x3| agrees with first-order averaging,
    x3(0)/sqrt(1 + w x3(0)^2 t/(k^2 + w^2)), within 6 % after 50 s (averaging error ~ x3^2, measured 3 % at
    50 s), so the decay is polynomial: |x3(400)/x3(100)| ~ 1/2, where any exponential e^(-lambda t) with the
    M'Closkey-Murray rate would give e^(-36)."""
    res = simulate(open_plant(plant_path), TeelRegulator(setpoint=SP), stop_time=64 * PERIOD, step=PERIOD / 100,
                   initial_pose=pose_from_chained(0.0, 0.0, x3_0, SP))
    assert res.status == "completed"
    t = res.time[::100]
    x3 = np.array([chained_coordinates((x, y, th), SP)[2] for x, y, th in
                   zip(res["x"][::100], res["y"][::100], res["theta"][::100])])
    late = t >= 50.0
    np.testing.assert_allclose(np.abs(x3[late]), np.abs(averaged_x3(t[late], x3_0)), rtol=0.06)
    assert np.all(np.sign(x3) == np.sign(x3_0))
    i100, i400 = np.argmin(np.abs(t - 100)), np.argmin(np.abs(t - 400))
    ratio = abs(x3[i400] / x3[i100])
    expected = float(averaged_x3(t[i400], x3_0) / averaged_x3(t[i100], x3_0))
    assert ratio == pytest.approx(expected, rel=0.05) and 0.4 < ratio < 0.7


def test_converges_but_far_slower_than_its_homogeneous_extension(plant_path):
    """Both laws from the same pose, 60 s: the homogeneous one settles inside 1 cm, the smooth one is still
    > 5 cm away (averaging: |x3(60)| ~ 0.18 m from 1 m) -- asymptotic, not exponential."""
    pose = pose_from_chained(0.5, -0.3, 1.0, SP)
    out = {}
    for cls in (TeelRegulator, McCloskeyMurrayRegulator):
        res = simulate(open_plant(plant_path), cls(setpoint=SP), stop_time=60.0, step=0.05, initial_pose=pose)
        out[cls.__name__] = res.errors()["position_err"]
    assert out["McCloskeyMurrayRegulator"][-1] < 0.01
    assert out["TeelRegulator"][-1] > 0.05
    assert out["TeelRegulator"][-1] < 0.5 * out["TeelRegulator"][0]  # but it does converge
