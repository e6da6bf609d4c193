"""The tolerance tube around a reference signal, and fmpy's ``validate_signal`` band: the two rules
by which :func:`orchestrate.results.compare.compare_signals` checks a result.

    tube = reference_tube(ref_time, ref_values, rel_tol=1e-2, abs_tol=1e-9, time_tol=2e-3)
    lower, upper = tube.bounds(t)

**The tube** is the one of ``fmpy.util.validate_signal`` (and, in spirit, of the
Modelica regression tool csv-compare): around the reference ``y_ref(t)``, piecewise
linear between its samples, a point ``(t, y)`` of the result passes when

    min_{|s-t| <= dt} y_ref(s) - w  <=  y  <=  max_{|s-t| <= dt} y_ref(s) + w

with horizontal half-width ``dt = time_tol * (t_ref[-1] - t_ref[0])`` (it absorbs a
small shift of a steep edge or an event) and vertical half-width
``w = max(abs_tol, rel_tol * (max y_ref - min y_ref))`` (``rel_tol * |y_ref|`` for a
constant reference). fmpy builds the same tube on a 1000-point resampled grid with a
20-sample min/max filter (``time_tol`` ≈ 0.01) and ``w = 0.1 * range`` (``rel_tol = 0.1``);
here the window min/max is exact on the reference's own samples (no resampling), and
``abs_tol`` keeps the tube open around a zero signal. Only result points inside the
reference's time span are checked; a result that stops more than ``dt`` before the
reference ends (or starts after it starts) fails; a NaN/Inf is always outside.
A signal passes when no checked point is outside.

**The fmpy rule** (``rule="fmpy"``, ``wmr-cosim compare --rule fmpy``): the band of
``fmpy.util.validate_signal`` itself, the check of the FMI cross-check results users know, called
as it is: the reference resampled on ``num = 1000`` points, ``dy = rel_tol`` of its range (0.1 by
default, :data:`FMPY_REL_TOL`), a min/max filter of ``dx = round(2 * time_tol * num)`` samples (20
by default: ``time_tol`` = :data:`FMPY_TIME_TOL`); ``abs_tol`` does not apply. Where it differs from
the tube: the band is built on the resampled reference, so a feature narrower than its grid is
lost (a result that follows it fails); the points at the first and last grid instants are not
checked. :func:`~orchestrate.results.compare.compare_signals` adds two checks to fmpy's, as for the
tube: a NaN/Inf value of the result is outside (fmpy's comparisons count it inside), and the result
must cover the reference's span (fmpy's ``validate_result`` asks the same through its stop time).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from orchestrate.errors import WmrCosimError

__all__ = ["CompareError", "Tube", "reference_tube", "FmpyBand", "fmpy_band", "DEFAULT_REL_TOL", "DEFAULT_ABS_TOL",
           "DEFAULT_TIME_TOL", "RULES", "FMPY_REL_TOL", "FMPY_TIME_TOL", "FMPY_SAMPLES"]

#: Vertical tube half-width as a fraction of the reference's range.
DEFAULT_REL_TOL = 1e-2
#: Smallest vertical half-width (signal units): keeps the tube open around a signal that is 0.
DEFAULT_ABS_TOL = 1e-9
#: Horizontal tube half-width as a fraction of the reference's time span.
DEFAULT_TIME_TOL = 2e-3
#: The rules a signal can be checked by: the project's tube, fmpy's ``validate_signal`` band.
RULES = ("tube", "fmpy")
#: fmpy's defaults in this module's terms: ``dy = 0.1``, ``dx = 20`` samples of ``num = 1000``.
FMPY_REL_TOL = 0.1
FMPY_TIME_TOL = 0.01
FMPY_SAMPLES = 1000


class CompareError(WmrCosimError, ValueError):
    """Bad input to a comparison (missing signal, empty or malformed data): one-line cause."""


# -- the tube ------------------------------------------------------------------------------

class _RangeExtrema:
    """Min and max of ``y[l:r]`` for many ``(l, r)`` at once (sparse table, O(n log n) memory)."""

    def __init__(self, y: np.ndarray):
        self.lo, self.hi = [y], [y]
        j = 1
        while 2 ** j <= y.size:
            h = 2 ** (j - 1)
            self.lo.append(np.minimum(self.lo[-1][:-h], self.lo[-1][h:]))
            self.hi.append(np.maximum(self.hi[-1][:-h], self.hi[-1][h:]))
            j += 1

    def query(self, left: np.ndarray, right: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Extrema over ``[left, right)``; ``+inf``/``-inf`` where the range is empty."""
        lo = np.full(left.shape, np.inf)
        hi = np.full(left.shape, -np.inf)
        n = right - left
        ok = n > 0
        k = np.zeros(left.shape, dtype=int)
        k[ok] = np.floor(np.log2(n[ok])).astype(int)
        for level in np.unique(k[ok]):
            sel = ok & (k == level)
            a, b = left[sel], right[sel] - 2 ** level
            lo[sel] = np.minimum(self.lo[level][a], self.lo[level][b])
            hi[sel] = np.maximum(self.hi[level][a], self.hi[level][b])
        return lo, hi


