r"""Samson's time-varying point-stabilising feedback for the chained form, as a controller block.

Source: C. Samson, "Control of chained systems: application to path following and time-varying
point-stabilization of mobile robots", IEEE Transactions on Automatic Control 40(1):64-77,
January 1995 (the construction goes back to C. Samson, "Velocity and torque feedback control
of a nonholonomic cart", Advanced Robot Control, LNCIS 162, Springer, 1991). Dixon, Jiang &
Dawson (2000), Remark 6, name it among the laws to compare with.

The unicycle in chained form (:func:`~orchestrate.controllers.baselines.common.chained_coordinates`;
``x1 = theta~``, ``x2 = x~ cos(theta) + y~ sin(theta)``, ``x3 = x~ sin(theta) - y~ cos(theta)``)::

    x1' = u1,   x2' = u2,   x3' = x2 u1,       omega = u1,   v = u2 + u1 x3

The form implemented (the one this module claims and its test checks)::

    u1 = -k1 x1 + h(x2, x3, t),      h = c (x2^2 + x3^2) sin(w t)
    u2 = -k2 u1 x3 - k3 |u1| x2

with ``k1, k2, k3, c, w > 0``. The second line is Samson's path-following law for the
``(x2, x3)`` subsystem driven by ``u1``: with ``W = k2 x3^2 + x2^2``,

    W' = 2 k2 x3 x2 u1 + 2 x2 (-k2 u1 x3 - k3 |u1| x2) = -2 k3 |u1| x2^2 <= 0

for *any* ``u1``, so ``W`` never increases. The first line drives the heading error ``x1``
while the time-varying term ``h`` -- zero only where ``x2 = x3 = 0`` -- keeps ``u1``
persistently exciting as long as the position is off, which (with the averaging argument of
the paper) makes the origin globally asymptotically stable. The feedback is continuous and
``2 pi / w``-periodic, smooth except where ``u1 = 0`` (the ``|u1|``). Like every law with a
smooth time-varying excitation it is not exponential, and here it is very slow: near the origin
``u1`` is a small oscillation of amplitude ``~ c rho^2`` whose forward and backward travel along
the path nearly cancel, so ``W`` falls only through ``x2^2`` (measured on the plant FMU from a
0.5 m lateral offset: 0.29 m left after 100 s with the defaults, 0.15 m with ``c = 10``).

Units: ``c`` [1/(m^2 s)] turns the squared distance into a turning rate; ``k1`` [1/s];
``k2, k3`` [1]. The heading error ``x1`` is not wrapped.

What was verified, and how. The paper itself could not be retrieved here. The structure
(Samson's path-following law ``u2 = -k2 u1 x3 - k3 |u1| x2`` for the chained form, made a
point stabiliser by a time-varying ``u1 = -k1 x1 + h(t, x)`` with ``h`` vanishing only at the
position) is as recalled; the particular ``h`` above, the gains and whether these are the
paper's own symbols and signs are *not* verified. ``W' <= 0`` is derived above.
``tests/controllers/test_samson.py`` checks the form against an independent evaluation
(world-frame arithmetic written out separately), that ``W`` never increases along a run on
the plant FMU, and that the pose converges on the unicycle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from orchestrate.controllers.baselines.common import (PositiveGains, StatelessBlock, chained_coordinates,
                                                      chained_inputs_to_velocities)

__all__ = ["SamsonGains", "SamsonRegulator"]


@dataclass(frozen=True)
class SamsonGains(PositiveGains):
    """Gains of Samson's time-varying law, all > 0.

    k1 : rate of the heading error ``x1`` [1/s].
    k2 : weight of the lateral error ``x3`` in ``u2`` and in ``W = k2 x3^2 + x2^2`` [1].
    k3 : damping of ``x2`` per unit ``|u1|`` [1].
    c : amplitude of the excitation ``h = c (x2^2 + x3^2) sin(w t)`` [1/(m^2 s)].
    frequency : ``w`` of the excitation [rad/s]; period ``2 pi / w``.

    Defaults ``k1 = 1, k2 = 1, k3 = 2, c = 1, w = 1``: a design choice (not the paper's).
    """

    k1: float = 1.0
    k2: float = 1.0
    k3: float = 2.0
    c: float = 1.0
    frequency: float = 1.0


class SamsonRegulator(StatelessBlock):
    """Samson (1995) time-varying point stabiliser on the chained form (no own state).

    Signals: ``v, omega`` [m/s, rad/s], the chained coordinates ``x1`` [rad], ``x2, x3`` [m] and
    the non-increasing function ``W = k2 x3^2 + x2^2`` [m^2].
    """

    gains_type = SamsonGains
    signal_names: tuple[str, ...] = ("v", "omega", "x1", "x2", "x3", "W")

    def signals(self, t: float, measured: np.ndarray, xc: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        if out is None:
            out = np.empty(len(self.signal_names))
        g = self.gains
        x1, x2, x3 = chained_coordinates(measured, self.setpoint)
        u1 = -g.k1 * x1 + g.c * (x2 * x2 + x3 * x3) * math.sin(g.frequency * t)
        u2 = -g.k2 * u1 * x3 - g.k3 * abs(u1) * x2
        out[0], out[1] = chained_inputs_to_velocities(u1, u2, x3)
        out[2] = x1
        out[3] = x2
        out[4] = x3
        out[5] = g.k2 * x3 * x3 + x2 * x2
        return out
