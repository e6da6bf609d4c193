r"""The rho-exponential homogeneous time-varying regulator of M'Closkey & Murray (1997), as a controller block.

Source: R. T. M'Closkey, R. M. Murray, "Exponential stabilization of driftless nonlinear
control systems using homogeneous feedback", IEEE Transactions on Automatic Control
42(5):614-628, May 1997.

The unicycle in chained form (:func:`~orchestrate.controllers.baselines.common.chained_coordinates`;
``x1 = theta~``, ``x2 = x~ cos(theta) + y~ sin(theta)``, ``x3 = x~ sin(theta) - y~ cos(theta)``)::

    x1' = u1,   x2' = u2,   x3' = x2 u1,       omega = u1,   v = u2 + u1 x3

is homogeneous of degree 0 for the dilation ``delta_l(x) = (l x1, l x2, l^2 x3)``, with the
homogeneous norm ``rho(x) = (x1^4 + x2^4 + x3^2)^(1/4)`` (``rho(delta_l x) = l rho(x)``).
The paper extends a smooth time-periodic asymptotic stabilizer to a homogeneous one by
dividing each time-varying term by the power of ``rho`` that makes it homogeneous of
degree 1. Applied to the smooth law of :mod:`.teel` it gives::

    u1 = -k x1 + (x3 / rho) cos(w t)
    u2 = -k x2 + (x3^2 / rho^3) sin(w t)         (u = 0 at x = 0)

continuous everywhere, smooth away from the origin, not Lipschitz at it. The closed
loop is homogeneous of degree 0 and ``2 pi / w``-periodic, hence *rho-exponentially*
stable: ``rho(x(t)) <= C rho(x(t0)) exp(-lambda (t - t0))`` with ``C, lambda`` independent of
the initial state. First-order averaging (``x3`` dominant) predicts
``x3' ~ -w x3^3 / (2 (k^2 + w^2) rho^4)``, i.e. ``lambda ~ w / (4 (k^2 + w^2))`` for ``rho``
(1/8 for the defaults; the exact periodic contraction is about 0.12 /s).

Units: ``rho`` adds rad^4 and m^4, i.e. it takes 1 rad ~ 1 m (the robot's scale).
The heading error ``x1`` is not wrapped: the block steers ``theta`` to exactly ``theta_d``.

What was verified, and how. Only the paper's abstract could be read here: time-varying
homogeneous feedback, exponential stability with respect to a homogeneous norm in a
non-standard dilation, smooth asymptotic stabilizers extended to homogeneous exponential
ones that are continuous everywhere and smooth away from the origin (and necessarily
non-Lipschitz there), tried on a mobile robot. The dilation ``(1, 1, 2)``, the norm
``rho`` and the law above are the standard ones for the three-state chained form as
recalled; that they (signs, norm, gains ``k = w = 1``) are the paper's own example is
*not* verified. The sign of the ``x3`` terms was fixed here by averaging for this
chained form (the opposite sign destabilises ``x3``). ``tests/controllers/test_mcloskey_murray.py`` checks the claimed
property directly: trajectories from dilated initial states are the dilated
trajectory, and ``rho`` contracts by the same factor every period from any scale.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from orchestrate.controllers.baselines.common import PositiveGains, StatelessBlock, chained_coordinates

__all__ = ["ChainedGains", "McCloskeyMurrayRegulator", "homogeneous_norm"]


@dataclass(frozen=True)
class ChainedGains(PositiveGains):
    """Gains of the chained-form time-periodic laws (:mod:`.mcloskey_murray`, :mod:`.teel`), all > 0.

    k : damping of ``x1, x2`` [1/s].
    frequency : ``w`` of the excitation ``cos(w t), sin(w t)`` [rad/s]; period ``2 pi / w``.
    amplitude : factor ``a`` on both excitation terms (``u1 = -k x1 + a c1 cos(w t)``,
        ``u2 = -k x2 + a c2 sin(w t)``) [1]. The laws as published have ``a = 1`` (the default, the
        form the tests check); the factor keeps the homogeneity (a constant) and lets the controller
        benchmark scale the excitation under an actuator limit, where ``|v| ~ |u1 x3| ~ a |x3|`` far
        from the goal cannot otherwise be reduced by ``k`` or ``w``.
    """

    k: float = 1.0
    frequency: float = 1.0
    amplitude: float = 1.0


def homogeneous_norm(x1: float, x2: float, x3: float) -> float:
    """``rho = (x1^4 + x2^4 + x3^2)^(1/4)``, homogeneous of degree 1 for the dilation ``(l, l, l^2)``."""
    return math.sqrt(math.sqrt(x1 ** 4 + x2 ** 4 + x3 * x3))


class ChainedLaw(StatelessBlock):
    """Shared plumbing of the two chained-form laws: ``signals = (v, omega, x1, x2, x3, rho)``."""

    gains_type = ChainedGains
    signal_names: tuple[str, ...] = ("v", "omega", "x1", "x2", "x3", "rho")

    def excitation(self, x3: float, rho: float) -> tuple[float, float]:
        """Amplitudes ``(c1, c2)`` of ``cos(w t)`` in ``u1`` and ``sin(w t)`` in ``u2``."""
        raise NotImplementedError

    def signals(self, t: float, measured: np.ndarray, xc: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        if out is None:
            out = np.empty(len(self.signal_names))
        x1, x2, x3 = chained_coordinates(measured, self.setpoint)
        rho = homogeneous_norm(x1, x2, x3)
        c1, c2 = self.excitation(x3, rho)
        wt = self.gains.frequency * t
        k = self.gains.k
        a = self.gains.amplitude
        u1 = -k * x1 + a * c1 * math.cos(wt)
        u2 = -k * x2 + a * c2 * math.sin(wt)
        out[0] = u2 + u1 * x3  # v      (inverse input map, Dixon's (38))
        out[1] = u1            # omega
        out[2] = x1
        out[3] = x2
        out[4] = x3
        out[5] = rho
        return out


class McCloskeyMurrayRegulator(ChainedLaw):
    """M'Closkey & Murray (1997) homogeneous, rho-exponential time-periodic regulator (no own state)."""

    def excitation(self, x3: float, rho: float) -> tuple[float, float]:
        if rho == 0.0:
            return 0.0, 0.0
        q = x3 / rho  # |q| <= rho, so u -> 0 continuously at the origin
        return q, q * q / rho
