"""Canudas de Wit & Sordalen (1992) circle law: geometry of a and theta_c, exponential convergence on the FMU."""

from __future__ import annotations

import math

import numpy as np
import pytest

from orchestrate.controllers.baselines.canudas_sordalen import CanudasSordalenGains, CanudasSordalenRegulator, circle_coordinates
from orchestrate.cosim.master import simulate
from orchestrate.plant.adapter import open_plant

SP = (-0.5, 0.7, -1.1)
# Goal-frame starts (X, Y, phi) off the goal's y axis X = 0 (where the law switches between semicircles):
# forward approaches (X < 0), backward ones (X > 0), aligned and misaligned headings.
STARTS = {
    "behind_lateral": (-1.0, 0.5, math.pi),
    "far": (-3.0, 2.0, 0.5),
    "ahead": (2.0, -1.0, 0.3),
    "aligned_quarter": (-1.0, -1.0, 0.5 * math.pi),
    "ahead_near_axis": (0.8, 0.05, -2.0),
}
RNG = np.random.default_rng(7)


def to_world(X, Y, phi, sp=SP):
    c, s = math.cos(sp[2]), math.sin(sp[2])
    return (sp[0] + c * X - s * Y, sp[1] + s * X + c * Y, sp[2] + phi)


@pytest.fixture(scope="module")
def plant_path(built_fmus):
    return built_fmus["Kinematic"]["ME3"]


def _points():
    pts = list(RNG.uniform(-3, 3, (60, 2)))
    for q in (1e-12, 1e-6, 0.0999, 0.1001, 0.5, 0.999, 1.001, 3.0, 1e4):  # branch and series boundaries
        for sx, sy in ((1, 1), (-1, 1), (1, -1), (-1, -1)):
            pts.append(np.array([sx * 1.3, sy * 1.3 * q]))
    return pts


def test_arc_length_and_tangent_against_the_circle_geometry():
    """Independently: r = (X^2+Y^2)/(2Y), centre (0, r); |a| = |r| * (short central angle), sign(a) = sign(X);
    the tangent (cos, sin)(theta_c) is perpendicular to the radius; a grows at unit rate along it and theta_c
    turns at the curvature 1/r (a is the arc-length coordinate of the circle)."""
    for X, Y in _points():
        a, tc, aX, aY, tX, tY = circle_coordinates(X, Y)
        if abs(Y) > 1e-9 * abs(X):
            r = (X * X + Y * Y) / (2 * Y)
            # short central angle between C->goal = (0, -r) and C->P = (X, Y - r)
            ang = abs(math.atan2(r * X, -r * (Y - r)))
            assert abs(a) == pytest.approx(abs(r) * ang, rel=1e-12)
            assert X * math.cos(tc) + (Y - r) * math.sin(tc) == pytest.approx(0.0, abs=1e-12 * math.hypot(X, Y - r))
            assert tX * math.cos(tc) + tY * math.sin(tc) == pytest.approx(1.0 / r, rel=1e-10)
        else:
            assert a == pytest.approx(X, rel=1e-12)
        assert math.copysign(1.0, a) == math.copysign(1.0, X) and -math.pi < tc <= math.pi
        assert aX * math.cos(tc) + aY * math.sin(tc) == pytest.approx(1.0, rel=1e-10)


def test_gradients_against_central_differences():
    """a_X, a_Y, theta_c_X, theta_c_Y by central differences (h = 1e-6 |p|: error ~ 1e-10 relative)."""
    for X, Y in _points():
        if abs(X) < 1e-3 * abs(Y):
            continue  # the switching line X = 0 is within reach of the stencil
        h = 1e-6 * math.hypot(X, Y)
        _, _, aX, aY, tX, tY = circle_coordinates(X, Y)
        d = lambda i, dx, dy: (circle_coordinates(X + dx, Y + dy)[i] - circle_coordinates(X - dx, Y - dy)[i]) / (2 * h)  # noqa: E731
        scale = 1.0 + abs(aX) + abs(aY)
        assert d(0, h, 0) == pytest.approx(aX, abs=1e-7 * scale) and d(0, 0, h) == pytest.approx(aY, abs=1e-7 * scale)
        tscale = 1.0 / math.hypot(X, Y)
        assert d(1, h, 0) == pytest.approx(tX, abs=1e-7 * tscale) and d(1, 0, h) == pytest.approx(tY, abs=1e-7 * tscale)


def test_across_the_switching_line_only_the_signs_jump():
    """On X = 0 both semicircles are equally long: theta_c jumps by 2 pi and a changes sign; |a| = pi |Y| / 2."""
    for Y in (0.3, -1.7):
        ap, tp = circle_coordinates(+1e-12, Y)[:2]
        am, tm = circle_coordinates(-1e-12, Y)[:2]
        assert abs(ap) == pytest.approx(abs(am), rel=1e-9) == pytest.approx(0.5 * math.pi * abs(Y), rel=1e-9)
        assert abs(tp - tm) == pytest.approx(2 * math.pi, rel=1e-9)


@pytest.mark.parametrize("start", sorted(STARTS))
def test_exponential_convergence_on_the_plant(plant_path, start):
    """Continuous mode (DOP853, rtol 1e-10), 15 s: alpha(t) = alpha(0) e^(-k t) (the closed loop alpha' = -k alpha,
    integration error ~1e-9), |a| never increases, |(x~, y~)| <= |a| (arc >= chord), and once aligned |a| decays at
    the rate gamma (fit over 8-15 s, where alpha ~ e^-16 alpha(0) makes b1 = 1 to 1e-6: 1e-3 tolerance)."""
    g = CanudasSordalenGains()
    res = simulate(open_plant(plant_path), CanudasSordalenRegulator(g, SP), stop_time=15.0, step=0.02,
                   mode="continuous", initial_pose=to_world(*STARTS[start]))
    assert res.status == "completed"
    t, a, alpha = res.time, res["a"], res["alpha"]
    np.testing.assert_allclose(alpha, alpha[0] * np.exp(-g.k * t), atol=1e-8)
    assert np.all(np.diff(np.abs(a)) <= 1e-9 * abs(a[0]))
    pos = np.hypot(res["x"] - SP[0], res["y"] - SP[1])
    assert np.all(pos <= np.abs(a) * (1 + 1e-9) + 1e-15)
    late = t >= 8.0
    rate = -np.polyfit(t[late], np.log(np.abs(a[late])), 1)[0]
    assert rate == pytest.approx(g.gamma, rel=1e-3)
    assert pos[-1] < 1e-5 * max(1.0, abs(a[0]))


@pytest.mark.parametrize("start", ["far", "ahead", "behind_lateral"])
def test_sampled_mode_settles_with_the_default_gains(plant_path, start):
    """Zero-order hold, h = 0.02 s: inside 1 cm and 1 deg (heading modulo 2 pi) by 12 s (ln(|a(0)|/0.01)/gamma ~ 6 s)."""
    res = simulate(open_plant(plant_path), CanudasSordalenRegulator(setpoint=SP), stop_time=12.0, step=0.02,
                   initial_pose=to_world(*STARTS[start]))
    t = res.time
    pos = np.hypot(res["x"] - SP[0], res["y"] - SP[1])
    head = np.abs(np.remainder(res["theta"] - SP[2] + math.pi, 2 * math.pi) - math.pi)
    inside = (pos <= 0.01) & (head <= math.radians(1))
    assert inside[-1] and np.all(inside[t >= 10.0])
