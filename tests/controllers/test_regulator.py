"""DixonRegulator block: delta_d helpers, exact sampled oscillator (advance), interface, command rate."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from orchestrate.controllers import (
    DixonGains,
    DixonRegulator,
    MeasurementError,
    SetpointError,
    aligned_phase,
    delta_d,
    delta_d_rate_ratio,
    delta_d_rate_ratio_derivative,
    inv_delta_d_sq_integral,
    log_delta_d_sq,
    oscillator_rate,
    phase_increment,
    pose_error,
    to_zw,
)

DEFAULT = DixonGains()
PURE = DixonGains(delta_min=0.0)  # exactly (17)
TINY = DixonGains(delta_min=1e-8)  # worst case for 1/delta_min^2 cancellation
FAST = DixonGains(k=10.0, alpha0=1.0, alpha1=5.0, delta_min=1e-3)  # alpha1 ~ 5: exp(2 alpha1 t) = e^1200 at 120 s


def _direct_delta_d(t, g):
    return np.sqrt(g.alpha0**2 * np.exp(-2 * g.alpha1 * np.asarray(t)) + g.delta_min**2)


# ---------------------------------------------------------------------------- delta_d helpers
@pytest.mark.parametrize("g", [DEFAULT, PURE, TINY, FAST], ids=["default", "pure", "tiny", "fast"])
def test_delta_d_is_the_floored_eq17(g):
    t = np.linspace(0, 60 if g.alpha1 < 1 else 3, 301)  # where the direct formula does not underflow
    np.testing.assert_allclose(delta_d(t, g), _direct_delta_d(t, g), rtol=1e-14)
    if g.delta_min == 0:
        np.testing.assert_allclose(delta_d(t, g), g.alpha0 * np.exp(-g.alpha1 * t), rtol=1e-14)
    assert np.all(np.diff(delta_d(t, g)) < 0)


def test_delta_d_helpers_stay_finite_for_large_t():
    t = np.array([120.0, 1e3, 1e5])
    for g in (DEFAULT, TINY, FAST):
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # no overflow/underflow RuntimeWarnings either
            dd, rho, drho = delta_d(t, g), delta_d_rate_ratio(t, g), delta_d_rate_ratio_derivative(t, g)
        assert np.all(np.isfinite(dd)) and np.all(np.isfinite(rho)) and np.all(np.isfinite(drho))
        np.testing.assert_allclose(dd[1:], g.delta_min, rtol=1e-12)
        assert np.all(rho <= 0) and np.all(rho[1:] > -1e-12)
    # without the floor, ln delta_d^2 stays exact even where delta_d^2 itself underflows
    assert log_delta_d_sq(1e3, DixonGains(k=10, alpha0=1, alpha1=5, delta_min=0)) == pytest.approx(-1e4, rel=1e-15, abs=0)


@pytest.mark.parametrize("g", [DEFAULT, PURE, TINY, FAST], ids=["default", "pure", "tiny", "fast"])
def test_rate_ratio_and_its_derivative_match_finite_differences(g):
    t = np.linspace(0.2, 40 if g.alpha1 < 1 else 2.5, 57)
    h = 1e-3 if g.alpha1 < 1 else 1e-4

    def fd(f):  # 4th-order central difference; truncation ~ h^4 f^(5) / 30
        return (-f(t + 2 * h) + 8 * f(t + h) - 8 * f(t - h) + f(t - 2 * h)) / (12 * h)

    rho = delta_d_rate_ratio(t, g)
    np.testing.assert_allclose(rho, fd(lambda s: np.log(_direct_delta_d(s, g))), rtol=0, atol=1e-9 * g.alpha1)
    np.testing.assert_allclose(delta_d_rate_ratio_derivative(t, g), fd(lambda s: delta_d_rate_ratio(s, g)),
                               rtol=0, atol=1e-8 * g.alpha1**2)
    if g.delta_min == 0:
        np.testing.assert_array_equal(rho, -g.alpha1)


CASES = [(0.0, 1e-3), (0.0, 0.7), (3.0, 10.0), (30.0, 1.0), (50.0, 30.0), (100.0, 20.0), (0.0, 120.0),
         (119.9, 0.1), (7.5, 2.0**-30)]  # t + h exact in binary


@pytest.mark.parametrize("g", [DEFAULT, TINY, FAST], ids=["default", "tiny", "fast"])
@pytest.mark.parametrize("t, h", CASES)
def test_inv_delta_d_sq_integral_matches_quadrature(g, t, h):
    # 1/delta_d^2 rises from 1/alpha0^2 to 1/delta_min^2 around t* = ln(alpha0/delta_min)/alpha1
    t_star = math.log(g.alpha0 / g.delta_min) / g.alpha1
    pts = [p for p in (t_star - 3 / g.alpha1, t_star, t_star + 3 / g.alpha1) if t < p < t + h]
    ref = quad(lambda s: 1.0 / _direct_delta_d(s, g) ** 2, t, t + h, points=pts or None,
               epsabs=0, epsrel=1e-13, limit=500)[0]
    assert inv_delta_d_sq_integral(t, h, g) == pytest.approx(ref, rel=1e-12, abs=0)


def test_inv_delta_d_sq_integral_edge_cases():
    assert inv_delta_d_sq_integral(5.0, 0.0, DEFAULT) == 0.0
    # delta_min = 0: int e^{2 a1 s}/a0^2 ds in closed form
    a1, a0 = PURE.alpha1, PURE.alpha0
    exact = (math.exp(2 * a1 * 5) - math.exp(2 * a1 * 3)) / (2 * a1 * a0**2)
    assert inv_delta_d_sq_integral(3.0, 2.0, PURE) == pytest.approx(exact, rel=1e-14, abs=0)
    # long step deep in the floor: h / delta_min^2 (+ the finite head start), no overflow with e^(2*5*1e4)
    assert inv_delta_d_sq_integral(100.0, 1e4, FAST) == pytest.approx(1e4 / FAST.delta_min**2, rel=1e-13, abs=0)
    for bad in (-1.0, math.nan, [0.1, math.nan]):     # a NaN step was taken as h = 0 (integral 0)
        with pytest.raises(ValueError, match="h >= 0"):
            inv_delta_d_sq_integral(0.0, bad, DEFAULT)
        with pytest.raises(ValueError, match="h >= 0"):
            phase_increment(0.0, bad, 0.7, DEFAULT)
    assert inv_delta_d_sq_integral([0.0, 1.0], 1.0, DEFAULT).shape == (2,)


# ---------------------------------------------------------------------------- advance (sampled mode)
def _held_pose(w_target: float, theta: float = 0.4) -> np.ndarray:
    """A pose (setpoint 0) with w = w_target: x~ = 0, theta~ = theta, y~ = -w / (2 cos theta + theta sin theta)."""
    return np.array([0.0, -w_target / (2 * math.cos(theta) + theta * math.sin(theta)), theta])


# without the floor, 1/delta_d^2 ~ e^(2 alpha1 t): only steps ending before 60 s are meaningful
ADVANCE_CASES = [pytest.param(g, t, h, id=f"{name}-t{t:g}-h{h:g}") for name, g in
                 [("default", DEFAULT), ("tiny", TINY), ("fast", FAST), ("pure", PURE)]
                 for t, h in CASES if g.delta_min > 0 or t + h <= 60]


@pytest.mark.parametrize("w", [-3.0, 0.2, 1e-4])
@pytest.mark.parametrize("g, t, h", ADVANCE_CASES)
def test_advance_is_exact_integral_of_phi_rate_with_pose_held(g, t, h, w):
    reg = DixonRegulator(g)
    pose = _held_pose(w)
    assert to_zw(pose_error(pose, (0, 0, 0)), pose[2])[2] == pytest.approx(w, rel=1e-14, abs=0)
    phi0 = np.zeros(1)  # so that phi(t + h) - phi0 is the increment itself, without cancellation
    t_star = math.log(g.alpha0 / g.delta_min) / g.alpha1 if g.delta_min else math.inf
    pts = [p for p in (t_star - 3 / g.alpha1, t_star, t_star + 3 / g.alpha1) if t < p < t + h]
    ref = quad(lambda s: reg.derivative(s, pose, phi0)[0], t, t + h, points=pts or None,
               epsabs=0, epsrel=1e-13, limit=500)[0]
    got = reg.advance(t, h, pose, phi0)[0] - phi0[0]
    assert got == pytest.approx(ref, rel=1e-10, abs=0)
    assert got == pytest.approx(phase_increment(t, h, w, g), rel=1e-12, abs=0)


def test_advance_semigroup_zero_step_and_zero_w():
    reg = DixonRegulator(DEFAULT)
    pose = _held_pose(-1.3)
    phi = reg.initial_state()
    one = reg.advance(2.0, 12.0, pose, phi)
    two = reg.advance(9.0, 5.0, pose, reg.advance(2.0, 7.0, pose, phi))
    assert one[0] == pytest.approx(two[0], rel=1e-13, abs=0)  # |phi| ~ 1e4 here
    assert reg.advance(2.0, 0.0, pose, phi)[0] == phi[0]
    assert reg.advance(2.0, 5.0, np.array([0.5, 0.0, 0.0]), phi)[0] == phi[0]  # w = 0: z_d only shrinks
    with pytest.raises(ValueError):
        reg.advance(0.0, -1e-3, pose, phi)


def test_advance_does_not_overflow_for_large_t_and_fast_decay():
    reg = DixonRegulator(FAST)
    pose = _held_pose(0.5)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        phi = reg.advance(120.0, 1e-3, pose, np.zeros(1))
        row = reg.signals(120.0, pose, phi)
    # deep in the floor: phi' = w (k + rho) + k w (1 + w^2) / delta_min^2 is constant
    rate = 0.5 * 10.0 + 10.0 * 0.5 * 1.25 / 1e-6
    assert phi[0] == pytest.approx(rate * 1e-3, rel=1e-12, abs=0)
    assert np.all(np.isfinite(row))


def test_derivative_matches_numpy_helper():
    rng = np.random.default_rng(7)
    for g in (DEFAULT, PURE, FAST):
        reg = DixonRegulator(g, (0.2, -0.4, 1.0))
        for _ in range(20):
            t, pose, phi = rng.uniform(0, 8), rng.normal(0, 1.5, 3), rng.uniform(-4, 4, 1)
            w = to_zw(pose_error(pose, reg.setpoint), pose[2])[2]
            assert reg.derivative(t, pose, phi)[0] == pytest.approx(float(oscillator_rate(t, w, g)), rel=1e-13, abs=0)


# ---------------------------------------------------------------------------- block interface
def test_block_interface():
    g = DixonGains(phase0=0.7)
    reg = DixonRegulator(g, (1.0, 2.0, 3.0))
    assert reg.measured_roles == ("x", "y", "theta")
    assert reg.command_names == ("v", "omega")
    assert reg.signal_names[:2] == reg.command_names and len(reg.signal_names) == 9
    assert reg.n_states == 1
    xc = reg.initial_state()
    assert xc.shape == (1,) and xc[0] == 0.7
    out = np.full(9, np.nan)
    row = reg.signals(0.0, np.array([0.0, 0.0, 0.0]), xc, out)
    assert row is out and np.all(np.isfinite(out))
    assert np.array_equal(reg.signals(0.0, [0.0, 0.0, 0.0], xc), out)  # lists work, a fresh row is returned
    assert out[7] == pytest.approx(g.alpha0 * math.sqrt(1 + (g.delta_min / g.alpha0) ** 2), rel=1e-15, abs=0)
    assert reg.derivative(0.0, np.zeros(3), xc).shape == (1,)
    assert reg.advance(0.0, 0.1, np.zeros(3), xc).shape == (1,)
    assert DixonRegulator().gains == DixonGains()


def test_commands_at_setpoint_follow_oscillator_only():
    """At z = 0, w = 0: u = Omega_1 z_d = (k + rho) delta_d [cos phi, sin phi] and v = u2 (lat = 0)."""
    g = DixonGains(phase0=0.4)
    reg = DixonRegulator(g, (1.0, -1.0, 0.5))
    row = reg.signals(2.0, np.array([1.0, -1.0, 0.5]), reg.initial_state())
    om1_dd = (g.k + float(delta_d_rate_ratio(2.0, g))) * float(delta_d(2.0, g))
    np.testing.assert_allclose(row[:2], [om1_dd * math.sin(0.4), om1_dd * math.cos(0.4)], rtol=1e-14)


@pytest.mark.parametrize("bad", [(0.0, 1.0), (0.0, 1.0, 2.0, 3.0), (0.0, float("nan"), 0.0), ("a", 0, 0), 5.0])
def test_bad_setpoint_raises(bad):
    with pytest.raises(SetpointError, match="setpoint"):
        DixonRegulator(DEFAULT, bad)


def test_gains_must_be_dixon_gains():
    with pytest.raises(TypeError, match="DixonGains"):
        DixonRegulator({"k": 1.0})  # type: ignore[arg-type]


def test_aligned_phase_points_zd_along_z():
    pose, sp = np.array([-1.0, -1.0, 0.0]), (0.0, 0.0, 0.0)
    phase = aligned_phase(pose, sp)
    reg = DixonRegulator(DixonGains(phase0=phase), sp)
    row = reg.signals(0.0, pose, reg.initial_state())
    z, zd = row[3:5], row[5:7]
    assert z[0] * zd[1] - z[1] * zd[0] == pytest.approx(0.0, abs=1e-15) and z @ zd > 0
    assert aligned_phase([0.0, 0.0, 0.0], sp) == 0.0


# ---------------------------------------------------------------------------- command derivative
@pytest.mark.parametrize("g", [DEFAULT, PURE], ids=["default", "pure"])
def test_command_derivative_matches_finite_differences(g):
    """d/dt (v_c, omega_c) for an arbitrary pose rate (not necessarily rolling) and phi' of (15).

    pose(s) = pose0 + (s - t) rate, phi(s) integrated with rtol 1e-13; 4th-order central
    differences of the commands with h <= 0.01 / |phi'| (error ~ 1e-12 / h + h^4 |c^(5)| / 30,
    the 5th derivative growing like |phi'|^5).
    """
    rng = np.random.default_rng(11)
    reg = DixonRegulator(g, (0.3, -0.2, 0.4))
    for _ in range(6):
        t = rng.uniform(0.5, 15.0)
        pose0, rate = np.array([0.3, -0.2, 0.4]) + rng.normal(0, 0.8, 3), rng.normal(0, 1.0, 3)
        phi0 = rng.uniform(-3, 3)
        h = min(1e-3, 0.01 / abs(reg.derivative(t, pose0, [phi0])[0]))
        sol = solve_ivp(lambda s, p: reg.derivative(t + s, pose0 + s * rate, p), (0, 2 * h), [phi0],
                        method="DOP853", rtol=1e-13, atol=1e-15, dense_output=True)
        sol_b = solve_ivp(lambda s, p: reg.derivative(t + s, pose0 + s * rate, p), (0, -2 * h), [phi0],
                          method="DOP853", rtol=1e-13, atol=1e-15, dense_output=True)

        def cmd(s):
            phi = (sol if s >= 0 else sol_b).sol(s)
            return reg.signals(t + s, pose0 + s * rate, phi)[:2].copy()

        fd = (-cmd(2 * h) + 8 * cmd(h) - 8 * cmd(-h) + cmd(-2 * h)) / (12 * h)
        got = reg.command_derivative(t, pose0, np.array([phi0]), rate)
        np.testing.assert_allclose(got, fd, rtol=1e-6, atol=1e-8 * (1 + np.abs(fd).max()))


@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
def test_non_finite_pose_raises_measurement_error(bad):
    reg = DixonRegulator(DEFAULT)
    pose, xc = np.array([0.1, bad, 0.0]), reg.initial_state()
    for call in (lambda: reg.signals(1.0, pose, xc), lambda: reg.derivative(1.0, pose, xc),
                 lambda: reg.advance(1.0, 0.1, pose, xc), lambda: reg.command_derivative(1.0, pose, xc, np.zeros(3))):
        with pytest.raises(MeasurementError, match="measured pose is not finite at t=1.0"):
            call()
