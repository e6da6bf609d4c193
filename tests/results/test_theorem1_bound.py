"""Theorem 1's bound (28) and Remark 3's bound (40) as the summary and the figures draw them
(``controllers/dixon/bounds.py``, ``results/summary.py``).

References, each independent of the project's code path:

* the constants by hand, from the paper's matrices written out here: T of (6) applied to the pose
  error gives (z1, z2, w) (5), z_d(0) = delta_d(0) (cos phase0, sin phase0) (15), Psi of (35), and
  beta0 from (34), (37), (39) as derived in the module docstring of ``bounds.py``;
* the theory: in continuous mode (the proof's setting) every row of every run is inside both bounds,
  from five starts and gain sets, three of them near the edge of (29);
* a run the proof does not cover (the law sampled with a zero-order hold, k = 2 close to
  alpha1 = 1.9) is reported as violated, with the time the bound first fails;
* ``V(0) = ||Psi(0)||^2 / 2`` (30) against the V column the controller recorded.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from orchestrate import DixonGains, DixonRegulator, open_plant, simulate
from orchestrate.controllers.dixon.bounds import BOUND_SLACK, check_bound, theorem1_bound
from orchestrate.results.summary import RunningSummary, theorem1_lines


def _gains(**kw) -> DixonGains:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")          # k < 2 alpha1 warns; these are chosen on purpose
        return DixonGains(**kw)


def _hand_constants(pose, setpoint, k, alpha0, alpha1, delta_min, phase0):
    """(psi0, beta0) written out from the paper: (5)-(7), (15), (35), (34)+(37)+(39)."""
    x, y, th = pose
    xt, yt, tht = x - setpoint[0], y - setpoint[1], th - setpoint[2]
    T = np.array([[0.0, 0.0, 1.0],
                  [math.cos(th), math.sin(th), 0.0],
                  [-tht * math.cos(th) + 2 * math.sin(th), -tht * math.sin(th) - 2 * math.cos(th), 0.0]])
    z1, z2, w = T @ np.array([xt, yt, tht])
    dd0 = math.sqrt(alpha0 ** 2 + delta_min ** 2)
    zd = dd0 * np.array([math.cos(phase0), math.sin(phase0)])
    psi0 = math.sqrt(w ** 2 + float(np.sum((zd - np.array([z1, z2])) ** 2)))
    a = psi0 + alpha0
    return psi0, a + a * a / 4 + a * delta_min / 2 + psi0 / 2


@pytest.mark.parametrize("pose, setpoint, gains", [
    ((-1.0, -1.0, math.pi / 2), (0.0, 0.0, 0.0), dict(k=1.0, alpha0=3.0, alpha1=0.4, delta_min=0.0, phase0=0.0)),
    ((2.0, 1.0, 3.0), (0.5, -0.2, 0.3), dict(k=1.0, alpha0=1.0, alpha1=0.25, delta_min=1e-3, phase0=-0.7)),
])
def test_constants_by_hand(pose, setpoint, gains):
    b = theorem1_bound(pose, setpoint, _gains(**gains))
    psi0, beta0 = _hand_constants(pose, setpoint, **gains)
    assert b.psi0 == pytest.approx(psi0, rel=1e-14)
    assert b.beta0 == pytest.approx(beta0, rel=1e-14)
    assert b.beta1 == gains["alpha1"]
    dm = gains["delta_min"]
    assert b.floor == pytest.approx(dm + dm * dm / 4, abs=1e-18)
    # the first case in closed form: theta~ = pi/2, z = (pi/2, -1), w = pi/2 - 2, z_d(0) = (3, 0)
    if gains["delta_min"] == 0.0:
        p = math.sqrt((math.pi / 2 - 2) ** 2 + (3 - math.pi / 2) ** 2 + 1)
        assert b.psi0 == pytest.approx(p, rel=1e-14)
        assert b.error_bound(0.0) == pytest.approx((p + 3) + (p + 3) ** 2 / 4 + p / 2, rel=1e-14)
        # (40) at t = 0 with P^2 on the w^2 term: (k + a1) a0 + k P / a0 + k P^2 / a0 + k P + k a0
        assert b.input_bound(0.0) == pytest.approx(1.4 * 3 + p / 3 + p * p / 3 + p + 3, rel=1e-14)


CASES = [  # (gains, start): default scenario, README's far start, the slow defaults, two near (29)'s edge
    (dict(k=1.0, alpha0=3.0, alpha1=0.4, delta_min=1e-3), (-1.0, -1.0, math.pi / 2)),
    (dict(k=1.0, alpha0=1.0, alpha1=0.25, delta_min=1e-3), (2.0, 1.0, 3.0)),
    (dict(k=0.3, alpha0=2.0, alpha1=0.125, delta_min=1e-3), (-1.0, -1.0, 0.0)),
    (dict(k=0.5, alpha0=1.0, alpha1=0.45, delta_min=0.0), (-1.0, -1.0, math.pi / 2)),
    (dict(k=2.0, alpha0=0.5, alpha1=1.9, delta_min=0.0), (-1.0, -1.0, math.pi / 2)),
]


@pytest.fixture(scope="module")
def kinematic(built_fmus):
    return built_fmus["Kinematic"]["ME3"]


def _run(fmu, gains, pose, **kw):
    return simulate(open_plant(fmu), DixonRegulator(_gains(**gains)), stop_time=20.0, initial_pose=pose, **kw)


@pytest.mark.parametrize("gains, pose", CASES)
def test_both_bounds_hold_at_every_row_in_continuous_mode(kinematic, gains, pose):
    res = _run(kinematic, gains, pose, step=0.01, mode="continuous", relative_tolerance=1e-8)  # ratio < 0.9: 1e-8 is ample
    th = res.summary()["theorem1"]
    assert th["V0"] == pytest.approx(res["V"][0], rel=1e-12)          # (30) at t = 0
    for key in ("error_bound", "input_bound"):
        assert th[key]["rows"] == len(res)
        assert th[key]["held"], (key, th[key])
        assert 0.0 < th[key]["max_ratio"] < 1.0
    # the bound is the paper's, not a curve through the data: it sits above it with room to spare
    assert th["error_bound"]["max_ratio"] < 0.9


def test_a_sampled_run_near_the_edge_of_29_is_reported_as_violated(kinematic):
    res = _run(kinematic, CASES[4][0], CASES[4][1], step=0.01, solver="rk4")
    th = res.summary()["theorem1"]
    assert not th["error_bound"]["held"]
    t_bad = th["error_bound"]["first_violation_time"]
    assert t_bad is not None and 0.0 < t_bad <= 20.0 and th["error_bound"]["max_ratio"] > 1.0
    # the row named really is outside, and every row before it inside (an independent recount)
    e = res.errors()
    worst = np.max(np.abs(np.c_[e["x_err"], e["y_err"], e["theta_err"]]), axis=1)
    b = theorem1_bound(CASES[4][1], (0, 0, 0), _gains(**CASES[4][0]))
    outside = worst > b.error_bound(res.time) * (1 + BOUND_SLACK)
    assert res.time[np.argmax(outside)] == t_bad and not outside[:np.argmax(outside)].any()
    assert any("NOT held from t = " in line for line in theorem1_lines(res.summary()))


def test_the_summary_is_the_same_chunk_by_chunk(kinematic):
    res = _run(kinematic, CASES[4][0], CASES[4][1], step=0.01, solver="rk4")
    acc = RunningSummary.for_meta(res.names, res.meta)
    for a in range(0, len(res), 37):
        acc.update(res.data[a:a + 37])
    chunked, whole = acc.summary(res.status, res.meta)["theorem1"], res.summary()["theorem1"]
    for key in ("fitted_decay_rate", "fitted_over_alpha1"):     # a merged least-squares slope: to rounding
        assert chunked.pop(key) == pytest.approx(whole.pop(key), rel=1e-10)
    assert chunked == whole                                      # the bound checks exactly


def test_no_bound_for_other_laws_or_missing_gains(kinematic):
    res = _run(kinematic, CASES[0][0], CASES[0][1], step=0.05, solver="rk4", )
    assert "theorem1" in res.summary()
    for meta in ({**res.meta, "controller": "SamsonRegulator"}, {**res.meta, "gains": {}}):
        acc = RunningSummary.for_meta(res.names, meta)
        acc.update(res.data)
        assert "theorem1" not in acc.summary("completed", meta)


def test_check_bound_refuses_what_it_cannot_pass():
    t = np.linspace(0, 1, 5)
    ok = check_bound(t, np.full(5, 0.5), np.ones(5))
    assert ok.held and ok.rows == 5 and ok.first_violation is None and ok.max_ratio == 0.5
    nan = check_bound(t, np.array([0.1, np.nan, 0.1, 0.1, 0.1]), np.ones(5))
    assert not nan.held and nan.first_violation == t[1] and nan.max_ratio == math.inf
    over = check_bound(t, np.array([0.1, 0.1, 1.01, 0.1, 2.0]), np.ones(5))
    assert not over.held and over.first_violation == t[2] and over.max_ratio == 2.0
    bad_bound = check_bound(t, np.zeros(5), np.array([1, 1, np.inf, 1, 1.0]))
    assert not bad_bound.held
    assert check_bound([0.0], [0.2], [0.1]).held is False          # one row is checked, not waved through
    with pytest.raises(ValueError, match="no rows"):
        check_bound([], [], [])
    with pytest.raises(ValueError, match="lengths differ"):
        check_bound(t, np.zeros(4), np.ones(5))
