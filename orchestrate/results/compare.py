"""Compare a simulation result against a reference result inside a tolerance tube.

    report = compare_signals(res.time, {"x": res["x"]}, ref.time, ref.signals)
    report.passed; write_report(report, "results/compare")   # compare.md, compare.json, PNGs

    wmr-cosim compare RESULT REFERENCE [--signals a,b | --signals x=chassis.x,...]
                      [--interface TOML] [--tol REL] [--abs-tol A] [--time-tol F] [--out DIR]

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
checked. Two checks are added to fmpy's, as here: a NaN/Inf value of the result is outside (fmpy's
comparisons count it inside), and the result must cover the reference's span (fmpy's
``validate_result`` asks the same through its stop time).
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
from orchestrate.errors import WmrCosimError, first_line
from orchestrate.plant.interface import load_interface
from orchestrate.results.reference_io import read_reference
from orchestrate.results.result import SimulationResult
from orchestrate.results.signal_plot import axis_label
from orchestrate.results.summary import jsonable
from orchestrate.textfile import atomic_write_file, atomic_write_text
from orchestrate.units import ROLE_UNIT

__all__ = [
    "CompareError",
    "Tube",
    "reference_tube",
    "SignalComparison",
    "ComparisonReport",
    "compare_signals",
    "write_report",
    "load_result",
    "parse_signals",
    "interface_mapping",
    "plot_comparison",
    "comparison_figure",
    "signal_unit",
    "DEFAULT_REL_TOL",
    "DEFAULT_ABS_TOL",
    "DEFAULT_TIME_TOL",
    "RULES",
    "FMPY_REL_TOL",
    "FMPY_TIME_TOL",
    "FMPY_SAMPLES",
]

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
    """The band of ``fmpy.util.validate_signal`` (module docstring): its limits on its own grid."""

    band_time: np.ndarray = field(default=None, repr=False)
    band_lo: np.ndarray = field(default=None, repr=False)
    band_hi: np.ndarray = field(default=None, repr=False)

    def bounds(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper limits at times ``t``, interpolated on the band's grid as fmpy does."""
        t = np.asarray(t, dtype=float)
        return np.interp(t, self.band_time, self.band_lo), np.interp(t, self.band_time, self.band_hi)


def _fmpy_band(t: np.ndarray, y: np.ndarray, tube: Tube, rel_tol: float, time_tol: float) -> tuple[FmpyBand, np.ndarray]:
    """fmpy's band around ``tube``'s reference and its verdict per point of ``y(t)`` (True: outside)."""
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


# -- comparison ----------------------------------------------------------------------------

@dataclass
class SignalComparison:
    """The verdict on one signal; arrays are kept for the plots, not written to JSON."""

    name: str
    reference_name: str
    passed: bool
    reason: str
    checked: int
    outside: int
    first_failure_time: float | None
    max_excess: float  # largest distance outside the tube (signal units), 0 if none
    max_abs_deviation: float  # max |y - y_ref(t)| over the checked points
    tube_width: float
    tube_dt: float
    time: np.ndarray = field(repr=False, default=None)
    values: np.ndarray = field(repr=False, default=None)
    outside_mask: np.ndarray = field(repr=False, default=None)
    tube: Tube | None = field(repr=False, default=None)
    #: The signal's unit for the plots' axes (``"1"`` dimensionless), ``None`` when none is known.
    unit: str | None = field(repr=False, default=None)

    def to_dict(self) -> dict:
        return {
            "name": self.name, "reference_name": self.reference_name, "passed": self.passed,
            "reason": self.reason, "checked_points": self.checked, "points_outside": self.outside,
            "first_failure_time": self.first_failure_time, "max_excess": jsonable(self.max_excess),
            "max_abs_deviation": jsonable(self.max_abs_deviation), "tube_half_width": self.tube_width,
            "tube_half_width_time": self.tube_dt,
        }


