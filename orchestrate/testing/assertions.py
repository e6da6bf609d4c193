"""The assertions of :mod:`orchestrate.testing`: a tube around a reference, convergence to the
setpoint, an exponential decay (the paper's Theorem 1: ``V(t) = V(0) exp(-2 k t)``, eq. (33)).

None of them passes vacuously. Each reads the result's time and fails (:class:`CheckFailed`) when a
time is not finite, when time does not strictly increase, when a signal has another length than
time, or when it could check fewer points than its stated minimum (``min_points``). An argument
that makes the check meaningless -- a tolerance, rate or floor that is not a finite number in its
range, a setpoint nobody gave -- is :class:`BadCheckArgument`: the test is written wrong, which is
not the same as the plant failing the check.
"""

from __future__ import annotations

import json
import math
import numbers
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from orchestrate.checks import is_number
from orchestrate.errors import WmrCosimError, first_line
from orchestrate.results.compare import RULES, compare_signals
from orchestrate.results.reference_io import read_reference
from orchestrate.results.result import SimulationResult

__all__ = ["CheckFailed", "NotASignalSource", "BadCheckArgument", "as_signals", "assert_in_tube",
           "assert_converges", "assert_exponential"]


class CheckFailed(WmrCosimError, AssertionError):
    """A helper's check failed; pytest reports it as a test failure with this message."""


class NotASignalSource(WmrCosimError, TypeError):
    """The object given as a result or reference is none of the kinds the helpers read."""


class BadCheckArgument(WmrCosimError, ValueError):
    """An argument of a helper is unusable (not a finite number in its range, a file that cannot be
    read, a setpoint nobody gave): a ``ValueError``, so a mistake in the test is told apart from a
    plant that fails the check (:class:`CheckFailed`, an ``AssertionError``)."""


Signals = tuple[np.ndarray, dict[str, np.ndarray]]


# -- reading --------------------------------------------------------------------------------

def _read_file(path: Path, what: str) -> tuple[np.ndarray, dict[str, np.ndarray], dict[str, Any] | None]:
    """Time, signals and (when a ``summary.json`` beside the file describes it) that summary."""
    __tracebackhide__ = True
    if not path.is_file():
        raise BadCheckArgument(f"the {what} file {path} does not exist or is not a regular file")
    try:
        if path.suffix.lower() == ".csv":
            res = SimulationResult.from_csv(path)
            if "time" not in res:
                raise BadCheckArgument(f"the {what} file {path} has no 'time' column (has: {', '.join(res.names)})")
            t, values = res.time, {n: res[n] for n in res.names if n != "time"}
        else:
            ref = read_reference(path)
            t, values = ref.time, dict(ref.signals)
    except BadCheckArgument:
        raise
    except (WmrCosimError, ValueError, OSError, StopIteration, IndexError, UnicodeDecodeError) as exc:
        raise BadCheckArgument(f"cannot read the {what} file {path}: {first_line(exc, type(exc).__name__)}") from None
    return np.asarray(t, float), values, _summary_of(path, len(t))


