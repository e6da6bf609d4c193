r"""The smooth time-varying regulator of Teel, Murray & Walsh (1995), as a controller block.

Source: A. R. Teel, R. M. Murray, G. C. Walsh, "Non-holonomic control systems: from
steering to stabilization with sinusoids", International Journal of Control
62(4):849-870, 1995.

On the chained form of the unicycle (see :mod:`.mcloskey_murray`)::

    u1 = -k x1 + x3 cos(w t)
    u2 = -k x2 + x3^2 sin(w t)                 omega = u1,  v = u2 + u1 x3

a smooth (analytic) time-periodic feedback. Such a law can make the origin globally
asymptotically stable but never exponentially (its linearisation at the origin is not
stabilisable; M'Closkey & Murray 1997). First-order averaging gives the rate: ``x1, x2``
settle onto an oscillation driven by ``x3`` and ``x3' ~ -w x3^3 / (2 (k^2 + w^2))``, so
``x3(t) ~ x3(0) / sqrt(1 + w x3(0)^2 t / (k^2 + w^2))`` -- a polynomial ``t^(-1/2)`` decay
(from 1 m the lateral error is still ~0.1 m after 200 s with ``k = w = 1``).

What was verified, and how. The paper itself could not be retrieved here. This law is
the smooth stabilizer that M'Closkey & Murray's homogeneous law extends (as recalled,
not verified against either paper); whether it is Teel, Murray & Walsh's own example,
with these signs and gains, is *not* verified. The signs were fixed by averaging for
this chained form. ``tests/controllers/test_teel.py`` checks the claimed behaviour on the
plant FMU: convergence, and the ``t^(-1/2)`` law of ``x3`` predicted by averaging.
The heading error ``x1`` is not wrapped.
"""

from __future__ import annotations

import numpy as np

from orchestrate.controllers.baselines.mcloskey_murray import ChainedGains, ChainedLaw

__all__ = ["ChainedGains", "TeelRegulator", "averaged_x3"]


def averaged_x3(t, x3_0: float, gains: ChainedGains | None = None):
    """First-order averaging prediction ``x3(t) = x3(0) / sqrt(1 + w x3(0)^2 t / (k^2 + w^2))`` [m]
    (derived for the published law, excitation amplitude 1)."""
    g = ChainedGains() if gains is None else gains
    w, k = g.frequency, g.k
    return x3_0 / np.sqrt(1.0 + w * x3_0 * x3_0 * np.asarray(t, dtype=float) / (k * k + w * w))


class TeelRegulator(ChainedLaw):
    """Teel, Murray & Walsh (1995) smooth time-periodic regulator (no own state): asymptotic, polynomial rate."""

    def excitation(self, x3: float, rho: float) -> tuple[float, float]:
        return x3, x3 * x3