@dataclass
class ComparisonReport:
    """Per-signal verdicts plus the tolerances used; ``passed`` iff every signal passed."""

    signals: list[SignalComparison]
    rel_tol: float
    abs_tol: float
    time_tol: float
    result_source: str = ""
    reference_source: str = ""
    unmatched_reference: tuple[str, ...] = ()
    rule: str = "tube"

    @property
    def passed(self) -> bool:
        return bool(self.signals) and all(s.passed for s in self.signals)

    @property
    def failed(self) -> list[SignalComparison]:
        return [s for s in self.signals if not s.passed]

    def to_dict(self) -> dict:
        out = {
            "passed": self.passed, "result": self.result_source, "reference": self.reference_source,
            "tolerances": {"rel_tol": self.rel_tol, "abs_tol": self.abs_tol, "time_tol": self.time_tol},
            "tube": "y_ref window min/max over |s-t| <= time_tol*span, widened by max(abs_tol, rel_tol*range(y_ref))",
            "signals": [s.to_dict() for s in self.signals],
            "reference_signals_not_compared": list(self.unmatched_reference),
        }
        if self.rule == "fmpy":      # the default's file stays as it was
            out["rule"] = "fmpy"
            out["tube"] = (f"fmpy.util.validate_signal: reference resampled on {FMPY_SAMPLES} points, min/max filter "
                           f"of round(2*time_tol*{FMPY_SAMPLES}) samples, widened by rel_tol*range; NaN/Inf outside")
        return out

    def summary_line(self) -> str:
        n, bad = len(self.signals), self.failed
        where = "the tube" if self.rule == "tube" else "fmpy's validate_signal band"
        if not bad:
            return f"PASS: {n} signal(s) inside {where} (rel_tol={self.rel_tol:g}, time_tol={self.time_tol:g})"
        return f"FAIL: {len(bad)} of {n} signal(s) leave {where}: " + ", ".join(s.name for s in bad)


def signal_unit(name: str, units: Mapping[str, str] | None = None) -> str | None:
    """The unit of the result signal ``name``: ``units[name]`` if given, else the role's SI unit.

    Parameters
    ----------
    name : a result signal's name (a role such as ``"theta"``, or an FMU variable).
    units : units by name (e.g. an FMU's declared units), consulted first.

    Returns
    -------
    str or None
        The unit; ``"1"`` for a dimensionless role (a flag, ``ROLE_UNIT`` ``""``); ``None`` when neither
        ``units`` nor :data:`~orchestrate.units.ROLE_UNIT` knows ``name``.
    """
    unit = (units or {}).get(name, ROLE_UNIT.get(name))
    return None if unit is None else (unit or "1")


def _compare_one(name: str, ref_name: str, t: np.ndarray, y: np.ndarray, tube: Tube,
                 unit: str | None = None, fmpy: tuple[float, float] | None = None) -> SignalComparison:
    """One signal against ``tube``, or with ``fmpy = (rel_tol, time_tol)`` against fmpy's band around its reference."""
    tr = tube.ref_time
    if not np.all(np.isfinite(tube.ref_values)):
        return SignalComparison(name=name, reference_name=ref_name, tube_width=tube.width, tube_dt=tube.dt, time=t,
                                values=y, tube=tube, unit=unit, passed=False, reason="the reference has NaN/Inf values",
                                checked=0, outside=0, first_failure_time=None, max_excess=math.nan,
                                max_abs_deviation=math.nan, outside_mask=np.zeros(t.shape, bool))
    eps = 1e-9 * max(1.0, abs(tr[-1]))
    finite = np.isfinite(y)
    in_span = (t >= tr[0] - eps) & (t <= tr[-1] + eps)     # what the result covers (both rules)
    if fmpy is None:
        checked = in_span
        lower, upper = tube.bounds(np.clip(t, tr[0], tr[-1]))
    else:
        tube, band_out = _fmpy_band(t, y, tube, *fmpy)
        checked = (t > tube.band_time[0]) & (t < tube.band_time[-1])     # fmpy leaves both ends unchecked
        lower, upper = tube.bounds(t)
    with np.errstate(invalid="ignore"):
        excess = np.where(finite, np.maximum(lower - y, y - upper), np.inf)
    # fmpy's rule: a NaN/Inf is outside wherever the result covers the span, its unchecked end instants too
    outside = checked & (excess > 0) if fmpy is None else (checked & band_out) | (in_span & ~finite)
    common = dict(name=name, reference_name=ref_name, tube_width=tube.width, tube_dt=tube.dt, time=t, values=y,
                  tube=tube, unit=unit)
    n_out = int(outside.sum())
    dev = np.abs(y - np.interp(t, tr, tube.ref_values))
    max_dev = float(np.max(dev[checked])) if checked.any() else math.nan
    first = float(t[np.argmax(outside)]) if n_out else None
    reasons = []
    if n_out:
        where = "the tube" if fmpy is None else "fmpy's band"
        reasons.append(f"{n_out} of {int(checked.sum())} points outside {where}, first at t={first:.6g} s")
    if not checked.any():
        reasons.append("no result point inside the reference's time span")
    if in_span.any():   # coverage from every point in the span: fmpy's unchecked ends still count as covered
        t_lo, t_hi = float(t[in_span].min()), float(t[in_span].max())
        if t_hi < tr[-1] - tube.dt - eps:
            reasons.append(f"the result ends at t={t_hi:.6g} s, the reference at {tr[-1]:.6g} s")
        if t_lo > tr[0] + tube.dt + eps:
            reasons.append(f"the result starts at t={t_lo:.6g} s, the reference at {tr[0]:.6g} s")
    inside = "inside the tube" if fmpy is None else "inside fmpy's band"
    return SignalComparison(passed=not reasons, reason="; ".join(reasons) or inside,
                            checked=int(checked.sum()), outside=n_out, first_failure_time=first,
                            max_excess=float(np.max(excess[outside])) if n_out else 0.0,
                            max_abs_deviation=max_dev, outside_mask=outside, **common)