@dataclass
class Tube:
    """The tolerance tube around one reference signal (see the module docstring)."""

    ref_time: np.ndarray
    ref_values: np.ndarray
    width: float  # vertical half-width w (signal units)
    dt: float  # horizontal half-width (s)

    def __post_init__(self) -> None:
        self._extrema = _RangeExtrema(self.ref_values)

    def bounds(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper tube limits at times ``t`` (clipped to the reference's span)."""
        t = np.asarray(t, dtype=float)
        tr, yr = self.ref_time, self.ref_values
        a = np.clip(t - self.dt, tr[0], tr[-1])
        b = np.clip(t + self.dt, tr[0], tr[-1])
        ya, yb = np.interp(a, tr, yr), np.interp(b, tr, yr)
        inner_lo, inner_hi = self._extrema.query(np.searchsorted(tr, a, "left"), np.searchsorted(tr, b, "right"))
        lo = np.minimum(np.minimum(ya, yb), inner_lo)
        hi = np.maximum(np.maximum(ya, yb), inner_hi)
        return lo - self.width, hi + self.width


def reference_tube(ref_time: np.ndarray, ref_values: np.ndarray, rel_tol: float = DEFAULT_REL_TOL,
                   abs_tol: float = DEFAULT_ABS_TOL, time_tol: float = DEFAULT_TIME_TOL) -> Tube:
    """The tube around ``ref_values(ref_time)``: ``w = max(abs_tol, rel_tol * range)``, ``dt = time_tol * span``."""
    tr = np.asarray(ref_time, dtype=float)
    yr = np.asarray(ref_values, dtype=float)
    if tr.ndim != 1 or tr.shape != yr.shape or tr.size == 0:
        raise CompareError(f"reference time and values must be 1-D of equal length, got {tr.shape} and {yr.shape}")
    if not np.all(np.isfinite(tr)):     # a NaN time compares false: it would pass the order check below
        raise CompareError(f"reference time has a NaN/Inf value (sample {int(np.argmin(np.isfinite(tr)))})")
    if np.any(np.diff(tr) < 0):
        raise CompareError("reference time decreases")
    if not tr[-1] > tr[0]:      # one sample (or one instant) spans no time: every result point would pass
        raise CompareError(f"the reference has {tr.size} sample(s) spanning no time (t = {tr[0]:.6g} s); "
                           f"a comparison needs a reference over a time interval")
    for name, tol in (("rel_tol", rel_tol), ("abs_tol", abs_tol), ("time_tol", time_tol)):
        if not (math.isfinite(tol) and tol >= 0):
            raise CompareError(f"{name} must be a finite number >= 0, got {tol!r}")
    span = float(np.ptp(yr))
    w = max(abs_tol, rel_tol * (span if span > 0 else float(np.abs(yr[0]))))
    return Tube(tr, yr, w, time_tol * float(tr[-1] - tr[0]))


@dataclass
class FmpyBand(Tube):
    """The band of ``fmpy.util.validate_signal`` (this module's docstring): its limits on its own grid."""

    band_time: np.ndarray = field(default=None, repr=False)
    band_lo: np.ndarray = field(default=None, repr=False)
    band_hi: np.ndarray = field(default=None, repr=False)

    def bounds(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper limits at times ``t``, interpolated on the band's grid as fmpy does."""
        t = np.asarray(t, dtype=float)
        return np.interp(t, self.band_time, self.band_lo), np.interp(t, self.band_time, self.band_hi)


def fmpy_band(t: np.ndarray, y: np.ndarray, tube: Tube, rel_tol: float, time_tol: float) -> tuple[FmpyBand, np.ndarray]:
    """fmpy's band around ``tube``'s reference and its verdict per point of ``y(t)``.

    Parameters
    ----------
    t, y : ndarray
        The result's time [s] and values of one signal.
    tube : Tube
        The tube around the reference (its samples are the reference fmpy resamples).
    rel_tol : float
        fmpy's ``dy``: the band's half-width as a fraction of the resampled reference's range.
    time_tol : float
        The filter's half-width as a fraction of the span: ``dx = round(2 time_tol FMPY_SAMPLES)`` samples.

    Returns
    -------
    band, outside : FmpyBand, ndarray of bool
        The band (its limits on fmpy's grid, the half-widths fmpy used) and, per point of ``y``, whether
        ``validate_signal`` puts it outside.
    """
    from fmpy.util import validate_signal

    dx = max(1, int(round(2 * time_tol * FMPY_SAMPLES)))
    tr = tube.ref_time.copy()               # validate_signal moves repeated times of its t_ref in place
    with np.errstate(invalid="ignore"):
        t_band, lo, hi, out = validate_signal(t, y, tr, tube.ref_values, num=FMPY_SAMPLES, dx=dx, dy=rel_tol)
    step = (t_band[-1] - t_band[0]) / (FMPY_SAMPLES - 1)
    y_band = np.interp(t_band, tube.ref_time, tube.ref_values)   # the half-width fmpy used, for the report
    span = float(np.ptp(y_band))
    width = span * rel_tol if span > 0 else (0.5 if y_band[0] == 0 else abs(float(y_band[0])) * rel_tol)
    band = FmpyBand(tube.ref_time, tube.ref_values, width, dx / 2 * step, t_band, lo, hi)
    return band, np.asarray(out, dtype=bool)

