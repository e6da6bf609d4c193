"""Gains of the Dixon-Jiang-Dawson (2000) kinematic regulator and their validation (29).

The defaults (k = 1, alpha0 = 3, alpha1 = 0.4) are the project's one default set (the default
scenario's, the sweep's, the README's, the Modelica regulator's); with ``phase0`` aligned they suit a
Pioneer-class differential-drive robot (|v| <= ~1.2 m/s, |omega| <= ~5 rad/s) started 1-2 m and
< ~1 rad from the setpoint; see :class:`DixonGains` for the reasoning and the measured peak commands.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, fields

from orchestrate.checks import check_number
from orchestrate.errors import WmrCosimError

__all__ = ["GainError", "GainWarning", "DixonGains"]


class GainError(WmrCosimError, ValueError):
    """The regulator gains violate (29) or are not finite real numbers."""


class GainWarning(UserWarning):
    """The gains are admissible but numerically unwise (k < 2 alpha1)."""


@dataclass(frozen=True)
class DixonGains:
    """Design parameters of (13)-(17), with the project's practical floor ``delta_min`` (see Remark 4).

    Parameters
    ----------
    k : gain of (13)-(16) [1/s]; ``V(t) = V(0) exp(-2 k t)`` (33). Must exceed ``alpha1`` (29).
    alpha0 : initial oscillator radius ``delta_d(0)`` (17) [in units of z, i.e. rad or m].
    alpha1 : decay rate of ``delta_d`` (17) [1/s]; the pose converges like ``exp(-alpha1 t)`` (39).
    delta_min : floor of ``delta_d(t) = sqrt(alpha0^2 exp(-2 alpha1 t) + delta_min^2)``;
        0 is exactly (17). The pose then converges to a ``delta_min``-neighbourhood of
        the setpoint (the project's floor, not the modified controller the paper's Remark 4 cites).
    phase0 : direction of ``z_d(0) = delta_d(0) [cos(phase0), sin(phase0)]`` [rad] (15).

    Why the defaults (k = 1, alpha0 = 3, alpha1 = 0.4, delta_min = 1e-3, phase0 = 0): they are
    the one default set -- the shipped default scenario's, ``Scenario()``'s, a sweep's given no gains,
    the README's and the Modelica ``WMR.Control.DixonRegulator``'s (tests/controllers/test_default_gains.py).
    The start-up command is dominated by ``|u_a(0)| ~ k (|w| + w^2) / alpha0`` (14), (40), and ``v``
    adds ``omega (x~ sin(theta) - y~ cos(theta))`` (38), so peaks grow with ``k`` and shrink with
    ``alpha0``; ``k >= 2 alpha1`` keeps ``k w / delta_d^2 ~ exp((2 alpha1 - k) t)`` from growing
    (k > 2 alpha1 strictly lets the oscillation die out). Measured on the unicycle (continuous,
    DOP853 at rtol 1e-10): from the default scenario's start (-1, -1, pi/2) -> (0, 0, 0) the peaks
    are |v| = 0.57 m/s, |omega| = 0.61 rad/s (0.41 m/s, 0.41 rad/s with ``phase0 =
    aligned_phase(...)``, the default scenario's ``phase0 = "aligned"``), from the README's (2, 1, 0.5)
    2.42 m/s, 1.60 rad/s (0.66, 0.36 aligned), from (-1, -1, 0) 4.80 m/s, 3.13 rad/s (1.47, 1.55
    aligned), a pure 1 m lateral offset 3.91 m/s, 3.13 rad/s; the pose error stays below 1 cm after
    ~14 s from each of these and reaches the ``delta_min`` neighbourhood after ~20 s
    (``ln(alpha0/delta_min)/alpha1``). Within a small robot's 1 m/s, 3 rad/s
    (:data:`orchestrate.scenario.schema.DEFAULT_LIMITS`) only with ``phase0`` aligned and starts
    ~1-2 m and < ~1 rad off: the law is not scale invariant (``w`` is quadratic in the error), so a
    pure 2 m lateral offset needs |v| = 15.9 m/s and (2, 1, 3), facing away, 24.5 m/s even aligned;
    far starts need a larger ``alpha0`` or a smaller ``k`` (the former default, k = 0.3, alpha0 = 2,
    alpha1 = 0.125, peaks at 1.55 m/s from (-1, -1, 0) and settles in ~42 s).
    ``benchmarks/controller_peaks.py`` prints these figures.
    """

    k: float = 1.0
    alpha0: float = 3.0
    alpha1: float = 0.4
    delta_min: float = 1e-3
    phase0: float = 0.0

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> "DixonGains":
        """Raise :class:`GainError` unless (29) holds; warn (:class:`GainWarning`) if ``k < 2 alpha1``.

        (29) is what keeps the terms (18) of Remark 1 bounded.

        Implements: (29), Remark 1

        Returns
        -------
        DixonGains
            ``self``, checked.
        """
        for f in fields(self):
            value = getattr(self, f.name)
            check_number(value, f"gain {f.name}", error=GainError)
        if self.alpha0 <= 0:
            raise GainError(f"alpha0 must be > 0 (delta_d(0) = alpha0, eq. 17), got {self.alpha0!r}")
        if self.alpha1 <= 0:
            raise GainError(f"alpha1 must be > 0 (eq. 17), got {self.alpha1!r}")
        if self.k <= self.alpha1:
            raise GainError(f"k must exceed alpha1 (condition 29), got k={self.k!r}, alpha1={self.alpha1!r}")
        if self.delta_min < 0:
            raise GainError(f"delta_min must be >= 0, got {self.delta_min!r}")
        if self.k < 2.0 * self.alpha1:
            warnings.warn(
                f"k={self.k!r} < 2*alpha1={2.0 * self.alpha1!r}: oscillator frequency grows like "
                f"e^((2α1−k)t) until delta_min stops it",
                GainWarning,
                stacklevel=4,  # validate <- __post_init__ <- __init__ <- caller
            )
        return self
