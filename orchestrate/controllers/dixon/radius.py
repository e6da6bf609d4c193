r"""The oscillator radius ``delta_d`` (17) with the project's floor ``delta_min``, in log space.

``delta_d(t)^2 = alpha0^2 exp(-2 alpha1 t) + delta_min^2`` and ``rho = delta_d'/delta_d``, the ratio
(15) and (16) share: the scalar kernels the controllers call on their hot path (:func:`radius_terms`,
:func:`radius_rate_terms`, :func:`step_terms`, ``math`` module), and the array functions for
analysis built on them (``log_delta_d_sq`` ... ``phase_increment``). ``ln delta_d^2`` is taken by
logaddexp, so nothing overflows for large ``t`` when ``delta_min > 0`` (see :mod:`.regulator`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from operator import itemgetter

import numpy as np
from numpy.typing import ArrayLike, NDArray

from orchestrate.docstrings import fill_doc
from orchestrate.errors import WmrCosimError
from orchestrate.controllers.dixon.gains import DixonGains
from orchestrate.controllers.dixon.law import law_gains, phase_rate, phase_step

#: The array functions for analysis, built on the scalar kernels (:mod:`.regulator` re-exports them).
ARRAY_FUNCTIONS = ("log_delta_d_sq", "delta_d", "delta_d_rate_ratio", "delta_d_rate_ratio_derivative",
                   "inv_delta_d_sq_integral", "oscillator_rate", "phase_increment")

__all__ = ["StepError", "ln_floor_sq", "radius_terms", "radius_rate_terms", "step_terms", *ARRAY_FUNCTIONS]

#: The parameters the radius functions of (17) share (:func:`orchestrate.docstrings.fill_doc`).
_RADIUS_DOC = {"t_gains": """
    t : array_like
        Time [s] (any shape).
    gains : DixonGains
        ``alpha0``, ``alpha1`` and ``delta_min`` are used.
