"""Compare a simulation result against a reference result inside a tolerance tube.

    report = compare_signals(res.time, {"x": res["x"]}, ref.time, ref.signals)
    report.passed; write_report(report, "results/compare")   # compare.md, compare.json, PNGs

    wmr-cosim compare RESULT REFERENCE [--signals a,b | --signals x=chassis.x,...]
                      [--interface TOML] [--tol REL] [--abs-tol A] [--time-tol F] [--out DIR]

The tube (``rule="tube"``, the default) and fmpy's band (``rule="fmpy"``) are defined, with how they
differ, in :mod:`orchestrate.results.tube`; its names stay importable from here.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
from orchestrate.errors import first_line
from orchestrate.plant.interface import load_interface
from orchestrate.results.reference_io import read_reference
from orchestrate.results.result import SimulationResult
from orchestrate.results.signal_plot import axis_label, save_figure
from orchestrate.results.summary import jsonable
from orchestrate.results.tube import (DEFAULT_ABS_TOL, DEFAULT_REL_TOL, DEFAULT_TIME_TOL, FMPY_REL_TOL, FMPY_SAMPLES,
                                      FMPY_TIME_TOL, RULES, CompareError, FmpyBand, Tube, fmpy_band, reference_tube)
from orchestrate.textfile import atomic_write_text
from orchestrate.units import ROLE_UNIT

__all__ = [
    "CompareError",
    "Tube",
    "FmpyBand",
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
        tube, band_out = fmpy_band(t, y, tube, *fmpy)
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
    rel_tol, abs_tol, time_tol : tube half-widths (see :mod:`orchestrate.results.tube`).
    ref_scale : optional factor per *reference* name applied to its values first
        (unit conversion to the result's units, e.g. deg -> rad).
    result_source, reference_source : where the two came from (for the report).
    units : unit of each *result* signal for the plots' axes (e.g. an FMU's declared units); a role
        not in it has its SI unit (:data:`~orchestrate.units.ROLE_UNIT`), any other signal none
        (its axes say "no unit declared").
    rule : {"tube", "fmpy"}
        The project's tube (default) or fmpy's ``validate_signal`` band, with ``dy = rel_tol`` and
        ``dx = round(2 time_tol 1000)`` samples (:mod:`orchestrate.results.tube`; fmpy's own defaults are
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
        files[s.name] = save_figure(fig, path)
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
