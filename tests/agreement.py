"""The issue-13 agreement measure between two runs of the same FMU: a signal agrees at an output
point when it lies within 2 % of the reference signal's range (its peak-to-peak value, floored at
1e-12) of the reference, interpolated linearly at that point; the target is >= 98 % of the points.

fmpy records an event twice (before and after, at the same time); ``np.interp`` then takes the
value after the event, which is what our record shows at that time.
"""

from __future__ import annotations

import numpy as np

RANGE_FRACTION = 0.02
MIN_FRACTION_OF_POINTS = 0.98


def fraction_agreeing(t: np.ndarray, ours: np.ndarray, t_ref: np.ndarray, ref: np.ndarray) -> float:
    """Fraction of the points ``t`` at which ``ours`` lies within 2 % of ``ref``'s range of ``ref``."""
    ref = np.asarray(ref, dtype=float)
    t_ref = np.asarray(t_ref, dtype=float)
    # after-event value at a repeated time: interpolate on the last sample of each time
    keep = np.r_[t_ref[1:] != t_ref[:-1], True]
    r = np.interp(t, t_ref[keep], ref[keep])
    tol = RANGE_FRACTION * max(float(np.ptp(ref)), 1e-12)
    return float(np.mean(np.abs(np.asarray(ours, dtype=float) - r) <= tol))


def assert_agree(t: np.ndarray, ours, ref, names) -> None:
    """Assert that every signal of ``names`` agrees (:func:`fraction_agreeing`) at >= 98 % of the points
    ``t``: ``ours[name]`` is our run's signal, ``ref`` fmpy's result (a structured array with ``time``)."""
    for name in names:
        frac = fraction_agreeing(t, ours[name], ref["time"], ref[name].astype(float))
        assert frac >= MIN_FRACTION_OF_POINTS, (name, frac)