def _summary_of(path: Path, rows: int) -> dict[str, Any] | None:
    """``{"meta", "status"}`` of the ``summary.json`` beside ``path`` if it is the summary of that very
    file (it lists the file among its ``files`` and counts the same number of ``rows``), else ``None``."""
    try:
        summary = json.loads((path.parent / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(summary, dict) or path.name not in (summary.get("files") or ()):
        return None
    if summary.get("rows") != rows or not isinstance(summary.get("meta"), dict):
        return None
    return {"meta": summary["meta"], "status": summary.get("status_detail") or summary.get("status", "completed")}


def _as_arrays(time, items, what: str) -> Signals:
    __tracebackhide__ = True
    try:
        t = np.asarray(time, float)
        values = {str(k): np.asarray(v, float) for k, v in items}
    except (TypeError, ValueError) as exc:
        raise NotASignalSource(f"the {what} holds something that is not an array of numbers: {first_line(exc)}") from None
    return t, values


def _read(obj, what: str) -> tuple[np.ndarray, dict[str, np.ndarray], dict[str, Any] | None]:
    """``(time, signals, record)``: ``record`` is what the object tells of the run that made it
    (``{"meta": ..., "status": ...}`` of a :class:`SimulationResult` or of the ``summary.json`` of a
    run's file), ``None`` for a mapping or a pair."""
    __tracebackhide__ = True
    if isinstance(obj, SimulationResult):
        return obj.time, {n: obj[n] for n in obj.names if n != "time"}, {"meta": obj.meta, "status": obj.status}
    if isinstance(obj, (str, Path)):
        return _read_file(Path(obj), what)
    if isinstance(obj, Mapping):
        if "time" not in obj:
            raise CheckFailed(f"the {what} mapping has no 'time' entry (has: {', '.join(map(str, obj))})")
        return (*_as_arrays(obj["time"], [(k, v) for k, v in obj.items() if k != "time"], what), None)
    if isinstance(obj, tuple) and len(obj) == 2 and isinstance(obj[1], Mapping):
        return (*_as_arrays(obj[0], obj[1].items(), what), None)
    raise NotASignalSource(f"cannot read the {what} from a {type(obj).__name__}: give a SimulationResult, a .csv/.mat "
                           f"path, a mapping with 'time', or (time, {{name: values}})")


def as_signals(obj, what: str = "result") -> Signals:
    """``(time, {name: values})`` of a :class:`SimulationResult`, a CSV/MAT path, a mapping with a
    ``"time"`` entry, or a pair ``(time, {name: values})``.

    Parameters
    ----------
    obj : SimulationResult, str, Path, Mapping or tuple
        What to read.
    what : str
        ``"result"`` or ``"reference"``: the word the error messages use.

    Returns
    -------
    tuple
        The time array (s) and the signals by name, as float arrays (not checked).
    """
    __tracebackhide__ = True
    t, values, _ = _read(obj, what)
    return t, values


# -- checks shared by the helpers -----------------------------------------------------------

def _number(name: str, value, low: float = -math.inf, high: float = math.inf, *, high_open: bool = False) -> float:
    """``value`` as a float, if it is a finite real number in ``[low, high]`` (``[low, high)``)."""
    __tracebackhide__ = True
    ok = is_number(value)
    x = float(value) if ok else math.nan
    if not (ok and math.isfinite(x) and low <= x and (x < high if high_open else x <= high)):
        span = "" if (low, high) == (-math.inf, math.inf) else \
            f" >= {low:g}" if high == math.inf else f" in [{low:g}, {high:g}{')' if high_open else ']'}"
        raise BadCheckArgument(f"{name} must be a finite number{span}, got {value!r}")
    return x


def _count(name: str, value, low: int) -> int:
    __tracebackhide__ = True
    if not isinstance(value, numbers.Integral) or isinstance(value, bool) or value < low:
        raise BadCheckArgument(f"{name} must be an integer >= {low}, got {value!r}")
    return int(value)


def _check_time(t: np.ndarray, values: Mapping[str, np.ndarray], names: Sequence[str], what: str,
                helper: str, min_points: int) -> None:
    """Time is 1-D, finite and strictly increasing, has at least ``min_points`` rows, and each of
    ``names`` has one value per time."""
    __tracebackhide__ = True
    if t.ndim != 1:
        raise CheckFailed(f"the {what}'s time is not one-dimensional (shape {t.shape})")
    for n in names:
        if values[n].shape != t.shape:
            raise CheckFailed(f"the {what}'s {n!r} has {values[n].size} values for {t.size} times "
                              f"(shape {values[n].shape} against {t.shape})")
    if t.size < min_points:
        raise CheckFailed(f"{helper} needs at least {min_points} rows of the {what}, it has {t.size}")
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise CheckFailed(f"the {what}'s time is not finite at {bad.size} row(s), first at row {bad[0]} "
                          f"(t = {t[bad[0]]})")
    steps = np.flatnonzero(np.diff(t) <= 0)
    if steps.size:
        i = int(steps[0])
        raise CheckFailed(f"the {what}'s time does not increase: row {i + 1} has t = {t[i + 1]:.10g} s after "
                          f"t = {t[i]:.10g} s at row {i} ({steps.size} such step(s))")


# -- the assertions -------------------------------------------------------------------------

def assert_in_tube(result, reference, signals: Sequence[str] | Mapping[str, str] | None = None,
                   rel_tol: float = 1e-3, abs_tol: float = 1e-9, time_tol: float = 0.0, *,
                   min_points: int = 2, allow_outside_span: bool = False, rule: str = "tube") -> None:
    """Every signal of ``result`` stays inside the tube around ``reference``.

    The tube of :func:`orchestrate.results.compare.compare_signals`: vertical half-width
    ``max(abs_tol, rel_tol * range(reference signal))``, horizontal ``time_tol * span``. Every row of
    the result is checked: its time must be finite and strictly increasing and lie inside the
    reference's time span, and the result must cover that span (not end or start more than
    ``time_tol * span`` inside it); a NaN or infinite value is outside the tube.

    Parameters
    ----------
    result, reference : SimulationResult, str, Path, Mapping or tuple
        A :class:`SimulationResult`, a ``.csv``/``.mat`` path, a mapping with ``"time"`` or
        ``(time, {name: values})``. The reference's time may repeat at events (non-decreasing).
    signals : sequence of str or mapping, optional
        Names in both (default every shared one) or ``{result name: reference name}``.
    rel_tol, abs_tol, time_tol : float
        The tube's half-widths, finite and >= 0.
    min_points : int
        The fewest result points each signal must be checked at (default 2, at least 1).
    allow_outside_span : bool
        Leave rows of the result outside the reference's time span unchecked instead of failing.
    rule : {"tube", "fmpy"}
        The tube (default) or fmpy's ``validate_signal`` band with ``dy = rel_tol`` and
        ``dx = round(2 time_tol 1000)`` samples (:mod:`orchestrate.results.compare`; fmpy's own
        defaults are ``rel_tol=0.1, time_tol=0.01``).

    Raises
    ------
    CheckFailed
        A signal leaves the tube, fewer than ``min_points`` points were checked, the result does not
        cover the reference's span or has rows outside it, or its time is not finite and increasing.
    BadCheckArgument
        A tolerance, ``min_points`` or ``rule`` out of its range.
    """
    __tracebackhide__ = True
    if rule not in RULES:
        raise BadCheckArgument(f"rule must be one of {', '.join(RULES)}, got {rule!r}")
    rel_tol, abs_tol, time_tol = (_number(n, v, 0.0) for n, v in
                                  (("rel_tol", rel_tol), ("abs_tol", abs_tol), ("time_tol", time_tol)))
    min_points = _count("min_points", min_points, 1)
    t, values, _ = _read(result, "result")
    rt, ref, _ = _read(reference, "reference")
    _check_time(t, values, list(values), "result", "assert_in_tube", min_points)
    if rt.ndim != 1 or rt.size < 2 or not np.all(np.isfinite(rt)):
        raise BadCheckArgument(f"the reference's time must be finite with at least 2 rows, it has {rt.size} "
                               f"({int(np.sum(~np.isfinite(rt)))} not finite)")
    eps = 1e-9 * max(1.0, abs(float(rt[-1])))
    outside = (t < rt[0] - eps) | (t > rt[-1] + eps)
    if outside.any() and not allow_outside_span:
        i = int(np.argmax(outside))
        raise CheckFailed(f"{int(outside.sum())} of {t.size} rows of the result lie outside the reference's time span "
                          f"[{rt[0]:.6g}, {rt[-1]:.6g}] s, first at row {i} (t={t[i]:.6g} s); they cannot be checked "
                          f"(allow_outside_span=True leaves them unchecked)")
    report = compare_signals(t, values, rt, ref, signals, rel_tol=rel_tol, abs_tol=abs_tol, time_tol=time_tol,
                             rule=rule)
    bad = [s for s in report.signals if not s.passed or s.checked < min_points]
    if not bad:
        return
    verdict = "leave the tube" if all(not s.passed for s in bad) else "fail the check"
    lines = [f"{len(bad)} of {len(report.signals)} signal(s) {verdict} "
             f"({'' if rule == 'tube' else 'fmpy rule, '}rel_tol={rel_tol:g}, abs_tol={abs_tol:g}, time_tol={time_tol:g}):"]
    for s in bad:
        if s.outside:
            i = int(np.argmax(s.outside_mask))
            y_ref = float(np.interp(s.time[i], s.tube.ref_time, s.tube.ref_values))
            lines.append(f"  {s.name!r}: {s.outside} of {s.checked} points outside, first at t={s.time[i]:.6g} s: "
                         f"result {s.values[i]:.10g}, reference {y_ref:.10g} (tube ±{s.tube_width:.3g}); "
                         f"largest excess {s.max_excess:.3g} beyond the tube, max |Δ| = {s.max_abs_deviation:.3g}")
        elif not s.passed:
            lines.append(f"  {s.name!r}: {s.reason}")
        else:
            lines.append(f"  {s.name!r}: only {s.checked} point(s) checked inside the reference's span, "
                         f"min_points is {min_points}")
    raise CheckFailed("\n".join(lines))


def _setpoint(setpoint, record: dict[str, Any] | None, source: str) -> tuple[float, float, float]:
    """The setpoint given, else the run's own (its ``meta["setpoint"]``); one is needed."""
    __tracebackhide__ = True
    if setpoint is None:
        meta = (record or {}).get("meta") or {}
        if "setpoint" not in meta:
            raise BadCheckArgument(f"the result ({source}) does not carry the run's setpoint: give it as "
                                   f"setpoint=(x_d, y_d, theta_d)")
        given, name = meta["setpoint"], "the result's meta['setpoint']"
    else:
        given, name = setpoint, "setpoint"
    try:
        xs = [] if isinstance(given, (str, bytes)) else [float(v) for v in given]
    except (TypeError, ValueError):
        xs = []
    if len(xs) != 3 or not all(map(math.isfinite, xs)):
        raise BadCheckArgument(f"{name} must be three finite numbers (x_d, y_d, theta_d), got {given!r}")
    return xs[0], xs[1], xs[2]


def _source(result) -> str:
    if isinstance(result, (str, Path)):
        return f"{result}, with no summary.json of that file beside it"
    if isinstance(result, SimulationResult):
        return "a SimulationResult whose meta has no 'setpoint', e.g. from SimulationResult.from_csv without meta"
    return f"a {type(result).__name__}"


def assert_converges(result, position_tol: float = 0.01, heading_tol: float = math.radians(1.0),
                     setpoint: Sequence[float] | None = None, *, min_points: int = 2) -> None:
    """At the last row the robot is within ``position_tol`` (m) and ``heading_tol`` (rad) of the
    setpoint: ``hypot(x~, y~) <= position_tol`` and ``|theta~| <= heading_tol``, the errors of eq. (7).

    Parameters
    ----------
    result : SimulationResult, str, Path, Mapping or tuple
        The run, with columns ``x``, ``y``, ``theta``; time finite and strictly increasing.
    position_tol, heading_tol : float
        Finite and >= 0 (m, rad).
    setpoint : (x_d, y_d, theta_d), optional
        The pose to reach. Default: the run's own, from a :class:`SimulationResult`'s
        ``meta["setpoint"]`` or, for a ``result.csv``/``result.mat`` path, from the ``summary.json``
        beside it (when it lists that file and counts its rows). Where nothing carries it, it must be
        given: the origin is never assumed.
    min_points : int
        The fewest rows the result must have (default 2: a run from its start to its end).

    Raises
    ------
    CheckFailed
        The final pose is not within the tolerances (a NaN is not), fewer than ``min_points`` rows,
        lengths that differ, time not finite and increasing, or no ``x``/``y``/``theta`` column.
    BadCheckArgument
        A tolerance out of its range, or no setpoint given or carried.
    """
    __tracebackhide__ = True
    position_tol = _number("position_tol", position_tol, 0.0)
    heading_tol = _number("heading_tol", heading_tol, 0.0)
    min_points = _count("min_points", min_points, 1)
    t, values, record = _read(result, "result")
    missing = [n for n in ("x", "y", "theta") if n not in values]
    if missing:
        raise CheckFailed(f"the result has no {', '.join(missing)} column(s) (has: {', '.join(values)})")
    _check_time(t, values, ("x", "y", "theta"), "result", "assert_converges", min_points)
    xd, yd, thd = _setpoint(setpoint, record, _source(result))
    ex, ey, et = (float(values[n][-1] - c) for n, c in (("x", xd), ("y", yd), ("theta", thd)))
    pos = math.hypot(ex, ey)
    problems = []
    if not pos <= position_tol:
        problems.append(f"position error {pos:.4g} m > position_tol {position_tol:g} m "
                        f"(x~ = {ex:.4g}, y~ = {ey:.4g})")
    if not abs(et) <= heading_tol:
        problems.append(f"heading error {et:.4g} rad ({math.degrees(et):.3g}°) > heading_tol {heading_tol:g} rad")
    if problems:
        status = (record or {}).get("status", "completed")
        raise CheckFailed(f"the robot does not reach the setpoint ({xd:g}, {yd:g}, {thd:g}) by t={t[-1]:.6g} s"
                          f"{'' if status == 'completed' else f' (run {status})'}: " + "; ".join(problems))


def assert_exponential(result, signal: str, rate: float, rel_tol: float = 1e-3, floor: float = 1e-9, *,
                       min_points: int = 3) -> None:
    """``signal(t) = signal(t0) exp(-rate (t - t0))`` to ``rel_tol`` at every row, ``t0`` the first row's time.

    The relative deviation ``|s(t) / (s(t0) e^(-rate (t - t0))) - 1|`` is checked while the envelope
    is above ``floor * |s(t0)|`` (below it rounding dominates); after that ``|s(t)|`` must stay at or
    below ``floor * |s(t0)| * (1 + rel_tol)`` (the signal does not grow back). For the paper's
    Lyapunov function in continuous mode, ``assert_exponential(res, "V", rate=2*k, rel_tol=1e-6)``
    is eq. (33).

    Parameters
    ----------
    result : SimulationResult, str, Path, Mapping or tuple
        The run; time finite and strictly increasing.
    signal : str
        The column to check; its first value must be finite and non-zero.
    rate : float
        The decay rate (1/s), finite (negative: growth).
    rel_tol : float
        Finite and >= 0.
    floor : float
        In ``[0, 1)``: the fraction of ``|s(t0)|`` below which the relative check stops.
    min_points : int
        The fewest rows the relative check must cover, the first row included (default 3: the
        anchor, and two more so that both the rate and the exponential shape are tested; at least 2).

    Raises
    ------
    CheckFailed
        A point off the exponential or above the floor after the envelope fell below it, fewer than
        ``min_points`` points above the floor, lengths that differ, time not finite and increasing.
    BadCheckArgument
        ``rate``, ``rel_tol``, ``floor`` or ``min_points`` out of its range.
    """
    __tracebackhide__ = True
    rate = _number("rate", rate)
    rel_tol = _number("rel_tol", rel_tol, 0.0)
    floor = _number("floor", floor, 0.0, 1.0, high_open=True)
    min_points = _count("min_points", min_points, 2)
    t, values, _ = _read(result, "result")
    if signal not in values:
        raise CheckFailed(f"the result has no signal {signal!r} (has: {', '.join(values)})")
    _check_time(t, values, (signal,), "result", "assert_exponential", min_points)
    s = values[signal]
    if not math.isfinite(s[0]) or s[0] == 0:
        raise CheckFailed(f"{signal!r} starts at {s[0]}: no exponential to compare with")
    with np.errstate(over="ignore", under="ignore"):
        env = s[0] * np.exp(-rate * (t - t[0]))
    law = f"{s[0]:.6g}·exp(-{rate:g} t)" if t[0] == 0 else f"{s[0]:.6g}·exp(-{rate:g} (t - {t[0]:g}))"
    use = np.abs(env) > floor * abs(s[0])
    if int(use.sum()) < min_points:
        raise CheckFailed(f"assert_exponential checked {int(use.sum())} of {t.size} points of {signal!r}, it needs "
                          f"at least {min_points}: {law} falls below "
                          f"floor·|{signal}(t0)| = {floor * abs(s[0]):.3g} after the first {int(use.sum())} row(s)")
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        dev = np.where(use, np.abs(s / env - 1.0), 0.0)
    dev = np.where(np.isfinite(dev), dev, np.inf)
    bound = floor * abs(s[0]) * (1.0 + rel_tol)
    with np.errstate(invalid="ignore"):
        risen = ~use & ~(np.abs(s) <= bound)
    if np.all(dev <= rel_tol) and not risen.any():
        return
    if np.all(dev <= rel_tol):
        k = int(np.argmax(risen))
        raise CheckFailed(
            f"{signal!r} does not stay below the floor: {int(risen.sum())} of {int((~use).sum())} points after "
            f"{law} fell below floor·|{signal}(t0)| exceed {bound:.6g}, first at "
            f"t={t[k]:.6g} s ({signal} = {s[k]:.6g})")
    bad = dev > rel_tol
    i, j = int(np.argmax(bad)), int(np.argmax(dev))
    pos = use & np.isfinite(s) & (s * np.sign(s[0]) > 0)
    fit = -np.polyfit(t[pos], np.log(np.abs(s[pos])), 1)[0] if pos.sum() > 1 else math.nan
    raise CheckFailed(
        f"{signal!r} is not {law} within rel_tol {rel_tol:g}: {int(bad.sum())} of "
        f"{int(use.sum())} points off, first at t={t[i]:.6g} s ({signal} = {s[i]:.6g}, the exponential gives "
        f"{env[i]:.6g}, relative deviation {dev[i]:.3g}); worst at t={t[j]:.6g} s ({dev[j]:.3g}); "
        f"fitted rate {fit:.4g}")
