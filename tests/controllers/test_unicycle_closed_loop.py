"""Ideal unicycle (1)-(4) + DixonRegulator in closed loop (pure Python, no FMUs).

Checks the Lyapunov identity (33) V(t) = V(0) exp(-2kt), |z_d| = delta_d (21), the
exponential pose envelope of Theorem 1 made explicit with (37) and (39), the decay rate
alpha1, the practical floor over 120 s, and the polar oscillator against the paper's
Cartesian form (15).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from orchestrate.controllers import DixonGains, DixonRegulator, from_zw, pose_error, to_zw
from orchestrate.testing import assert_exponential

J = np.array([[0.0, -1.0], [1.0, 0.0]])  # (11)


def reference_law(t: float, pose: np.ndarray, zd: np.ndarray, g: DixonGains, setpoint) -> tuple:
    """(13)-(16), (38) written directly from the paper, with z_d a Cartesian 2-vector.

    Returns (v, omega, zd_dot, V). delta_d is the floored (17), computed the naive way.
    """
    e = pose_error(pose, setpoint)
    z1, z2, w = (float(a) for a in to_zw(e, pose[2]))
    z = np.array([z1, z2])
    a = g.alpha0**2 * math.exp(-2 * g.alpha1 * t)
    dd2 = a + g.delta_min**2
    rho = -g.alpha1 * a / dd2  # d/dt ln sqrt(dd2)
    om1 = g.k + rho + g.k * w**2 / dd2  # (16)
    ua = (g.k * w / dd2) * (J @ zd) + om1 * zd  # (14)
    u = ua - g.k * z  # (13)
    zd_dot = rho * zd + (g.k * w / dd2 + w * om1) * (J @ zd)  # (15)
    lat = e[0] * math.sin(pose[2]) - e[1] * math.cos(pose[2])
    v, omega = u[1] + u[0] * lat, u[0]  # (38)
    zt = zd - z  # (12)
    return v, omega, zd_dot, 0.5 * w**2 + 0.5 * zt @ zt  # (30)


def closed_loop(g: DixonGains, pose0, setpoint, t_end: float, n: int | None = 3001):
    """Integrate unicycle + regulator (continuous oscillator) with DOP853, rtol 1e-11.

    ``n`` even points and every step (:func:`sampled`, from the dense solution); ``n=None``: the steps
    alone, the solver's own states, without the dense output (a fifth of the cost of a long run)."""
    reg = DixonRegulator(g, setpoint)
    row = np.empty(len(reg.signal_names))

    def rhs(t, s):
        reg.signals(t, s[:3], s[3:], row)
        return [row[0] * math.cos(s[2]), row[0] * math.sin(s[2]), row[1], reg.derivative(t, s[:3], s[3:])[0]]

    sol = solve_ivp(rhs, (0.0, t_end), np.r_[pose0, reg.initial_state()], method="DOP853",
                    rtol=1e-11, atol=1e-12, dense_output=n is not None)
    assert sol.success, sol.message
    if n is None:
        return (sol.t, sol.y, signal_rows(reg, sol.t, sol.y), sol)
    return (*sampled(sol, reg, t_end, n), sol)


def signal_rows(reg: DixonRegulator, ts: np.ndarray, states: np.ndarray) -> np.ndarray:
    """The regulator's signal row at each time of ``ts`` and its column of ``states``."""
    return np.array([reg.signals(t, states[:3, i], states[3:, i]).copy() for i, t in enumerate(ts)])


def sampled(sol, reg: DixonRegulator, t_end: float, n: int = 3001):
    """``(ts, states, signals)`` of the dense solution ``sol`` over [0, ``t_end``]: ``n`` even points and
    every step the solver took there, the regulator's signal row at each."""
    ts = np.unique(np.r_[np.linspace(0.0, t_end, n), sol.t[sol.t <= t_end]])
    states = sol.sol(ts)
    return ts, states, signal_rows(reg, ts, states)


SP0 = (0.0, 0.0, 0.0)
SP1 = (1.0, -2.0, 0.7)
# (error = pose - setpoint, setpoint); the lateral one has x~ = theta~ = 0
STARTS = {
    "(-1,-1,0)": ((-1.0, -1.0, 0.0), SP0),
    "theta~=+pi": ((0.8, -0.6, math.pi), SP1),
    "theta~=-pi": ((-0.5, 1.0, -math.pi), SP1),
    "theta~=2.5pi": ((0.3, 0.2, 2.5 * math.pi), SP1),
    "lateral": ((0.0, 1.5, 0.0), (0.5, 0.5, 0.0)),
    "far": ((-6.0, 4.0, 0.5), SP1),
}
FLOORS = {"pure": 0.0, "floor": DixonGains().delta_min}
#: The former default gains (k 0.3, alpha0 2, alpha1 0.125), for the checks of identities that hold at any
#: gains but are integrated here from far starts at rtol 1e-11: with the default k = 1, alpha1 = 0.4 the
#: far start (-6, 4) commands ~280 m/s, the pure law's delta_d^2 falls to ~1e-20 within the window and the
#: solver stalls (minutes per case), and the 4th-order differences at h = 10 ms miss the faster commands'
#: derivative by ~2e-5 of its scale. The default gains' own closed loop is checked by the other tests here.
SLOW = {"k": 0.3, "alpha0": 2.0, "alpha1": 0.125}