def _pairs(signals, values: Mapping, ref_values: Mapping) -> list[tuple[str, str]]:
    if signals is None:
        pairs = [(n, n) for n in values if n != "time" and n in ref_values]
        if not pairs:
            raise CompareError(
                f"result and reference share no signal (result: {', '.join(list(values)[:8])}; "
                f"reference: {', '.join(list(ref_values)[:8])}); name them with signals=... / --signals")
        return pairs
    pairs = list(signals.items()) if isinstance(signals, Mapping) else [(n, n) for n in signals]
    if not pairs:
        raise CompareError("the list of signals to compare is empty")
    for res_name, ref_name in pairs:
        if res_name not in values:
            raise CompareError(f"the result has no signal '{res_name}' (has: {', '.join(list(values)[:12])})")
        if ref_name not in ref_values:
            raise CompareError(f"the reference has no signal '{ref_name}' (has: {', '.join(list(ref_values)[:12])})")
    return pairs


def compare_signals(time: np.ndarray, values: Mapping[str, np.ndarray], ref_time: np.ndarray,
                    ref_values: Mapping[str, np.ndarray],
                    signals: Sequence[str] | Mapping[str, str] | None = None,
                    rel_tol: float = DEFAULT_REL_TOL, abs_tol: float = DEFAULT_ABS_TOL,
                    time_tol: float = DEFAULT_TIME_TOL, ref_scale: Mapping[str, float] | None = None,
                    result_source: str = "", reference_source: str = "",
                    units: Mapping[str, str] | None = None, rule: str = "tube") -> ComparisonReport:
    """Check each signal of a result against the tube around the reference.

    Parameters
    ----------
    time, values : the result's time (s) and signals by name.
    ref_time, ref_values : the reference's time (s) and signals by name.
    signals : names present in both (default: every shared name), or a mapping
        ``{result name: reference name}``.
    rel_tol, abs_tol, time_tol : tube half-widths (see the module docstring).
    ref_scale : optional factor per *reference* name applied to its values first
        (unit conversion to the result's units, e.g. deg -> rad).
    result_source, reference_source : where the two came from (for the report).
    units : unit of each *result* signal for the plots' axes (e.g. an FMU's declared units); a role
        not in it has its SI unit (:data:`~orchestrate.units.ROLE_UNIT`), any other signal none
        (its axes say "no unit declared").
    rule : {"tube", "fmpy"}
        The project's tube (default) or fmpy's ``validate_signal`` band, with ``dy = rel_tol`` and
        ``dx = round(2 time_tol 1000)`` samples (module docstring; fmpy's own defaults are
        :data:`FMPY_REL_TOL`, :data:`FMPY_TIME_TOL`).

    Returns
    -------
    ComparisonReport
    """
    if rule not in RULES:
        raise CompareError(f"unknown comparison rule {rule!r}; known: {', '.join(RULES)}")
    t = np.asarray(time, dtype=float)
    if t.ndim != 1 or t.size == 0:
        raise CompareError(f"result time must be a non-empty 1-D array, got shape {t.shape}")
    if not np.all(np.isfinite(t)):      # a point at a NaN time is in no time span: it would go unchecked
        raise CompareError(f"result time has a NaN/Inf value (row {int(np.argmin(np.isfinite(t)))})")
    ref_t = np.asarray(ref_time, dtype=float)
    pairs = _pairs(signals, values, ref_values)
    ref_scale = ref_scale or {}
    out = []
    for res_name, ref_name in pairs:
        y = np.asarray(values[res_name], dtype=float)
        if y.shape != t.shape:
            raise CompareError(f"result signal '{res_name}' has {y.size} values for {t.size} time points")
        yr = np.asarray(ref_values[ref_name], dtype=float) * float(ref_scale.get(ref_name, 1.0))
        tube = reference_tube(ref_t, yr, rel_tol, abs_tol, time_tol)
        out.append(_compare_one(res_name, ref_name, t, y, tube, signal_unit(res_name, units),
                                None if rule == "tube" else (rel_tol, time_tol)))
    used = {r for _, r in pairs}
    unmatched = tuple(n for n in ref_values if n not in used and n != "time")
    return ComparisonReport(out, rel_tol, abs_tol, time_tol, result_source, reference_source, unmatched, rule)


