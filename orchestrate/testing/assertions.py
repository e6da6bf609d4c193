"""The assertions of :mod:`orchestrate.testing`: a tube around a reference, convergence to the
setpoint, an exponential decay (the paper's Theorem 1: ``V(t) = V(0) exp(-2 k t)``, eq. (33))."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from orchestrate.errors import WmrCosimError
from orchestrate.results.compare import _load_result, compare_signals
from orchestrate.results.result import SimulationResult

__all__ = ["CheckFailed", "NotASignalSource", "as_signals", "assert_in_tube", "assert_converges",
           "assert_exponential"]


class CheckFailed(WmrCosimError, AssertionError):
    """A helper's check failed; pytest reports it as a test failure with this message."""


class NotASignalSource(WmrCosimError, TypeError):
    """The object given as a result or reference is none of the kinds the helpers read."""

Signals = tuple[np.ndarray, dict[str, np.ndarray]]


def as_signals(obj, what: str = "result") -> Signals:
    """``(time, {name: values})`` of a :class:`SimulationResult`, a CSV/MAT path, a mapping with a
    ``"time"`` entry, or a pair ``(time, {name: values})``."""
    __tracebackhide__ = True
    if isinstance(obj, SimulationResult):
        return obj.time, {n: obj[n] for n in obj.names if n != "time"}
    if isinstance(obj, (str, Path)):
        return _load_result(Path(obj))
    if isinstance(obj, Mapping):
        if "time" not in obj:
            raise CheckFailed(f"the {what} mapping has no 'time' entry (has: {', '.join(map(str, obj))})")
        return np.asarray(obj["time"], float), {str(k): np.asarray(v, float) for k, v in obj.items() if k != "time"}
    if isinstance(obj, tuple) and len(obj) == 2 and isinstance(obj[1], Mapping):
        return np.asarray(obj[0], float), {str(k): np.asarray(v, float) for k, v in obj[1].items()}
    raise NotASignalSource(f"cannot read the {what} from a {type(obj).__name__}: give a SimulationResult, a .csv/.mat "
                         f"path, a mapping with 'time', or (time, {{name: values}})")


def assert_in_tube(result, reference, signals: Sequence[str] | Mapping[str, str] | None = None,
                   rel_tol: float = 1e-3, abs_tol: float = 1e-9, time_tol: float = 0.0) -> None:
    """Every signal of ``result`` stays inside the tube around ``reference``.

    The tube of :func:`orchestrate.results.compare.compare_signals`: vertical half-width
    ``max(abs_tol, rel_tol * range(reference signal))``, horizontal ``time_tol * span``.
    ``signals``: names in both (default every shared one) or ``{result name: reference name}``.
    """
    __tracebackhide__ = True
    t, values = as_signals(result, "result")
    rt, ref = as_signals(reference, "reference")
    report = compare_signals(t, values, rt, ref, signals, rel_tol=rel_tol, abs_tol=abs_tol, time_tol=time_tol)
    bad = report.failed
    if not bad:
        return
    lines = [f"{len(bad)} of {len(report.signals)} signal(s) leave the tube "
             f"(rel_tol={rel_tol:g}, abs_tol={abs_tol:g}, time_tol={time_tol:g}):"]
    for s in bad:
        if s.outside:
            i = int(np.argmax(s.outside_mask))
            y_ref = float(np.interp(s.time[i], s.tube.ref_time, s.tube.ref_values))
            lines.append(f"  {s.name!r}: {s.outside} of {s.checked} points outside, first at t={s.time[i]:.6g} s: "
                         f"result {s.values[i]:.10g}, reference {y_ref:.10g} (tube ±{s.tube_width:.3g}); "
                         f"largest excess {s.max_excess:.3g} beyond the tube, max |Δ| = {s.max_abs_deviation:.3g}")
        else:
            lines.append(f"  {s.name!r}: {s.reason}")
    raise CheckFailed("\n".join(lines))