@pytest.fixture(scope="module")
def slow_run():
    """``get(delta_min, err0, setpoint)``: :func:`closed_loop` at the gains :data:`SLOW` with ``delta_min``
    from ``setpoint + err0`` over 60 s (3001 points), integrated once and shared (read-only) by the tests
    of the Lyapunov identity, the decay rate and the input bound, which integrated the same closed loop
    each (the decay-rate test at the very same gains, start and span as the identity's ``pure`` case)."""
    cache: dict[tuple, tuple] = {}

    def get(delta_min: float, err0, setpoint) -> tuple:
        key = (delta_min, tuple(err0), tuple(setpoint))
        if key not in cache:
            run = closed_loop(DixonGains(**SLOW, delta_min=delta_min), np.add(err0, setpoint), setpoint, t_end=60.0)
            for a in run[:3]:
                a.setflags(write=False)
            cache[key] = run
        return cache[key]

    return get


def _pose_envelope(g: DixonGains, v0: float, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A-priori bounds on |theta~| and |(x~, y~)| from (33), (37), (39).

    |w|, |z~| <= sqrt(2 V(0)) e^{-kt}; |z| <= r = delta_d + sqrt(2 V(0)) e^{-kt};
    |theta~| = |z1| <= r; |(x~, y~)| = sqrt(z2^2 + (w + z1 z2)^2 / 4) <= sqrt(r^2 + (|w| + r^2/2)^2 / 4).
    """
    psi = math.sqrt(2 * v0) * np.exp(-g.k * ts)
    r = np.sqrt(g.alpha0**2 * np.exp(-2 * g.alpha1 * ts) + g.delta_min**2) + psi
    return r, np.sqrt(r**2 + 0.25 * (psi + 0.5 * r**2) ** 2)


@pytest.mark.parametrize("floor", FLOORS.values(), ids=FLOORS.keys())
@pytest.mark.parametrize("err0, setpoint", STARTS.values(), ids=STARTS.keys())
def test_lyapunov_identity_and_pose_envelope(err0, setpoint, floor, slow_run):
    g = DixonGains(**SLOW, delta_min=floor)
    ts, s, sig, _ = slow_run(floor, err0, setpoint)     # closed_loop(g, setpoint + err0, setpoint, t_end=60.0)
    V = sig[:, 8]
    assert np.all(np.isfinite(sig)) and np.all(np.isfinite(s))
    # (33): the paper's identity, up to integration error. The brief asked for 1 %; the
    # measured deviation is ~1e-8 at rtol 1e-11, so 1e-6 leaves a wide margin.
    live = V > 1e-10
    assert live.sum() > 100 and V[-1] < 1e-10  # the check covers the whole decay
    assert_exponential((ts, {"V": V}), "V", rate=2 * g.k, rel_tol=1e-6, floor=1e-10 / V[0])
    # (21) holds to rounding in polar form
    assert np.abs(np.hypot(sig[:, 5], sig[:, 6]) / sig[:, 7] - 1).max() <= 1e-12
    # Theorem 1 made explicit: the pose stays inside the envelope everywhere
    e = pose_error(s[:3].T, setpoint)
    th_bound, pos_bound = _pose_envelope(g, V[0], ts)
    assert np.all(np.abs(e[:, 2]) <= th_bound * (1 + 1e-9))
    assert np.all(np.hypot(e[:, 0], e[:, 1]) <= pos_bound * (1 + 1e-9))
    # recorded z, w are (5) of the pose, and (37) maps them back
    np.testing.assert_allclose(from_zw(sig[:, 3], sig[:, 4], sig[:, 2], s[2]), e, rtol=0,
                               atol=1e-12 * (1 + np.abs(e).max()) ** 2)


@pytest.mark.parametrize("err0, setpoint", STARTS.values(), ids=STARTS.keys())
def test_pose_error_decays_at_rate_alpha1_without_floor(err0, setpoint, slow_run):
    """Fitted slope of ln max(|x~|, |y~|, |theta~|) over 20-60 s, after the e^{-(k-alpha1)t} transient.

    Theorem 1 gives beta1 = alpha1 here (k = 0.3 > alpha1 = 0.125): z -> z_d, |z_d| = delta_d.
    The direction of z_d still turns slowly (phi' ~ k w/delta_d^2 ~ e^{(2 alpha1 - k) t} = e^{-0.05 t}),
    which bends the fitted slope by a few per cent (measured 0.95-1.01 alpha1 over these starts).
    """
    g = DixonGains(k=0.3, alpha0=2.0, alpha1=0.125, delta_min=0.0)    # the former slow set, explicitly:
    # at the default alpha1 = 0.4, delta_d^2 = 9 e^(-0.8 t) is 1e-20 at 60 s and phi' ~ k w / delta_d^2 stalls DOP853
    assert g == DixonGains(**SLOW, delta_min=0.0)
    ts, s, _, _ = slow_run(0.0, err0, setpoint)          # closed_loop(g, setpoint + err0, setpoint, t_end=60.0)
    e = np.abs(pose_error(s[:3].T, setpoint)).max(axis=1)
    tail = ts >= 20.0
    rate = -np.polyfit(ts[tail], np.log(e[tail]), 1)[0]
    assert 0.9 * g.alpha1 <= rate <= 1.1 * g.alpha1, rate


@pytest.mark.parametrize("err0, setpoint", STARTS.values(), ids=STARTS.keys())
def test_120s_with_default_floor_is_finite_and_ends_in_delta_min_ball(err0, setpoint):
    """With delta_min = 1e-3 nothing overflows and the pose settles within the delta_min ball.

    Bound from (37): |theta~| <= r and |(x~, y~)| <= sqrt(r^2 + (|w| + r^2/2)^2/4) with
    r = delta_d(120) + |Psi(0)| e^{-120 k} = delta_min (1 + 2e-7) + ~1e-15, i.e. <= 1.0001 delta_min.
    Checked at every step the solver took (its own states, the last at t = 120 s): points interpolated
    between them (2001 even ones, with the dense output they need) add nothing that can overflow.
    """
    g = DixonGains()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow / invalid-value RuntimeWarnings anywhere
        ts, s, sig, _ = closed_loop(g, np.add(err0, setpoint), setpoint, t_end=120.0, n=None)
    assert ts[-1] == 120.0 and len(ts) > 100
    assert np.all(np.isfinite(sig)) and np.all(np.isfinite(s))
    e = pose_error(s[:3, -1], setpoint)
    th_bound, pos_bound = _pose_envelope(g, sig[0, 8], ts[-1:])
    assert th_bound[0] <= 1.0001 * g.delta_min and pos_bound[0] <= 1.0001 * g.delta_min
    assert abs(e[2]) <= th_bound[0] and math.hypot(e[0], e[1]) <= pos_bound[0]
    assert sig[-1, 7] == pytest.approx(g.delta_min, rel=1e-6, abs=0)
    assert np.abs(sig[-1, :2]).max() < 1e-8  # the robot has stopped: u -> k z~ + rho z_d -> 0
    assert sig[-1, 8] < 1e-25  # V = V(0) e^{-72}


def test_polar_oscillator_equals_cartesian_eq15():
    """Same closed loop, oscillator integrated as the paper's 2-vector (15): same trajectory."""
    g = DixonGains(phase0=0.4)
    setpoint = SP1
    pose0 = np.add((-0.5, 1.0, -math.pi), setpoint)

    def rhs(t, s):
        v, omega, zd_dot, _ = reference_law(t, s[:3], s[3:], g, setpoint)
        return [v * math.cos(s[2]), v * math.sin(s[2]), omega, *zd_dot]

    zd0 = g.alpha0 * math.sqrt(1 + (g.delta_min / g.alpha0) ** 2) * np.array([math.cos(0.4), math.sin(0.4)])
    ref = solve_ivp(rhs, (0, 40), np.r_[pose0, zd0], method="DOP853", rtol=1e-11, atol=1e-12, dense_output=True)
    ts, s, sig, _ = closed_loop(g, pose0, setpoint, t_end=40.0, n=401)
    r = ref.sol(ts)
    # both solutions carry ~1e-10 integration error; the closed loop is contracting in (w, z~)
    np.testing.assert_allclose(s[:3], r[:3], rtol=0, atol=1e-7)
    np.testing.assert_allclose(sig[:, 5:7].T, r[3:], rtol=0, atol=1e-7)


@pytest.mark.parametrize("floor", FLOORS.values(), ids=FLOORS.keys())
def test_signals_match_the_paper_written_out(floor):
    g = DixonGains(delta_min=floor)
    rng = np.random.default_rng(3)
    for _ in range(200):
        setpoint = rng.normal(0, 2, 3)
        reg = DixonRegulator(g, setpoint)
        t, phi = rng.uniform(0, 30), rng.uniform(-10, 10)
        pose = setpoint + rng.normal(0, 1.5, 3) * [1, 1, 2]
        row = reg.signals(t, pose, np.array([phi]))
        dd = math.sqrt(g.alpha0**2 * math.exp(-2 * g.alpha1 * t) + g.delta_min**2)
        zd = dd * np.array([math.cos(phi), math.sin(phi)])
        v, omega, zd_dot, V = reference_law(t, pose, zd, g, setpoint)
        z1, z2, w = to_zw(pose_error(pose, setpoint), pose[2])
        want = np.array([v, omega, w, z1, z2, zd[0], zd[1], dd, V])
        # terms reach k w^3 / delta_d^2 ~ 1e5 at t = 30 s: compare at 1e-12 of the row's scale
        np.testing.assert_allclose(row, want, rtol=1e-11, atol=1e-12 * np.abs(want).max())
        # the polar rate is the rotation part of (15): phi' = (z_d x z_d') / delta_d^2
        phidot = (zd[0] * zd_dot[1] - zd[1] * zd_dot[0]) / dd**2
        assert reg.derivative(t, pose, np.array([phi]))[0] == pytest.approx(phidot, rel=1e-11, abs=1e-12)


def test_command_derivative_along_closed_loop():
    """d/dt (v, omega) along the unicycle closed loop: analytic vs 4th-order differences (:data:`SLOW`)."""
    g = DixonGains(**SLOW)
    setpoint = SP1
    _, _, _, sol = closed_loop(g, np.add((-1.0, 0.8, 1.0), setpoint), setpoint, t_end=30.0, n=2)
    reg = DixonRegulator(g, setpoint)
    grid = np.linspace(0.0, 30.0, 3001)
    h = grid[1] - grid[0]
    states = sol.sol(grid)
    cmd = np.array([reg.signals(t, states[:3, i], states[3:, i])[:2].copy() for i, t in enumerate(grid)])
    fd = (-cmd[4:] + 8 * cmd[3:-1] - 8 * cmd[1:-3] + cmd[:-4]) / (12 * h)
    got = []
    for i in range(2, len(grid) - 2):
        q, phi = states[:3, i], states[3:, i]
        v, om = cmd[i]
        got.append(reg.command_derivative(grid[i], q, phi, np.array([v * math.cos(q[2]), v * math.sin(q[2]), om])))
    # h = 0.01 s: truncation h^4 |c^(5)| / 30 and dense-output error 1e-11 / h stay below 1e-7 of the scale
    np.testing.assert_allclose(np.array(got), fd, rtol=0, atol=1e-6 * np.abs(fd).max())


@pytest.mark.parametrize("err0, setpoint", STARTS.values(), ids=STARTS.keys())
def test_input_bound_of_remark3(err0, setpoint, slow_run):
    """|u(t)| below the bound (40) of Remark 3, with the w^2 term's |Psi(0)| squared.

    (40) as printed has ``k |Psi(0)| / alpha0 e^{-(2k - alpha1)t}`` for the ``k w^2/delta_d^2 z_d``
    term, but ``|w| <= |Psi(0)| e^{-kt}`` and ``|z_d| = delta_d`` give ``k |Psi(0)|^2 / alpha0``
    (the powers in (36) are off the same way). The printed bound fails for the far start
    (|u| reaches 3.2x it); the corrected one holds for all starts. delta_min = 0 as in the paper;
    the gains :data:`SLOW` (the far start's solve stalls at the default ones).
    """
    g = DixonGains(**SLOW, delta_min=0.0)
    k, a0, a1 = g.k, g.alpha0, g.alpha1
    # the first 30 s of the shared 60-s solution (same ODE, same DOP853 at rtol 1e-11), sampled as
    # closed_loop(g, ..., t_end=30.0) samples: 3001 points over 30 s and every step the solver took there
    ts, s, sig = sampled(slow_run(0.0, err0, setpoint)[3], DixonRegulator(g, setpoint), 30.0)
    e = pose_error(s[:3].T, setpoint)
    lat = e[:, 0] * np.sin(s[2]) - e[:, 1] * np.cos(s[2])
    u_norm = np.hypot(sig[:, 1], sig[:, 0] - sig[:, 1] * lat)  # u from (9)
    psi = math.sqrt(2 * sig[0, 8])
    bound = (a0 * (k + a1) * np.exp(-a1 * ts) + k * psi / a0 * np.exp(-(k - a1) * ts)
             + k * psi**2 / a0 * np.exp(-(2 * k - a1) * ts) + k * psi * np.exp(-k * ts) + k * a0 * np.exp(-a1 * ts))
    assert np.all(u_norm <= bound)