# -- report files --------------------------------------------------------------------------

def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_.") or "signal"


def comparison_figure(s: SignalComparison):
    """The figure of ``compare_<signal>.png``: reference, shaded tube, result, failures marked, and below
    it the deviation from the reference with the tube's limits. Both y axes carry the signal's unit
    (:func:`~orchestrate.results.signal_plot.axis_label`: "no unit declared" when it has none).

    Parameters
    ----------
    s : one signal's comparison (its arrays, tube and unit).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    tube = s.tube
    fig = Figure(figsize=(8, 5.5), layout="constrained")
    ax, axd = fig.subplots(2, 1, sharex=True, height_ratios=(3, 2))
    if tube is not None and np.all(np.isfinite(tube.ref_values)):
        tr = tube.ref_time
        grid = np.unique(np.concatenate([np.linspace(tr[0], tr[-1], 2000), tr]))
        lo, hi = tube.bounds(grid)
        ref_g = np.interp(grid, tr, tube.ref_values)
        ax.fill_between(grid, lo, hi, color="C0", alpha=0.25, lw=0, label="tube")
        ax.plot(tr, tube.ref_values, color="C0", lw=1.2, label=f"reference {s.reference_name}")
        axd.fill_between(grid, lo - ref_g, hi - ref_g, color="C0", alpha=0.25, lw=0)
        dev = s.values - np.interp(s.time, tr, tube.ref_values)
        axd.plot(s.time, dev, color="C1", lw=1.0)
    ax.plot(s.time, s.values, color="C1", lw=1.0, ls="--", label=f"result {s.name}")
    if s.outside:
        m = s.outside_mask
        ax.plot(s.time[m], s.values[m], "x", color="C3", ms=5, label=f"outside ({s.outside})")
        if tube is not None:
            axd.plot(s.time[m], (s.values - np.interp(s.time, tube.ref_time, tube.ref_values))[m], "x", color="C3", ms=5)
    verdict = "PASS" if s.passed else "FAIL"
    deviation = "result − reference"
    units = {} if s.unit is None else {s.name: s.unit, deviation: s.unit}
    ax.set_title(f"{s.name}: {verdict} (tube ±{s.tube_width:.3g}, ±{s.tube_dt:.3g} s)")
    ax.set_ylabel(axis_label([s.name], units))
    ax.legend(loc="best", fontsize=8)
    ax.grid(True, alpha=0.3)
    axd.set_ylabel(axis_label([deviation], units))
    axd.set_xlabel("time [s]")
    axd.grid(True, alpha=0.3)
    return fig


def plot_comparison(report: ComparisonReport, out_dir: str | Path) -> dict[str, Path]:
    """One PNG per signal, ``compare_<signal>.png`` (:func:`comparison_figure`).

    Parameters
    ----------
    report : the comparison.
    out_dir : the folder the PNGs go to.

    Returns
    -------
    dict
        ``{signal name: PNG path}``.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    files: dict[str, Path] = {}
    for s in report.signals:
        fig = comparison_figure(s)
        path = out_dir / f"compare_{_slug(s.name)}.png"
        atomic_write_file(path, lambda tmp: fig.savefig(tmp, dpi=100))
        files[s.name] = path
    return files