def assert_converges(result, position_tol: float = 0.01, heading_tol: float = math.radians(1.0),
                     setpoint: Sequence[float] | None = None) -> None:
    """At the last row the robot is within ``position_tol`` (m) and ``heading_tol`` (rad) of the
    setpoint (the result's ``meta["setpoint"]``, or ``setpoint``), the errors of eq. (7)."""
    __tracebackhide__ = True
    t, values = as_signals(result, "result")
    missing = [n for n in ("x", "y", "theta") if n not in values]
    if missing:
        raise CheckFailed(f"the result has no {', '.join(missing)} column(s) (has: {', '.join(values)})")
    if len(t) == 0:
        raise CheckFailed("the result has no rows")
    if setpoint is None:
        setpoint = result.setpoint if isinstance(result, SimulationResult) else (0.0, 0.0, 0.0)
    xd, yd, thd = (float(v) for v in setpoint)
    ex, ey, et = values["x"][-1] - xd, values["y"][-1] - yd, values["theta"][-1] - thd
    pos = math.hypot(ex, ey)
    problems = []
    if not pos <= position_tol:
        problems.append(f"position error {pos:.4g} m > position_tol {position_tol:g} m "
                        f"(x~ = {ex:.4g}, y~ = {ey:.4g})")
    if not abs(et) <= heading_tol:
        problems.append(f"heading error {et:.4g} rad ({math.degrees(et):.3g}°) > heading_tol {heading_tol:g} rad")
    if problems:
        status = getattr(result, "status", "completed")
        raise CheckFailed(f"the robot does not reach the setpoint ({xd:g}, {yd:g}, {thd:g}) by t={t[-1]:.6g} s"
                             f"{'' if status == 'completed' else f' (run {status})'}: " + "; ".join(problems))


def assert_exponential(result, signal: str, rate: float, rel_tol: float = 1e-3, floor: float = 1e-9) -> None:
    """``signal(t) = signal(0) exp(-rate t)`` to ``rel_tol`` at every row.

    The relative deviation ``|s(t) / (s(0) e^(-rate t)) - 1|`` is checked while the envelope is
    above ``floor * |s(0)|`` (below it rounding dominates). For the paper's Lyapunov function in
    continuous mode, ``assert_exponential(res, "V", rate=2*k, rel_tol=1e-6)`` is eq. (33).
    """
    __tracebackhide__ = True
    t, values = as_signals(result, "result")
    if signal not in values:
        raise CheckFailed(f"the result has no signal {signal!r} (has: {', '.join(values)})")
    s = values[signal]
    if len(s) == 0 or not math.isfinite(s[0]) or s[0] == 0:
        raise CheckFailed(f"{signal!r} starts at {s[0] if len(s) else 'nothing'}: no exponential to compare with")
    env = s[0] * np.exp(-rate * (t - t[0]))
    use = np.abs(env) > floor * abs(s[0])
    with np.errstate(divide="ignore", invalid="ignore"):
        dev = np.where(use, np.abs(s / env - 1.0), 0.0)
    dev = np.where(np.isfinite(dev), dev, np.inf)
    if np.all(dev <= rel_tol):
        return
    bad = dev > rel_tol
    i, j = int(np.argmax(bad)), int(np.argmax(dev))
    pos = use & (s * np.sign(s[0]) > 0)
    fit = -np.polyfit(t[pos], np.log(np.abs(s[pos])), 1)[0] if pos.sum() > 1 else math.nan
    raise CheckFailed(
        f"{signal!r} is not {s[0]:.6g}·exp(-{rate:g} t) within rel_tol {rel_tol:g}: {int(bad.sum())} of "
        f"{int(use.sum())} points off, first at t={t[i]:.6g} s ({signal} = {s[i]:.6g}, the exponential gives "
        f"{env[i]:.6g}, relative deviation {dev[i]:.3g}); worst at t={t[j]:.6g} s ({dev[j]:.3g}); "
        f"fitted rate {fit:.4g}")
