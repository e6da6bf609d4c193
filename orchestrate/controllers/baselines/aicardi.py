r"""The polar-coordinate regulator of Aicardi, Casalino, Bicchi & Balestrino (1995), as a controller block.

Source: M. Aicardi, G. Casalino, A. Bicchi, A. Balestrino, "Closed loop steering of
unicycle-like vehicles via Lyapunov techniques", IEEE Robotics & Automation Magazine
2(1):27-35, March 1995.

In the goal frame (origin at the setpoint, x axis along ``theta_d``) the robot at
``(X, Y)`` with heading ``phi`` is described by

    e       = sqrt(X^2 + Y^2)                 distance to the goal [m]
    theta_e = atan2(-Y, -X)                   direction of the vector robot -> goal [rad]
    alpha   = theta_e - phi                   angle between heading and that vector [rad]

    e'       = -u cos(alpha)
    alpha'   = -omega + u sin(alpha) / e
    theta_e' =  u sin(alpha) / e

and the law is

    u     = gamma e cos(alpha)
    omega = k alpha + gamma (cos(alpha) sin(alpha) / alpha) (alpha + h theta_e)

with ``gamma, k, h > 0``. With ``V = lam e^2 / 2 + (alpha^2 + h theta_e^2) / 2`` (any ``lam > 0``)
the closed loop gives ``V' = -lam gamma cos(alpha)^2 e^2 - k alpha^2 <= 0``, and the paper
concludes ``e, alpha, theta_e -> 0`` (asymptotically; the law is discontinuous at the goal
in Cartesian coordinates, as Brockett's condition demands). The heading then converges
to ``theta_d`` modulo ``2 pi``.

What was verified, and how. The paper itself could not be retrieved here. The
kinematics above were derived independently (``theta_e' = (X Y' - Y X')/e^2``) and the
law and ``V`` agree with the brief and with two independent public implementations;
``V'`` above follows by substitution. ``tests/controllers/test_aicardi.py`` checks on the
plant FMU that ``V`` never increases and that ``e, alpha, theta_e -> 0``. The equation
numbers of the paper and the gains of its simulations are *not* verified; the default
gains here are a design choice (see :class:`AicardiGains`).

Singularities. ``sin(alpha)/alpha`` is taken as 1 at ``alpha = 0``. At ``e = 0`` the
direction ``theta_e`` is undefined; the block then uses ``theta_e = 0`` (so
``alpha = -phi``, ``u = 0``) and turns on the spot towards ``theta_d``. It does the same for
``e <= goal_radius`` (default 1e-9 m): the pose is known only to the rounding of its
absolute coordinates (~1e-16 |p| m), so for ``e`` near that the direction ``theta_e`` is
noise and ``omega = k alpha + ...`` would turn the robot at random (seen on the FMU with
a setpoint off the origin: ``V`` grows again once ``e < 1e-10`` m). Angles are
wrapped into ``(-pi, pi]``: ``alpha^2`` and ``theta_e^2`` (so ``V``) are continuous across
the wrap, ``omega`` jumps there (the robot crossing the goal's positive x axis, or facing
exactly away from the goal).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from orchestrate.controllers.baselines.common import GoalRadiusBlock, PositiveGains, goal_frame, wrap_angle

__all__ = ["AicardiGains", "AicardiRegulator", "aicardi_polar"]


@dataclass(frozen=True)
class AicardiGains(PositiveGains):
    """Gains of the polar law, all > 0.

    gamma : ``u = gamma e cos(alpha)`` [1/s].
    k : angular gain [1/s].
    h : weight of ``theta_e`` against ``alpha`` [1].
    lam : weight of ``e^2`` in the recorded Lyapunov function [1/m^2]; does not enter the law.

    Default (``gamma = 1, k = 2, h = 1``): near the goal ``e' ~ -gamma e`` and
    ``(alpha, theta_e)`` follow ``s^2 + k s + gamma^2 h = 0``; ``k = 2 gamma sqrt(h)``
    makes that critically damped with both roots at ``-gamma``, so all three polar
    coordinates decay at about ``gamma = 1 /s`` and ``|u| <= gamma e``.
    """

    gamma: float = 1.0
    k: float = 2.0
    h: float = 1.0
    lam: float = 1.0


def aicardi_polar(measured: Sequence[float], setpoint: Sequence[float],
                  goal_radius: float = 0.0) -> tuple[float, float, float]:
    """``(e, alpha, theta_e)`` [m, rad, rad] of the pose ``measured`` about ``setpoint``
    (``theta_e = 0`` for ``e <= goal_radius``, and at ``e = 0``)."""
    X, Y, phi = goal_frame(measured, setpoint)
    e = math.hypot(X, Y)
    theta_e = math.atan2(-Y, -X) if e > goal_radius and e > 0.0 else 0.0
    return e, wrap_angle(theta_e - phi), theta_e


class AicardiRegulator(GoalRadiusBlock):
    """Aicardi et al. (1995) polar-coordinate setpoint regulator (no own state).

    Signals: ``v, omega`` [m/s, rad/s], ``e`` [m], ``alpha``, ``theta_e`` [rad] and the
    Lyapunov function ``lyapunov = lam e^2/2 + (alpha^2 + h theta_e^2)/2``.
    ``goal_radius`` [m]: distance below which the position counts as reached (``u = 0``).
    """

    gains_type = AicardiGains
    signal_names: tuple[str, ...] = ("v", "omega", "e", "alpha", "theta_e", "lyapunov")

    def signals(self, t: float, measured: np.ndarray, xc: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        if out is None:
            out = np.empty(len(self.signal_names))
        g = self.gains
        e, alpha, theta_e = aicardi_polar(measured, self.setpoint, self.goal_radius)
        ca = math.cos(alpha)
        sinc = math.sin(alpha) / alpha if alpha != 0.0 else 1.0
        out[0] = g.gamma * e * ca if e > self.goal_radius else 0.0  # reached: turn on the spot
        out[1] = g.k * alpha + g.gamma * ca * sinc * (alpha + g.h * theta_e)
        out[2] = e
        out[3] = alpha
        out[4] = theta_e
        out[5] = 0.5 * g.lam * e * e + 0.5 * (alpha * alpha + g.h * theta_e * theta_e)
        return out