def _markdown(report: ComparisonReport, plots: Mapping[str, Path]) -> str:
    lines = [
        "# Comparison against a reference result", "",
        *([f"- result: `{report.result_source}`"] if report.result_source else []),
        *([f"- reference: `{report.reference_source}`"] if report.reference_source else []),
        f"- tube: vertical half-width max(abs_tol={report.abs_tol:g}, rel_tol={report.rel_tol:g} × range of the "
        f"reference), horizontal half-width time_tol={report.time_tol:g} × time span",
        f"- verdict: **{'PASS' if report.passed else 'FAIL'}**", "",
        "| signal | reference | verdict | points checked | outside | max \\|dev\\| | tube ± | first failure [s] | note |",
        "|---|---|---|---:|---:|---:|---:|---:|---|",
    ]
    for s in report.signals:
        name = f"[{s.name}]({plots[s.name].name})" if s.name in plots else s.name
        first = "" if s.first_failure_time is None else f"{s.first_failure_time:.6g}"
        lines.append(f"| {name} | {s.reference_name} | {'PASS' if s.passed else 'FAIL'} | {s.checked} | {s.outside} "
                     f"| {s.max_abs_deviation:.3g} | {s.tube_width:.3g} | {first} | {s.reason} |")
    if report.unmatched_reference:
        lines += ["", "Reference signals not compared: " + ", ".join(f"`{n}`" for n in report.unmatched_reference[:50])
                  + (" …" if len(report.unmatched_reference) > 50 else "")]
    return "\n".join(lines) + "\n"


def write_report(report: ComparisonReport, out_dir: str | Path, plots: bool = True) -> dict[str, Path]:
    """Write ``compare.md``, ``compare.json`` and (unless ``plots=False``) ``compare_<signal>.png``."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    pngs = plot_comparison(report, out_dir) if plots else {}
    files = {"markdown": out_dir / "compare.md", "json": out_dir / "compare.json"}
    atomic_write_text(files["markdown"], _markdown(report, pngs))
    atomic_write_text(files["json"], json.dumps(report.to_dict(), indent=2) + "\n")
    return files | {f"png:{k}": v for k, v in pngs.items()}


# -- command line --------------------------------------------------------------------------

def parse_signals(text: str | None) -> list[str] | dict[str, str] | None:
    """The ``--signals`` argument of ``compare``: ``"a,b"`` -> ``["a", "b"]``, ``"a=x,b"`` -> ``{"a": "x", "b": "b"}``.

    Parameters
    ----------
    text : str or None
        Comma-separated names, each ``result name`` or ``result name=reference name``.

    Returns
    -------
    list of str, dict or None
        The names (a mapping if any item renames); None if ``text`` is None.

    Raises
    ------
    CompareError
        ``text`` holds no name.
    """
    if text is None:
        return None
    items = [s.strip() for s in text.split(",") if s.strip()]
    if not items:
        raise CompareError("--signals is empty")
    if any("=" in s for s in items):
        pairs = [s.split("=", 1) if "=" in s else (s, s) for s in items]
        return {a.strip(): b.strip() for a, b in pairs}
    return items


def load_result(path: Path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """(time, signals) of a RESULT file: the project's result.csv, a cross-check CSV or a .mat file.

    Parameters
    ----------
    path : Path
        The file (``.csv``: the project's ``result.csv`` or a cross-check CSV; else MAT v4).

    Returns
    -------
    tuple of (ndarray, dict)
        The time column and ``{name: column}`` of every other signal.

    Raises
    ------
    CompareError
        The file is missing, or is a CSV without a ``time`` column or rows.
    """
    if not path.is_file():
        raise CompareError(f"result file not found: {path}")
    if path.suffix.lower() == ".csv":
        try:
            res = SimulationResult.from_csv(path)
        except (ValueError, StopIteration, IndexError) as exc:
            msg = first_line(exc, "no header line")
            raise CompareError(f"{path}: not a result CSV: {msg}") from None
        if "time" not in res or len(res) == 0:
            raise CompareError(f"{path}: not a result CSV with a 'time' column and data rows")
        return res.time, {n: res[n] for n in res.names if n != "time"}
    ref = read_reference(path)
    return ref.time, ref.signals


def interface_mapping(toml_path: str, ref_names) -> tuple[dict[str, str], dict[str, float]]:
    """``{role: reference name}`` and ``{reference name: SI factor}`` from an interface TOML.

    Parameters
    ----------
    toml_path : str
        The interface TOML (``compare --interface``).
    ref_names : collection of str
        The reference's signal names; the interface's variables not among them are left out.

    Returns
    -------
    tuple of (dict, dict)
        ``{role: reference name}`` and ``{reference name: factor to SI}``.

    Raises
    ------
    CompareError
        None of the interface's variables is in the reference.
    """
    iface = load_interface(toml_path)
    mapping, scale = {}, {}
    for m in iface.outputs + iface.inputs:
        if m.name in ref_names:
            mapping[m.role] = m.name
            scale[m.name] = m.scale
    if not mapping:
        raise CompareError(f"{toml_path}: none of the interface's variables is in the reference")
    return mapping, scale
