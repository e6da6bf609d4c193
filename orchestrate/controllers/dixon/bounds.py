"""Theorem 1's bound on the pose error (28) and Remark 3's bound on the input (40), from the initial
condition and the gains alone (nothing fitted to a run).

The one place in the code where the constants of Theorem 1 are computed:

* ``P = ‖Ψ(0)‖`` (35), ``Ψ = [w, z̃]`` with ``z̃ = z_d − z`` (12), from the start pose through (5)-(6)
  and ``z_d(0) = δ_d(0) [cos(phase0), sin(phase0)]`` (15); ``V(0) = P²/2`` (30).
* (34): ``|w(t)| ≤ ‖Ψ(t)‖ = P e^(−k t)``.
* (39): ``‖z(t)‖ ≤ ‖z̃(t)‖ + ‖z_d(t)‖ ≤ P e^(−k t) + δ_d(t)`` with ``‖z_d‖ = δ_d`` (21). With the
  project's floor ``δ_d = sqrt(α0² e^(−2 α1 t) + δ_min²) ≤ α0 e^(−α1 t) + δ_min`` (δ_min = 0 is (17)).
* (37): ``θ̃ = z1`` and ``x̃ = ½(θ̃ sin θ + 2 cos θ) z2 + ½ sin θ w`` (``ỹ`` likewise), so
  ``|θ̃| ≤ ‖z‖`` and ``|x̃|, |ỹ| ≤ ‖z‖ + ¼‖z‖² + ½|w|`` (``|z1 z2| ≤ ‖z‖²/2``).

With (29), ``k > α1``, every exponential above is at most ``e^(−α1 t)``; with ``A = P + α0``:

    |x̃|, |ỹ|, |θ̃| ≤ β0 e^(−β1 t) + r,   β1 = α1,
    β0 = A + A²/4 + A δ_min/2 + P/2,   r = δ_min + δ_min²/4   (r = 0 for δ_min = 0: exactly (28)).

(40) is bounded the same way from ``u = (k w/δ_d²) J z_d + Ω1 z_d − k z`` (13)-(16) with
``|δ_d'/δ_d| ≤ α1``, ``1/δ_d ≤ e^(α1 t)/α0``:

    ‖u‖ ≤ (k + α1) D + (k P/α0) e^(−(k−α1) t) + (k P²/α0) e^(−(2k−α1) t) + k P e^(−k t) + k D,
    D = α0 e^(−α1 t) + δ_min.

The paper prints the third term with ``P`` where ``w² ≤ P² e^(−2kt)`` gives ``P²``; the bound here
uses ``P²``, which is the larger of the two whenever ``P > 1``. Both bounds hold for the law in
continuous time (the proof's setting); a sampled (zero-order-hold) run or a sensor's noise can
cross them, and :func:`check_bound` says where.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from orchestrate.controllers.dixon.gains import DixonGains
from orchestrate.errors import WmrCosimError
from orchestrate.controllers.dixon.transform import error_to_zw, input_map

__all__ = ["Theorem1Bound", "theorem1_bound", "input_norm", "BoundCheck", "check_bound", "BOUND_SLACK", "BoundDataError"]

#: Relative slack of :func:`check_bound`: a row is inside when ``value <= bound (1 + BOUND_SLACK)``;
#: rounding in the record (17 significant digits in the CSV) is far below it.
BOUND_SLACK = 1e-9


class BoundDataError(WmrCosimError, ValueError):
    """:func:`check_bound` was given no rows or arrays of different lengths."""


@dataclass(frozen=True)
class Theorem1Bound:
    """The constants of (28) and (40) for one initial condition and one set of gains.

    Attributes
    ----------
    psi0 : ``‖Ψ(0)‖`` of (34)-(35), ``= sqrt(2 V(0))`` (30).
    beta0, beta1 : (28) ``|x̃|, |ỹ|, |θ̃| ≤ beta0 e^(−beta1 t) + floor``; ``beta1 = α1`` under (29).
    floor : the ``δ_min`` term ``δ_min + δ_min²/4`` (0 without the floor).
    gains : the gains the constants are for.
    """

    psi0: float
    beta0: float
    beta1: float
    floor: float
    gains: DixonGains

    def error_bound(self, t: ArrayLike) -> NDArray:
        """``beta0 e^(−beta1 t) + floor`` (28) at times ``t`` [s] (from the start of the run).

        Implements: (28)
        """
        return self.beta0 * np.exp(-self.beta1 * np.asarray(t, dtype=float)) + self.floor

    def input_bound(self, t: ArrayLike) -> NDArray:
        """Remark 3's bound (40) on ``‖u(t)‖`` (``u`` of (9)) at times ``t`` [s], with ``P²`` on the
        ``w²`` term (module docstring).

        Implements: (40), Remark 3
        """
        g, p = self.gains, self.psi0
        t = np.asarray(t, dtype=float)
        d = g.alpha0 * np.exp(-g.alpha1 * t) + g.delta_min
        return ((g.k + g.alpha1) * d + g.k * p / g.alpha0 * np.exp(-(g.k - g.alpha1) * t)
                + g.k * p * p / g.alpha0 * np.exp(-(2.0 * g.k - g.alpha1) * t)
                + g.k * p * np.exp(-g.k * t) + g.k * d)


def theorem1_bound(pose0: Sequence[float], setpoint: Sequence[float], gains: DixonGains) -> Theorem1Bound:
    """Theorem 1's constants (28) from the start pose and the gains, through (34), (37) and (39).

    Implements: Theorem 1, (34), (35), (39)

    Parameters
    ----------
    pose0 : start pose ``(x, y, theta)`` [m, m, rad].
    setpoint : ``(x_d, y_d, theta_d)`` [m, m, rad].
    gains : the regulator's gains; (29) ``k > alpha1`` holds for every :class:`DixonGains`.

    Returns
    -------
    Theorem1Bound
    """
    x, y, th = (float(v) for v in pose0)
    xd, yd, thd = (float(v) for v in setpoint)
    et = th - thd
    z2, w, _ = error_to_zw(x - xd, y - yd, et, math.cos(th), math.sin(th))
    dd0 = math.hypot(gains.alpha0, gains.delta_min)            # delta_d(0) with the floor, (17)
    zt1 = dd0 * math.cos(gains.phase0) - et                    # z~ = z_d - z (12), z1 = theta~
    zt2 = dd0 * math.sin(gains.phase0) - z2
    p = math.sqrt(w * w + zt1 * zt1 + zt2 * zt2)               # (35)
    a = p + gains.alpha0
    dm = gains.delta_min
    beta0 = a + a * a / 4.0 + a * dm / 2.0 + p / 2.0
    return Theorem1Bound(psi0=p, beta0=beta0, beta1=min(gains.k, gains.alpha1), floor=dm + dm * dm / 4.0,
                         gains=gains)


def input_norm(v: ArrayLike, omega: ArrayLike, error: ArrayLike, theta: ArrayLike) -> NDArray:
    """``||u||`` of the transformed input (9) (:func:`~.transform.input_map`), the signal (40) bounds.

    Parameters
    ----------
    v, omega : linear [m/s] and angular [rad/s] velocity.
    error : ``(..., 3)`` pose error (7); theta : actual heading [rad].

    Returns
    -------
    NDArray
        ``sqrt(u1^2 + u2^2)`` [rad/s, m/s mixed].
    """
    u1, u2 = input_map(v, omega, error, theta)
    return np.hypot(u1, u2)


@dataclass(frozen=True)
class BoundCheck:
    """Whether a signal stayed under its bound at every row.

    Attributes
    ----------
    held : True when every row is inside (with :data:`BOUND_SLACK`).
    rows : rows checked.
    first_violation : time [s] of the first row outside, or None.
    max_ratio : the largest ``value / bound`` over the rows (< 1: inside everywhere).
    """

    held: bool
    rows: int
    first_violation: float | None
    max_ratio: float


def check_bound(t: ArrayLike, value: ArrayLike, bound: ArrayLike) -> BoundCheck:
    """Compare ``value`` with ``bound`` row by row.

    Parameters
    ----------
    t, value, bound : equally long 1-D arrays (time [s], the signal, its bound at those times).

    Returns
    -------
    BoundCheck
        ``held`` is False on a non-finite value or bound (a NaN is never inside) and there must be at
        least one row.

    Raises
    ------
    BoundDataError
        If the arrays are empty or their lengths differ.
    """
    t, value, bound = (np.asarray(a, dtype=float).ravel() for a in (t, value, bound))
    if not (len(t) == len(value) == len(bound)):
        raise BoundDataError(f"check_bound: lengths differ ({len(t)}, {len(value)}, {len(bound)})")
    if len(t) == 0:
        raise BoundDataError("check_bound: no rows")
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        inside = np.isfinite(value) & np.isfinite(bound) & (value <= bound * (1.0 + BOUND_SLACK))
        ratio = np.where(bound > 0, value / bound, np.where(value <= 0, 0.0, np.inf))
    ratio = np.where(np.isnan(ratio), np.inf, ratio)
    bad = np.flatnonzero(~inside)
    return BoundCheck(held=bad.size == 0, rows=len(t), first_violation=float(t[bad[0]]) if bad.size else None,
                      max_ratio=float(np.max(ratio)))