"""}

_NEG_INF = -math.inf


class StepError(WmrCosimError, ValueError):
    """A controller block was asked to advance by a step ``h`` that is not ``>= 0`` (or a step is not positive)."""


# --------------------------------------------------------------------------------------
# delta_d(t) and friends -- scalar kernels (math module; used by the controller's hot path)
# --------------------------------------------------------------------------------------
def ln_floor_sq(gains: DixonGains) -> float:
    """``ln delta_min^2``, the floor of (17) in log space.

    Parameters
    ----------
    gains : DixonGains
        ``delta_min`` is used.

    Returns
    -------
    float
        ``2 ln delta_min``, or ``-inf`` for ``delta_min = 0`` (exactly (17)).
    """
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
    ln_floor_sq : ``ln delta_min^2`` (``-inf`` for ``delta_min = 0``, exactly (17)), see :func:`ln_floor_sq`.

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


def step_terms(ln_dd2_t: float, h: float, two_a1: float, ln_m: float) -> tuple[float, float]:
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

    Parameters
    ----------
    ln_dd2_t : float
        ``ln delta_d(t)^2`` (:func:`radius_terms`).
    h : float
        Step [s], ``>= 0``.
    two_a1 : float
        ``2 alpha1`` [1/s].
    ln_m : float
        ``ln delta_min^2`` (:func:`ln_floor_sq`).

    Returns
    -------
    d_ln_dd2 : float
        ``ln(delta_d(t+h)^2 / delta_d(t)^2)``.
    ln_integral : float
        ``ln \int_t^{t+h} ds / delta_d(s)^2`` (``-inf`` for ``h = 0``).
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
# Public numpy-friendly helpers (for analysis and for the torque-level backstepping code)
# --------------------------------------------------------------------------------------
def _radius_arrays(t: ArrayLike, gains: DixonGains) -> NDArray:
    """``[ln delta_d^2, rho, rho']`` at each ``t`` (stacked on a new first axis) from :func:`radius_terms`."""
    t = np.asarray(t, dtype=float)
    ln_a0sq, a1, ln_m = 2.0 * math.log(gains.alpha0), float(gains.alpha1), ln_floor_sq(gains)
    out = np.empty((3,) + t.shape)
    for i in np.ndindex(t.shape):
        ln_dd2, sig, rho = radius_terms(float(t[i]), ln_a0sq, a1, ln_m)
        out[(slice(None),) + i] = ln_dd2, rho, radius_rate_terms(a1, ln_m, ln_dd2, sig)[0]
    return out


def _radius_function(name: str, of_rows: Callable[[NDArray], NDArray], summary: str,
                     value: str) -> Callable[[ArrayLike, DixonGains], NDArray]:
    """The public array function ``name(t, gains)`` of (17): ``of_rows`` of :func:`_radius_arrays` at ``t``.

    ``log_delta_d_sq``, ``delta_d``, ``delta_d_rate_ratio`` and ``delta_d_rate_ratio_derivative``
    take the same arguments and return an array of the shape of ``t``; they differ only in what they
    read of the rows ``[ln delta_d^2, rho, rho']``, so one body and one docstring serve them
    (``summary`` and ``value`` are what each docstring says).
    """
    def radius_function(t: ArrayLike, gains: DixonGains) -> NDArray:
        return of_rows(_radius_arrays(t, gains))

    radius_function.__name__ = radius_function.__qualname__ = name
    radius_function.__doc__ = f"""{summary}

    Parameters
    ----------
    %(t_gains)s

    Returns
    -------
    NDArray
        {value}, the shape of ``t``.
    """
    return fill_doc(_RADIUS_DOC)(radius_function)


log_delta_d_sq = _radius_function(
    "log_delta_d_sq", itemgetter(0),
    "``ln delta_d(t)^2 = ln(alpha0^2 e^{-2 alpha1 t} + delta_min^2)`` (17 with the floor), overflow-free.",
    "``ln delta_d(t)^2``")
delta_d = _radius_function(
    "delta_d", lambda rows: np.exp(0.5 * rows[0]),
    "Oscillator radius ``delta_d(t)`` (17) with the practical floor ``delta_min``.",
    "``delta_d(t)`` [units of z]")
delta_d_rate_ratio = _radius_function(
    "delta_d_rate_ratio", itemgetter(1),
    "``rho = delta_d'/delta_d = -alpha1 a/(a + m)`` [1/s], ``a = alpha0^2 e^{-2 alpha1 t}``, ``m = delta_min^2``.",
    "``rho`` [1/s]")
delta_d_rate_ratio_derivative = _radius_function(
    "delta_d_rate_ratio_derivative", itemgetter(2),
    "``d rho / dt = 2 alpha1^2 a m / (a + m)^2`` [1/s^2] (0 for ``delta_min = 0``).",
    "``rho'`` [1/s^2]")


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
    two_a1, ln_m = 2.0 * gains.alpha1, ln_floor_sq(gains)
    t, h = np.broadcast_arrays(np.asarray(t, dtype=float), np.asarray(h, dtype=float))
    if not np.all(h >= 0):          # NaN too, as DixonRegulator.advance refuses it
        raise StepError("a step h >= 0 is needed")
    ln_a0sq = 2.0 * math.log(gains.alpha0)
    d_ln, integral = np.empty(t.shape), np.empty(t.shape)
    for i in np.ndindex(t.shape):     # ln delta_d(t)^2 only: not the rates _radius_arrays adds
        ln_dd2 = radius_terms(float(t[i]), ln_a0sq, float(gains.alpha1), ln_m)[0]
        d_ln[i], ln_int = step_terms(ln_dd2, float(h[i]), two_a1, ln_m)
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
    w = np.asarray(w, dtype=float)
    return phase_rate(*law_gains(gains.k, w, rho, np.exp(-ln_dd2)), w)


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
