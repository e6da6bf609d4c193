r"""The Dixon-Jiang-Dawson (2000) oscillator-based kinematic regulator, as a controller block.

Control law (13)-(16) on the transformed kinematics (8)/(10), with the commands mapped
back to the robot by (38)::

    u    = u_a - k z                                              (13)
    u_a  = (k w / delta_d^2) J z_d + Omega_1 z_d                  (14)
    z_d' = (delta_d'/delta_d) z_d + (k w / delta_d^2 + w Omega_1) J z_d    (15)
    Omega_1 = k + delta_d'/delta_d + k w^2 / delta_d^2            (16)
    omega = u1,  v = u2 + u1 (x~ sin(theta) - y~ cos(theta))      (38)

Oscillator in polar form. (15) is a rotation plus a radial scaling, so with
``z_d = delta_d [cos(phi), sin(phi)]`` it is exactly ``phi' = k w / delta_d^2 + w Omega_1``
and ``|z_d| = delta_d`` (21) holds to rounding, not merely to integrator tolerance.
The controller state is ``xc = [phi]`` with ``phi(0) = phase0``.

Practical floor ``delta_min`` (the project's own modification; the paper's Remark 4 says only that
measurement errors call for one and cites a different modified controller). ``delta_d`` of (17) is
replaced by

    delta_d(t) = sqrt(alpha0^2 exp(-2 alpha1 t) + delta_min^2),   delta_min >= 0,

``delta_min = 0`` being exactly (17). The Lyapunov result survives unchanged: the proof
(22)-(32) uses only |z_d| = delta_d (21) and the same ratio ``rho = delta_d'/delta_d`` in
(15) and (16), never the form (17)::

    w'   = u^T J^T z = -u_a^T J z_d + u_a^T J z~                  (skew J, z = z_d - z~)
    u_a^T J z_d = (k w/delta_d^2) z_d^T J^T J z_d + Omega_1 z_d^T J z_d = k w |z_d|^2/delta_d^2 = k w
    z~'  = rho z_d + (k w/delta_d^2 + w Omega_1) J z_d - u_a + k z
         = -k z~ + w J u_a                                          (Omega_1 - rho = k + k w^2/delta_d^2)
    V    = w^2/2 + |z~|^2/2  =>  V' = -k w^2 - k|z~|^2 + w (u_a^T J z~ + z~^T J u_a) = -2 k V

so (33) ``V(t) = V(0) exp(-2 k t)`` holds exactly for any positive, differentiable
``delta_d`` for which ``rho = delta_d'/delta_d``. With the floor, ``w, z~ -> 0`` at rate
``k`` and ``z -> z_d`` with ``|z_d| -> delta_min``; ``phi' ~ w`` dies out, so the pose
converges to a fixed point within a ``delta_min``-neighbourhood of the setpoint, see (37):
``|theta~| = |z1| <= |z|`` and ``|(x~, y~)| = sqrt(z2^2 + (w + z1 z2)^2 / 4)``.
In exchange every ``1/delta_d^2`` factor is at most ``1/delta_min^2``: rounding noise in
``w`` (about 1e-16 |setpoint|) is amplified at most by ``k/delta_min^2`` instead of by
``exp(2 alpha1 t)/alpha0^2`` (2e31 at t = 120 s for alpha1 = 0.3, alpha0 = 1). Measured with
the default gains, setpoint (1, 2, 0.5) and delta_min = 0, an rtol 1e-11 integrator of the
closed loop needs 12e3 right-hand-side calls for 70-80 s and 1.7e6 for 90-100 s (the noisy
commands defeat its error control); with the floor it needs ~200 per 10 s throughout.

All ``delta_d`` quantities are evaluated in log space (``ln delta_d^2`` by logaddexp), so
nothing overflows for large ``t`` when ``delta_min > 0``. With ``delta_min = 0`` the law
itself is singular in floating point once ``exp(2 alpha1 t)/alpha0^2`` overflows
(``t > ~354/alpha1`` s; the block then raises OverflowError or ZeroDivisionError), and
ill-conditioned long before that.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from orchestrate.checks import check_numbers
from orchestrate.errors import ParameterTypeError, WmrCosimError
from orchestrate.controllers.dixon.gains import DixonGains
from orchestrate.controllers.dixon.transform import (Real, error_to_zw, error_to_zw_rate, pose_error, to_zw,
                                                     u_to_velocities, u_to_velocities_rate)
from orchestrate.controllers.block import BlockInfo

__all__ = [
    "SetpointError",
    "MeasurementError",
    "StepError",
    "DixonRegulator",
    "log_delta_d_sq",
    "delta_d",
    "delta_d_rate_ratio",
    "delta_d_rate_ratio_derivative",
    "inv_delta_d_sq_integral",
    "oscillator_rate",
    "phase_increment",
    "aligned_phase",
    "radius_terms",
    "radius_rate_terms",
    "law_gains",
    "law_gains_polar",
    "law_inputs",
    "law_inputs_rate",
    "oscillator_vector_rate",
    "phase_rate",
    "phase_step",
]

_NEG_INF = -math.inf


class SetpointError(WmrCosimError, ValueError):
    """The setpoint is not three finite numbers ``(x_d, y_d, theta_d)``."""


class MeasurementError(WmrCosimError, ValueError):
    """The measured pose handed to the regulator is not finite (the plant has diverged)."""


class StepError(WmrCosimError, ValueError):
    """A controller block was asked to advance by a step ``h`` that is not ``>= 0`` (or a step is not positive)."""


# --------------------------------------------------------------------------------------
# delta_d(t) and friends -- scalar kernels (math module; used by the controller's hot path)
# --------------------------------------------------------------------------------------
def _ln_floor_sq(gains: DixonGains) -> float:
    return 2.0 * math.log(gains.delta_min) if gains.delta_min > 0 else _NEG_INF


def radius_terms(t: float, ln_a0sq: float, alpha1: float, ln_floor_sq: float) -> tuple[float, float, float]:
    """Oscillator radius (17) with the floor, in log space, and the ratio ``rho = delta_d'/delta_d``.

    Implements: (17), Remark 4

    ``delta_d^2 = a + m``, ``a = alpha0^2 exp(-2 alpha1 t)``, ``m = delta_min^2``; the sum is
    taken as ``ln(a + m) = logaddexp(ln a, ln m)``, so nothing overflows for large ``t``.
    Scalar kernel (``math``): the array functions below apply it element by element.

    Parameters
    ----------
    t : time [s].
    ln_a0sq : ``ln alpha0^2`` (``2 ln alpha0``).
    alpha1 : decay rate of (17) [1/s].
    ln_floor_sq : ``ln delta_min^2`` (``-inf`` for ``delta_min = 0``, exactly (17)), see :func:`_ln_floor_sq`.

    Returns
    -------
    ln_dd2 : ``ln delta_d(t)^2``.
    sig : ``a / (a + m)`` (1 without the floor).
    rho : ``delta_d'/delta_d = -alpha1 sig`` [1/s], shared by (15) and (16).
    """
    ln_a = ln_a0sq - 2.0 * alpha1 * t
    if ln_a < ln_floor_sq:  # ln(a + m) = max + log1p(exp(min - max))
        ln_dd2 = ln_floor_sq + math.log1p(math.exp(ln_a - ln_floor_sq))
    elif ln_floor_sq == _NEG_INF:
        ln_dd2 = ln_a
    else:
        ln_dd2 = ln_a + math.log1p(math.exp(ln_floor_sq - ln_a))
    sig = math.exp(ln_a - ln_dd2)
    return ln_dd2, sig, -alpha1 * sig


def radius_rate_terms(alpha1: float, ln_floor_sq: float, ln_dd2: float, sig: float) -> tuple[float, float]:
    """Time derivative of ``rho = delta_d'/delta_d`` (17) with the floor.

    Parameters
    ----------
    alpha1, ln_floor_sq : as for :func:`radius_terms`.
    ln_dd2, sig : from :func:`radius_terms` at the same ``t``.

    Returns
    -------
    rho_rate : ``rho' = 2 alpha1^2 sig (1 - sig)`` [1/s^2] (0 for ``delta_min = 0``).
    oms : ``1 - sig = m/(a + m)``, evaluated as ``exp(ln m - ln delta_d^2)`` without cancellation
        (``rho'' = -4 alpha1^3 sig oms (oms - sig)``).
    """
    oms = math.exp(ln_floor_sq - ln_dd2)
    return 2.0 * alpha1 * alpha1 * sig * oms, oms


def _ln_expm1(x: float) -> float:
    """``ln(exp(x) - 1)`` for ``x >= 0`` without overflow (``-inf`` at 0)."""
    if x > 20.0:
        return x + math.log1p(-math.exp(-x))
    if x > 0.0:
        return math.log(math.expm1(x))
    return _NEG_INF


def _ln_log1p_ratio(lq: float) -> float:
    """``ln(ln(1 + q) / q)`` given ``lq = ln q`` (0 at ``q = 0``)."""
    if lq < -20.0:  # q < 2e-9: ln(1 - q/2 + q^2/3 - ...) = -q/2 + 5 q^2/24 + O(q^3)
        q = math.exp(lq)
        return q * (-0.5 + q * (5.0 / 24.0))
    l1p = lq + math.log1p(math.exp(-lq)) if lq > 0.0 else math.log1p(math.exp(lq))
    return math.log(l1p) - lq


def _step_terms(ln_dd2_t: float, h: float, two_a1: float, ln_m: float) -> tuple[float, float]:
    r"""``(ln(delta_d(t+h)^2 / delta_d(t)^2), ln \int_t^{t+h} ds / delta_d(s)^2)`` for ``h >= 0``.

    With ``a(s) = alpha0^2 e^{-2 alpha1 s}``, ``m = delta_min^2``, ``x = 2 alpha1 h`` and
    ``q = m expm1(x) / delta_d(t)^2``::

        ln(delta_d(t+h)^2 / delta_d(t)^2) = ln(1 + q) - x
        \int ds / delta_d^2 = ln(1 + q) / (2 alpha1 m) = expm1(x) / (2 alpha1 delta_d(t)^2) * ln(1 + q)/q

    The first form of the integral is used for ``q > 1`` (no cancellation of large ``x``
    terms), the second for ``q <= 1`` (no ``1/m`` cancellation for tiny ``delta_min``;
    exact for ``m = 0``). No difference of two ``ln delta_d^2`` values is ever formed, so
    short steps keep full relative precision; sums are taken in logs, so long steps and
    large ``t`` cannot overflow.
    """
    x = two_a1 * h
    lx = _ln_expm1(x)
    if lx == _NEG_INF:
        return 0.0, _NEG_INF
    lq = ln_m - ln_dd2_t + lx
    if lq == _NEG_INF:  # delta_min = 0
        return -x, lx - math.log(two_a1) - ln_dd2_t
    l1p = lq + math.log1p(math.exp(-lq)) if lq > 0.0 else math.log1p(math.exp(lq))  # ln(1 + q)
    if lq > 0.0:
        ln_int = math.log(l1p) - math.log(two_a1) - ln_m
    else:
        ln_int = lx - math.log(two_a1) - ln_dd2_t + _ln_log1p_ratio(lq)
    return l1p - x, ln_int


# --------------------------------------------------------------------------------------
# Kernels of the law (13)-(16): + - * / only, floats or arrays
# --------------------------------------------------------------------------------------
# u = u_a - k z with u_a = g J z_d + Omega_1 z_d is evaluated at two scalings. The block's
# signals (and the C kernel, and the polar phase) use e = z_d/delta_d = [cos phi, sin phi]
# with a = g delta_d, b = Omega_1 delta_d (law_gains_polar); the derivatives of the command
# (command_derivative, the voltage law's command_jet) use e = z_d with a = g, b = Omega_1
# (law_gains). Both feed the one evaluation of (13)-(14), law_inputs. Merging the two
# scalings would change the records' last bits, so both stay; a test holds them together.
def law_gains_polar(k: Real, w: Real, rho: Real, dd: Real) -> tuple[Real, Real]:
    """Coefficients of (14) scaled by ``delta_d``, for ``e = [cos phi, sin phi]``.

    Implements: (16)

    Parameters
    ----------
    k : gain [1/s]; w : transformed state (5) [m]; rho : ``delta_d'/delta_d`` [1/s];
    dd : ``delta_d`` (17).

    Returns
    -------
    a : ``(k w / delta_d^2) delta_d = k w / delta_d``.
    b : ``Omega_1 delta_d = (k + rho) delta_d + a w`` (16).
    """
    kw_dd = k * w / dd
    return kw_dd, (k + rho) * dd + kw_dd * w


def law_gains(k: Real, w: Real, rho: Real, inv_dd2: Real, w_rate: Real,
              rho_rate: Real) -> tuple[Real, Real, Real, Real, Real]:
    """Coefficients of (14)-(16) for ``e = z_d``, the rotation rate of (15), and their time derivatives.

    Parameters
    ----------
    k : gain [1/s]; w : transformed state (5) [m]; rho : ``delta_d'/delta_d`` [1/s];
    inv_dd2 : ``1/delta_d^2``; w_rate : ``w'``; rho_rate : ``rho'`` (:func:`radius_rate_terms`).

    Returns
    -------
    g : ``k w / delta_d^2`` (14).
    om1 : ``Omega_1 = k + rho + g w`` (16).
    phi_rate : ``g + w Omega_1``, the rate of ``J z_d`` in (15) (the phase rate ``phi'``).
    g_rate : ``g' = k w' / delta_d^2 - 2 rho g`` (``(1/delta_d^2)' = -2 rho / delta_d^2``).
    om1_rate : ``Omega_1' = rho' + g' w + g w'``.
    """
    g = k * w * inv_dd2
    om1 = k + rho + g * w
    g_rate = k * w_rate * inv_dd2 - 2.0 * rho * g
    return g, om1, g + w * om1, g_rate, rho_rate + g_rate * w + g * w_rate


def law_inputs(a: Real, b: Real, e1: Real, e2: Real, k: Real, z1: Real, z2: Real) -> tuple[Real, Real]:
    """The law (13)-(14): ``u = a J e + b e - k z`` with ``J e = [-e2, e1]`` (11).

    Implements: (13), (14)

    Parameters
    ----------
    a, b : from :func:`law_gains_polar` (``e = [cos phi, sin phi]``) or :func:`law_gains`
        (``e = z_d``), so that ``a J e + b e = u_a`` (14).
    e1, e2 : the vector ``e``.
    k : gain [1/s]; z1, z2 : transformed state (5) [rad, m].

    Returns
    -------
    u1, u2 : transformed input [rad/s, m/s]; the velocity commands are (38)
        (:func:`~.transform.u_to_velocities`).
    """
    return -a * e2 + b * e1 - k * z1, a * e1 + b * e2 - k * z2


def law_inputs_rate(g: Real, g_rate: Real, om1: Real, om1_rate: Real, zd1: Real, zd2: Real,
                    zd1_rate: Real, zd2_rate: Real, k: Real, z1_rate: Real, z2_rate: Real) -> tuple[Real, Real]:
    """Time derivative of (13)-(14) in the ``e = z_d`` scaling of :func:`law_inputs`.

    Returns
    -------
    u1_rate, u2_rate : ``u' = g' J z_d + g J z_d' + Omega_1' z_d + Omega_1 z_d' - k z'``.
    """
    u1r = -g_rate * zd2 - g * zd2_rate + om1_rate * zd1 + om1 * zd1_rate - k * z1_rate
    u2r = g_rate * zd1 + g * zd1_rate + om1_rate * zd2 + om1 * zd2_rate - k * z2_rate
    return u1r, u2r


def oscillator_vector_rate(rho: Real, phi_rate: Real, zd1: Real, zd2: Real) -> tuple[Real, Real]:
    """The oscillator (15): ``z_d' = rho z_d + phi' J z_d`` (``phi_rate`` from :func:`law_gains`).

    Returns
    -------
    zd1_rate, zd2_rate : components of ``z_d'``.
    """
    return rho * zd1 - phi_rate * zd2, rho * zd2 + phi_rate * zd1


def phase_rate(k: Real, w: Real, rho: Real, inv_dd2: Real) -> Real:
    """Phase rate of (15)-(16) in polar form, ``phi' = w (k + rho) + k w (1 + w^2) / delta_d^2`` [rad/s].

    Implements: (15)

    The same quantity as ``phi_rate`` of :func:`law_gains`, grouped as the block's ``derivative``
    (and the C kernel) evaluate it.
    """
    return w * (k + rho) + k * w * (1.0 + w * w) * inv_dd2


def phase_step(k: Real, w: Real, h: Real, d_ln_dd2: Real, integral: Real) -> Real:
    r"""``\int_t^{t+h} phi' ds`` with ``w`` held: ``w (k h + d_ln_dd2 / 2) + k w (1 + w^2) integral`` [rad].

    Parameters
    ----------
    k : gain [1/s]; w : held transformed state [m]; h : step [s].
    d_ln_dd2 : ``ln(delta_d(t+h)^2 / delta_d(t)^2)``; integral : ``\int_t^{t+h} ds / delta_d^2``
        (both from :func:`_step_terms`).
    """
    return w * (k * h + 0.5 * d_ln_dd2) + k * w * (1.0 + w * w) * integral


# --------------------------------------------------------------------------------------
# Public numpy-friendly helpers (for analysis and for the torque-level backstepping code)
# --------------------------------------------------------------------------------------
def _radius_arrays(t: ArrayLike, gains: DixonGains) -> NDArray:
    """``[ln delta_d^2, rho, rho']`` at each ``t`` (stacked on a new first axis) from :func:`radius_terms`."""
    t = np.asarray(t, dtype=float)
    ln_a0sq, a1, ln_m = 2.0 * math.log(gains.alpha0), float(gains.alpha1), _ln_floor_sq(gains)
    out = np.empty((3,) + t.shape)
    for i in np.ndindex(t.shape):
        ln_dd2, sig, rho = radius_terms(float(t[i]), ln_a0sq, a1, ln_m)
        out[(slice(None),) + i] = ln_dd2, rho, radius_rate_terms(a1, ln_m, ln_dd2, sig)[0]
    return out


def log_delta_d_sq(t: ArrayLike, gains: DixonGains) -> NDArray:
    """``ln delta_d(t)^2 = ln(alpha0^2 e^{-2 alpha1 t} + delta_min^2)`` (17 with the floor), overflow-free.

    Parameters
    ----------
    t : array_like
        Time [s] (any shape).
    gains : DixonGains
        ``alpha0``, ``alpha1`` and ``delta_min`` are used.

    Returns
    -------
    NDArray
        ``ln delta_d(t)^2``, the shape of ``t``.
    """
    return _radius_arrays(t, gains)[0]


def delta_d(t: ArrayLike, gains: DixonGains) -> NDArray:
    """Oscillator radius ``delta_d(t)`` (17) with the practical floor ``delta_min``.

    Parameters
    ----------
    t : array_like
        Time [s] (any shape).
    gains : DixonGains
        ``alpha0``, ``alpha1`` and ``delta_min`` are used.

    Returns
    -------
    NDArray
        ``delta_d(t)`` [units of z], the shape of ``t``.
    """
    return np.exp(0.5 * log_delta_d_sq(t, gains))


def delta_d_rate_ratio(t: ArrayLike, gains: DixonGains) -> NDArray:
    """``rho = delta_d'/delta_d = -alpha1 a/(a + m)`` [1/s], ``a = alpha0^2 e^{-2 alpha1 t}``, ``m = delta_min^2``.

    Parameters
    ----------
    t : array_like
        Time [s] (any shape).
    gains : DixonGains
        ``alpha0``, ``alpha1`` and ``delta_min`` are used.

    Returns
    -------
    NDArray
        ``rho`` [1/s], the shape of ``t``.
    """
    return _radius_arrays(t, gains)[1]


def delta_d_rate_ratio_derivative(t: ArrayLike, gains: DixonGains) -> NDArray:
    """``d rho / dt = 2 alpha1^2 a m / (a + m)^2`` [1/s^2] (0 for ``delta_min = 0``).

    Parameters
    ----------
    t : array_like
        Time [s] (any shape).
    gains : DixonGains
        ``alpha0``, ``alpha1`` and ``delta_min`` are used.

    Returns
    -------
    NDArray
        ``rho'`` [1/s^2], the shape of ``t``.
    """
    return _radius_arrays(t, gains)[2]


def inv_delta_d_sq_integral(t: ArrayLike, h: ArrayLike, gains: DixonGains) -> NDArray:
    r"""``\int_t^{t+h} ds / delta_d(s)^2`` [s per unit z^2] in closed form (``h >= 0``).

    Parameters
    ----------
    t : array_like
        Start of the step [s].
    h : array_like
        Step [s], ``>= 0`` (:class:`StepError` otherwise), broadcast against ``t``.
    gains : DixonGains
        ``alpha0``, ``alpha1`` and ``delta_min`` are used.

    Returns
    -------
    NDArray
        The integral, the broadcast shape of ``t`` and ``h``.
    """
    return _step_arrays(t, h, gains)[1]


def _step_arrays(t: ArrayLike, h: ArrayLike, gains: DixonGains) -> tuple[NDArray, NDArray]:
    two_a1, ln_m = 2.0 * gains.alpha1, _ln_floor_sq(gains)
    t, h = np.broadcast_arrays(np.asarray(t, dtype=float), np.asarray(h, dtype=float))
    if not np.all(h >= 0):          # NaN too, as DixonRegulator.advance refuses it
        raise StepError("a step h >= 0 is needed")
    ln_a0sq = 2.0 * math.log(gains.alpha0)
    d_ln, integral = np.empty(t.shape), np.empty(t.shape)
    for i in np.ndindex(t.shape):     # ln delta_d(t)^2 only: not the rates _radius_arrays adds
        ln_dd2 = radius_terms(float(t[i]), ln_a0sq, float(gains.alpha1), ln_m)[0]
        d_ln[i], ln_int = _step_terms(ln_dd2, float(h[i]), two_a1, ln_m)
        integral[i] = math.exp(ln_int)
    if t.ndim == 0:
        return d_ln[()], integral[()]
    return d_ln, integral


def oscillator_rate(t: ArrayLike, w: ArrayLike, gains: DixonGains) -> NDArray:
    """``phi' = k w / delta_d^2 + w Omega_1`` (15)-(16) [rad/s] in polar form, ``z_d = delta_d [cos phi, sin phi]``.

    Parameters
    ----------
    t : array_like
        Time [s].
    w : array_like
        Transformed state ``w`` (5) [m], broadcast against ``t``.
    gains : DixonGains
        The law's gains.

    Returns
    -------
    NDArray
        ``phi'`` [rad/s] (:func:`phase_rate` element by element).
    """
    ln_dd2, rho, _ = _radius_arrays(t, gains)
    return phase_rate(gains.k, np.asarray(w, dtype=float), rho, np.exp(-ln_dd2))


def phase_increment(t: ArrayLike, h: ArrayLike, w: ArrayLike, gains: DixonGains) -> NDArray:
    r"""``\int_t^{t+h} phi' ds`` with ``w`` held (``h >= 0``) [rad]:
    ``w (k h + ln(delta_d(t+h)/delta_d(t))) + k w (1 + w^2) \int ds/delta_d^2``.

    Parameters
    ----------
    t : array_like
        Start of the step [s].
    h : array_like
        Step [s], ``>= 0``.
    w : array_like
        Transformed state ``w`` (5) [m], held over the step.
    gains : DixonGains
        The law's gains.

    Returns
    -------
    NDArray
        The phase increment [rad] (:func:`phase_step` element by element).
    """
    d_ln, integral = _step_arrays(t, h, gains)
    return phase_step(gains.k, np.asarray(w, dtype=float), np.asarray(h, dtype=float), d_ln, integral)


def aligned_phase(pose: ArrayLike, setpoint: ArrayLike) -> float:
    """``atan2(z2, z1)`` at ``pose``: a ``phase0`` that points ``z_d(0)`` along ``z(0)`` (0 if ``z(0) = 0``).

    This minimises ``|z~(0)|`` for a given ``alpha0`` and usually the start-up commands;
    use it as ``DixonGains(..., phase0=aligned_phase(pose0, setpoint))``.

    Parameters
    ----------
    pose : array_like
        Start pose ``(x, y, theta)`` [m, m, rad].
    setpoint : array_like
        ``(x_d, y_d, theta_d)`` [m, m, rad].

    Returns
    -------
    float
        The phase [rad].
    """
    pose = np.asarray(pose, dtype=float)
    z1, z2, _ = to_zw(pose_error(pose, setpoint), pose[..., 2])
    return float(np.arctan2(z2, z1))


# --------------------------------------------------------------------------------------
# The controller block
# --------------------------------------------------------------------------------------
def _check_setpoint(setpoint: Sequence[float]) -> tuple[float, float, float]:
    """``(x_d, y_d, theta_d)`` as three finite floats, else :class:`SetpointError` (a string is refused)."""
    return check_numbers(setpoint, "setpoint (x_d, y_d, theta_d)", n=3, error=SetpointError)  # type: ignore[return-value]


class DixonRegulator(BlockInfo):
    """Kinematic setpoint regulator (13)-(17), (38) as a co-simulation controller block.

    Reads the pose ``(x, y, theta)`` [m, m, rad], commands ``(v, omega)`` [m/s, rad/s].
    Its one state is the oscillator phase ``phi`` [rad] (``z_d = delta_d [cos phi, sin phi]``).
    Two ways to run it: *continuous* (the master integrates ``derivative`` together with
    the plant) or *sampled* (``advance`` propagates ``phi`` exactly over a step with the
    sampled pose held). ``setpoint = (x_d, y_d, theta_d)``; ``theta_d`` is used as given
    (no wrapping, see :mod:`.transform`).

    Signals recorded each step (:attr:`signal_names`): the commands ``v, omega``, then
    ``w, z1, z2`` (5), ``zd1, zd2`` (15), ``delta_d`` (17) and ``V`` (30).

    (33) is a property of the continuous loop. Sampled with held commands, the loop is a
    perturbation of it: on the ideal unicycle with the default gains, |V/(V(0)e^{-2kt}) - 1|
    reaches 4e-2 to 7e-2 at h = 1 ms and 0.6 to 1.8 at h = 10 ms (still converging to the
    delta_min ball); a 7 m start diverges at h = 0.1 s, since ``phi'(0)`` is -105 rad/s there.
    A non-finite measured pose raises :class:`MeasurementError`.

    Parameters
    ----------
    gains : DixonGains, optional
        The law's gains (default ``DixonGains()``).
    setpoint : sequence of float
        ``(x_d, y_d, theta_d)`` [m, m, rad], three finite numbers (:class:`SetpointError` otherwise).
    """

    measured_roles: tuple[str, ...] = ("x", "y", "theta")
    command_names: tuple[str, ...] = ("v", "omega")
    signal_names: tuple[str, ...] = ("v", "omega", "w", "z1", "z2", "zd1", "zd2", "delta_d", "V")
    n_states: int = 1

    def __init__(self, gains: DixonGains | None = None, setpoint: Sequence[float] = (0.0, 0.0, 0.0)):
        self.gains = DixonGains() if gains is None else gains
        if not isinstance(self.gains, DixonGains):
            raise ParameterTypeError(f"gains must be a DixonGains, got {type(self.gains).__name__}")
        self.setpoint = _check_setpoint(setpoint)
        g = self.gains
        self._k, self._a1 = float(g.k), float(g.alpha1)
        self._ln_a0sq = 2.0 * math.log(g.alpha0)
        self._ln_m = _ln_floor_sq(g)
        self._xd, self._yd, self._thd = self.setpoint
        self._last: tuple[float, ...] | None = None   # (t, x, y, theta, w, ln dd^2, rho) of the last signals()

    def __repr__(self) -> str:
        return f"DixonRegulator({self.gains!r}, setpoint={self.setpoint!r})"

    def _error(self, t: float, measured) -> tuple[float, float, float]:
        """``(x~, y~, theta)`` from the measured pose; :class:`MeasurementError` if not finite."""
        x, y, th = float(measured[0]), float(measured[1]), float(measured[2])
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(th)):
            raise MeasurementError(f"measured pose is not finite at t={t!r}: (x, y, theta) = ({x!r}, {y!r}, {th!r})")
        return x - self._xd, y - self._yd, th

    # -- block interface ----------------------------------------------------------------
    def initial_state(self) -> np.ndarray:
        """``[phase0]``: the direction of ``z_d(0)`` (15).

        Returns
        -------
        ndarray
            The initial controller state ``[phi(0)]`` [rad].
        """
        return np.array([float(self.gains.phase0)])

    def signals(self, t: float, measured: np.ndarray, xc: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Fill ``out`` (``len(signal_names)``) with the signal row at ``t``; ``out[:2]`` are ``(v, omega)``.

        ``z_d = delta_d [cos(phi), sin(phi)]`` is formed here from the phase, so ``|z_d| = delta_d`` (21)
        holds to rounding; ``z~ = z_d - z`` (12) and ``V`` (30) are the recorded ``V`` column.

        Implements: (12), (21), (30)

        Parameters
        ----------
        t : float
            Time [s].
        measured : ndarray
            The measured pose ``(x, y, theta)`` [m, m, rad].
        xc : ndarray
            The controller state ``[phi]`` [rad].
        out : ndarray, optional
            The row to fill (``len(signal_names)``); a new one when None.

        Returns
        -------
        ndarray
            ``out``: ``v, omega, w, z1, z2, zd1, zd2, delta_d, V``.
        """
        if out is None:
            out = np.empty(9)
        ex, ey, th = self._error(t, measured)
        et = th - self._thd
        z2, w, lat = error_to_zw(ex, ey, et, math.cos(th), math.sin(th))  # (5)-(6)
        ln_dd2, _, rho = radius_terms(t, self._ln_a0sq, self._a1, self._ln_m)  # (17)
        dd = math.exp(0.5 * ln_dd2)
        phi = float(xc[0])
        cp, sp = math.cos(phi), math.sin(phi)
        k = self._k
        a, b = law_gains_polar(k, w, rho, dd)  # (14), (16) times |z_d|
        u1, u2 = law_inputs(a, b, cp, sp, k, et, z2)  # (13)-(14)
        zd1, zd2 = dd * cp, dd * sp
        out[0], out[1] = u_to_velocities(u1, u2, lat)  # (v, omega) (38)
        out[2] = w
        out[3] = et
        out[4] = z2
        out[5] = zd1
        out[6] = zd2
        out[7] = dd
        zt1, zt2 = zd1 - et, zd2 - z2  # z~ = z_d - z (12)
        out[8] = 0.5 * (w * w + zt1 * zt1 + zt2 * zt2)  # (30)
        # the sampled master calls advance() next at the same (t, pose): keep what it needs
        self._last = (t, float(measured[0]), float(measured[1]), th, w, ln_dd2, rho)
        return out

    def _w_and_delta(self, t: float, measured: np.ndarray) -> tuple[float, float, float]:
        last = self._last
        if last is not None and last[0] == t and last[1] == measured[0] and last[2] == measured[1] \
                and last[3] == measured[2]:
            return last[4], last[5], last[6]
        ex, ey, th = self._error(t, measured)
        w = error_to_zw(ex, ey, th - self._thd, math.cos(th), math.sin(th))[1]
        ln_dd2, _, rho = radius_terms(t, self._ln_a0sq, self._a1, self._ln_m)
        return w, ln_dd2, rho

    def derivative(self, t: float, measured: np.ndarray, xc: np.ndarray) -> np.ndarray:
        """``[phi']`` with ``phi' = k w / delta_d^2 + w Omega_1`` (15)-(16) [rad/s].

        Parameters
        ----------
        t : float
            Time [s].
        measured : ndarray
            The measured pose ``(x, y, theta)`` [m, m, rad].
        xc : ndarray
            The controller state ``[phi]`` [rad].

        Returns
        -------
        ndarray
            ``[phi']`` [rad/s] (continuous mode).
        """
        w, ln_dd2, rho = self._w_and_delta(t, measured)
        return np.array([phase_rate(self._k, w, rho, math.exp(-ln_dd2))])

    def advance(self, t: float, h: float, measured: np.ndarray, xc: np.ndarray) -> np.ndarray:
        """``[phi(t + h)]``, integrating ``phi'`` exactly over ``[t, t + h]`` with the pose (so ``w``) held.

        ``Delta phi = w (k h + ln delta_d(t+h) - ln delta_d(t)) + k w (1 + w^2) int dt/delta_d^2``,
        the integral in closed form (see :func:`inv_delta_d_sq_integral`).

        Parameters
        ----------
        t : float
            Start of the step [s].
        h : float
            Step [s], ``>= 0`` (:class:`StepError` otherwise).
        measured : ndarray
            The pose ``(x, y, theta)`` sampled at ``t`` and held [m, m, rad].
        xc : ndarray
            ``[phi(t)]`` [rad].

        Returns
        -------
        ndarray
            ``[phi(t + h)]`` [rad] (sampled mode).
        """
        if not h >= 0.0:
            raise StepError(f"advance needs a step h >= 0, got {h!r}")
        w, ln_dd2, _ = self._w_and_delta(t, measured)
        if w == 0.0:
            return np.array([float(xc[0])])
        d_ln_dd2, ln_int = _step_terms(ln_dd2, h, 2.0 * self._a1, self._ln_m)
        return np.array([float(xc[0]) + phase_step(self._k, w, h, d_ln_dd2, math.exp(ln_int))])

    # -- for backstepping (torque-level control needs d/dt of the kinematic commands) ----
    def command_derivative(self, t: float, measured: np.ndarray, xc: np.ndarray,
                           measured_rate: np.ndarray) -> np.ndarray:
        """``[v_c', omega_c']`` [m/s^2, rad/s^2]: time derivative of the commands (38).

        ``measured_rate = (x', y', theta')`` is the pose rate (it need not satisfy the
        rolling constraint); ``phi`` is taken to evolve by :meth:`derivative` (continuous mode).

        Parameters
        ----------
        t : float
            Time [s].
        measured : ndarray
            The measured pose ``(x, y, theta)`` [m, m, rad].
        xc : ndarray
            The controller state ``[phi]`` [rad].
        measured_rate : ndarray
            The pose rate ``(x', y', theta')`` [m/s, m/s, rad/s].

        Returns
        -------
        ndarray
            ``[v_c', omega_c']`` [m/s^2, rad/s^2].
        """
        ex, ey, th = self._error(t, measured)
        xr, yr, thr = float(measured_rate[0]), float(measured_rate[1]), float(measured_rate[2])
        et = th - self._thd
        c, s = math.cos(th), math.sin(th)
        k = self._k
        # transformed state (5)-(6) and its rate
        z2, w, lat = error_to_zw(ex, ey, et, c, s)
        z2r, wr, latr = error_to_zw_rate(xr, yr, thr, et, z2, lat, c, s)
        # delta_d (17), rho = delta_d'/delta_d and rho'
        ln_dd2, sig, rho = radius_terms(t, self._ln_a0sq, self._a1, self._ln_m)
        rhor = radius_rate_terms(self._a1, self._ln_m, ln_dd2, sig)[0]
        inv_dd2 = math.exp(-ln_dd2)
        # oscillator (15) and the law (13)-(16) with their rates
        dd = math.exp(0.5 * ln_dd2)
        phi = float(xc[0])
        zd1, zd2 = dd * math.cos(phi), dd * math.sin(phi)
        g, om1, phir, gr, om1r = law_gains(k, w, rho, inv_dd2, wr, rhor)
        zd1r, zd2r = oscillator_vector_rate(rho, phir, zd1, zd2)
        u1 = law_inputs(g, om1, zd1, zd2, k, et, z2)[0]
        u1r, u2r = law_inputs_rate(g, gr, om1, om1r, zd1, zd2, zd1r, zd2r, k, thr, z2r)
        return np.array(u_to_velocities_rate(u1, u1r, u2r, lat, latr))  # d/dt of (38)
