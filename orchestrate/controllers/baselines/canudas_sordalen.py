r"""The piecewise smooth exponential regulator of Canudas de Wit & Sordalen (1992), as a controller block.

Source: C. Canudas de Wit, O. J. Sordalen, "Exponential stabilization of mobile robots
with nonholonomic constraints", IEEE Transactions on Automatic Control 37(11):1791-1797,
November 1992.

Idea. In the goal frame, every point ``(X, Y)`` off the goal lies on exactly one circle
through the goal that is tangent to the goal's x axis there (centre ``(0, r)``,
``r = (X^2 + Y^2) / (2 Y)``; the x axis itself for ``Y = 0``). Driving along that circle
brings the robot to the goal with heading ``theta_d`` -- which is why the final
orientation is "not arbitrary" but fixed by the circle family (Dixon et al. 2000, Sec. 1).
The law steers the heading error to the circle's tangent and the arc length to zero:

    theta_c = 2 atan(Y / X)                    tangent direction of the circle at (X, Y), in (-pi, pi]
    a       = theta_c r = (X^2+Y^2) atan(Y/X) / Y   signed arc length to the goal (a = X on Y = 0) [m]
    alpha   = wrap(phi - theta_c)             heading error w.r.t. the circle [rad]

    a'     = b1 v,      b1 = a_X cos(phi) + a_Y sin(phi)
    alpha' = omega - b2 v,   b2 = theta_c,X cos(phi) + theta_c,Y sin(phi)

    v     = -gamma b1 a
    omega = b2 v - k alpha                     =>   alpha' = -k alpha,   a' = -gamma b1^2 a

with ``gamma, k > 0``. ``alpha(t) = alpha(0) exp(-k t)`` exactly, ``|a|`` never increases,
and once ``alpha`` is small ``b1 -> 1`` (along the circle ``a`` grows at unit rate), so
``|a|`` decays like ``exp(-gamma t)``; since the arc is at least the chord,
``|(x~, y~)| <= |a|``: exponential convergence of the pose (to ``theta_d`` modulo ``2 pi``).
``atan(Y/X)`` takes the short arc: for ``X < 0`` the robot drives forward, for
``X > 0`` backward. The law is smooth except on the goal's y axis ``X = 0`` (both
semicircles equally long: ``theta_c`` jumps by ``2 pi`` -- ``alpha`` does not -- and
``a = +-pi Y/2`` changes sign -- ``|a|`` does not) and at the goal itself.

What was verified, and how. The paper itself (and its abstract) could not be retrieved
here; Dixon, Jiang & Dawson (2000) confirm only "piecewise smooth", "exponential" and
"the orientation of the WMR is not arbitrary". The construction (circles through the
goal tangent to its x axis, arc length and heading error to the tangent) is as recalled;
the formulas for ``a``, ``theta_c``, their gradients and the closed-loop equations above
are derived here, and
``tests/controllers/test_canudas_sordalen.py`` checks them (gradients against finite
differences; ``alpha = alpha(0) exp(-kt)``, ``|a|`` non-increasing, exponential decay on
the plant FMU). The paper's own symbols, equation numbers, sign conventions and gains are
*not* verified.

At the goal (``X = Y = 0``) the block uses ``theta_c = 0``, ``a = 0``: it turns on the spot.
It does the same within ``goal_radius`` (default 1e-9 m) of it: the pose is known only to
the rounding of its absolute coordinates (~1e-16 |p| m), so there ``theta_c`` would be
noise and ``omega = ... - k alpha`` would turn the robot at random.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from orchestrate.controllers.baselines.common import GoalRadiusBlock, PositiveGains, goal_frame, wrap_angle

__all__ = ["CanudasSordalenGains", "CanudasSordalenRegulator", "circle_coordinates"]

_HALF_PI = 0.5 * math.pi


@dataclass(frozen=True)
class CanudasSordalenGains(PositiveGains):
    """Gains, both > 0.

    gamma : rate of the arc length once aligned, ``a' = -gamma b1^2 a`` [1/s].
    k : rate of the heading error, ``alpha' = -k alpha`` [1/s].

    Default ``gamma = 1, k = 2``: the heading aligns with the circle faster than the arc
    shrinks (so ``b1 ~ 1`` for most of the approach); ``|v| = gamma |b1 a|``.
    """

    gamma: float = 1.0
    k: float = 2.0


def _s_series(q: float) -> float:
    """``(q - atan(q)) / q^3 = 1/3 - q^2/5 + q^4/7 - ...`` for ``|q| < 0.1`` (error < 1e-19)."""
    q2 = q * q
    acc = 0.0
    for n in range(8, -1, -1):
        acc = acc * (-q2) + 1.0 / (2 * n + 3)
    return acc


def circle_coordinates(X: float, Y: float) -> tuple[float, float, float, float, float, float]:
    """``(a, theta_c, a_X, a_Y, theta_c_X, theta_c_Y)`` at the goal-frame point ``(X, Y)`` [m].

    ``a`` [m] is the signed arc length to the goal along the circle through ``(X, Y)``
    tangent to the x axis at the goal, ``theta_c`` [rad] the circle's tangent direction,
    and the rest their partial derivatives. Evaluated without cancellation near
    ``Y = 0`` (``a -> X``) and near ``X = 0`` (``X = +0`` side: ``theta_c = pi sign(Y)``).
    At the goal: ``(0, 0, 1, 0, 0, 0)``.
    """
    X, Y = float(X), float(Y)
    if X == 0.0 and Y == 0.0:
        return 0.0, 0.0, 1.0, 0.0, 0.0, 0.0
    r2 = X * X + Y * Y
    if abs(Y) <= abs(X):
        q = Y / X
        A = math.atan(q)  # = theta_c / 2
        g = A / q if q != 0.0 else 1.0  # atan(q)/q
        a = X * (1.0 + q * q) * g
        a_X = 2.0 * g - 1.0
        s = _s_series(q) if abs(q) < 0.1 else (q - A) / (q * q * q)
        a_Y = A + q * s  # = A + (q - atan q)/q^2
    else:
        p = X / Y
        A = math.copysign(_HALF_PI, p) - math.atan(p)  # atan(Y/X), |p| <= 1; p = +-0 picks the side
        a = r2 * A / Y
        a_X = 2.0 * p * A - 1.0
        a_Y = A * (1.0 - p * p) + p
    return a, 2.0 * A, a_X, a_Y, -2.0 * Y / r2, 2.0 * X / r2


class CanudasSordalenRegulator(GoalRadiusBlock):
    """Canudas de Wit & Sordalen (1992) piecewise smooth exponential regulator (no own state).

    Signals: ``v, omega`` [m/s, rad/s], the arc length ``a`` [m], the heading error to
    the circle ``alpha`` [rad], the circle's tangent direction ``theta_c`` [rad, goal frame].
    ``goal_radius`` [m]: distance below which the position counts as reached (``v = 0``).
    """

    gains_type = CanudasSordalenGains
    signal_names: tuple[str, ...] = ("v", "omega", "a", "alpha", "theta_c")

    def signals(self, t: float, measured: np.ndarray, xc: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        if out is None:
            out = np.empty(len(self.signal_names))
        X, Y, phi = goal_frame(measured, self.setpoint)
        if math.hypot(X, Y) <= self.goal_radius:
            X = Y = 0.0  # reached: turn on the spot (see the module docstring)
        a, theta_c, a_X, a_Y, tc_X, tc_Y = circle_coordinates(X, Y)
        c, s = math.cos(phi), math.sin(phi)
        b1 = a_X * c + a_Y * s
        b2 = tc_X * c + tc_Y * s
        alpha = wrap_angle(phi - theta_c)
        v = -self.gains.gamma * b1 * a
        out[0] = v
        out[1] = b2 * v - self.gains.k * alpha
        out[2] = a
        out[3] = alpha
        out[4] = theta_c
        return out
