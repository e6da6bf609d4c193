"""The summary of a run, accumulated chunk by chunk: the same numbers for a record in memory and
for one streamed to disk (memory independent of the stop time).

    acc = RunningSummary(names, setpoint=(0, 0, 0), decay_floor=1e-12)
    for chunk in chunks:            # rows of (time, x, y, theta, ...)
        acc.update(chunk)
    acc.summary("completed", meta)  # what summary.json holds

Every statistic is exact under chunking except the fitted decay rate, a least-squares slope whose
sums are merged by Chan, Golub & LeVeque's pairwise update (centred, so a 1e6 s horizon loses no
digits): it equals ``np.polyfit(t, log|e|, 1)`` to rounding (tested to 1e-10 relative).
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from orchestrate.controllers.dixon.bounds import Theorem1Bound, check_bound, input_norm, theorem1_bound
from orchestrate.controllers.dixon.gains import DixonGains, GainError

__all__ = ["RunningSummary", "limits_report", "exceeds", "Theorem1Tracker", "theorem1_for_meta", "theorem1_lines", "format_number", "THEOREM1_CONTROLLERS", "STATUS_WORDS", "status_word", "SETTLING_POSITION", "SETTLING_HEADING", "UNITS", "jsonable"]

#: Settling band of the summary: position error 1 cm, heading error 1 degree.
SETTLING_POSITION = 0.01
SETTLING_HEADING = math.radians(1.0)

#: The ``status`` a summary.json can hold.
STATUS_WORDS = ("completed", "failed", "interrupted", "terminated")

UNITS: dict[str, str] = {
    "time": "s", "x": "m", "y": "m", "theta": "rad", "v": "m/s", "omega": "rad/s",
    "w": "m", "z1": "rad", "z2": "m", "zd1": "rad", "zd2": "m", "delta_d": "1", "V": "1",
    "tau_R": "N.m", "tau_L": "N.m", "V_R": "V", "V_L": "V", "i_R": "A", "i_L": "A",
    "w_R": "rad/s", "w_L": "rad/s",
    "V_R_applied": "V", "V_L_applied": "V", "tau_f_R": "N.m", "tau_f_L": "N.m", "stuck_R": "1", "stuck_L": "1",
}

_PEAKS = ("v", "omega", "tau_R", "tau_L", "V_R", "V_L", "i_R", "i_L")


#: Controllers whose record Theorem 1 (28) and Remark 3 (40) speak of: the kinematic law (13)-(17)
#: (the Python block, its C kernel, the Modelica closed loop).
THEOREM1_CONTROLLERS = ("DixonRegulator", "CompiledDixonRegulator", "WMR.Control.DixonRegulator")


def theorem1_for_meta(meta: dict[str, Any], pose0: Sequence[float]) -> Theorem1Bound | None:
    """Theorem 1's constants for a record's ``meta`` (its controller, gains and setpoint) and its first
    pose ``pose0`` (x, y, theta), or None when the record is not of the kinematic law (13)-(17) or its
    meta lacks the gains."""
    if meta.get("controller") not in THEOREM1_CONTROLLERS:
        return None
    g = meta.get("gains") or {}
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")          # a GainWarning was given when the run started
            gains = DixonGains(**{n: float(g[n]) for n in ("k", "alpha0", "alpha1", "delta_min", "phase0")})
        pose = [float(v) for v in pose0]
        setpoint = [float(v) for v in meta.get("setpoint", (0.0, 0.0, 0.0))]
    except (KeyError, TypeError, ValueError, GainError):
        return None
    if len(pose) != 3 or len(setpoint) != 3 or not all(map(math.isfinite, pose + setpoint)):
        return None
    return theorem1_bound(pose, setpoint, gains)


class Theorem1Tracker:
    """Whether a record stayed inside Theorem 1's bound (28) on the pose errors and Remark 3's bound
    (40) on ``‖u‖`` (``u`` of (9) from v, ω and the pose), chunk by chunk.

    Parameters
    ----------
    bound : the constants (:func:`~orchestrate.controllers.dixon.bounds.theorem1_bound`).
    names : column names of the record (``time``, ``x``, ``y``, ``theta``; ``v``, ``omega`` for (40)).
    setpoint : (x, y, theta) [m, m, rad].
    t0 : the time the bound starts from (the run's start) [s].
    """

    def __init__(self, bound: Theorem1Bound, names: Sequence[str], setpoint: Sequence[float], t0: float):
        self.bound = bound
        self._col = {n: i for i, n in enumerate(names)}
        self.setpoint = np.asarray(setpoint, dtype=float)
        self.t0 = float(t0)
        self._checks: dict[str, list] = {"error": [], "input": []}

    def update(self, rows: np.ndarray) -> None:
        """Check a chunk of rows (next in time order) against both bounds."""
        c = self._col
        t = rows[:, 0]
        tau = t - self.t0
        ex, ey, et = (rows[:, c[k]] - self.setpoint[i] for i, k in enumerate(("x", "y", "theta")))
        worst = np.maximum(np.maximum(np.abs(ex), np.abs(ey)), np.abs(et))
        self._checks["error"].append(check_bound(t, worst, self.bound.error_bound(tau)))
        if "v" in c and "omega" in c:
            un = input_norm(rows[:, c["v"]], rows[:, c["omega"]], np.c_[ex, ey, et], rows[:, c["theta"]])
            self._checks["input"].append(check_bound(t, un, self.bound.input_bound(tau)))

    def report(self, fitted_rate: float) -> dict[str, Any]:
        """What ``summary.json`` holds under ``theorem1``: the constants, whether each bound held at
        every row and where it first did not, and the fitted decay rate beside ``alpha1``."""
        b = self.bound
        out: dict[str, Any] = {"psi0": b.psi0, "V0": 0.5 * b.psi0 * b.psi0, "beta0": b.beta0, "beta1": b.beta1,
                               "floor": b.floor, "alpha1": b.gains.alpha1, "fitted_decay_rate": fitted_rate,
                               "fitted_over_alpha1": fitted_rate / b.gains.alpha1}
        for name, checks in self._checks.items():
            if not checks:
                continue
            bad = [ch.first_violation for ch in checks if ch.first_violation is not None]
            out[f"{name}_bound"] = {"held": not bad, "rows": sum(ch.rows for ch in checks),
                                    "first_violation_time": bad[0] if bad else None,
                                    "max_ratio": max(ch.max_ratio for ch in checks)}
        return out


def theorem1_lines(summary: dict) -> list[str]:
    """Lines on Theorem 1 for a run's summary (its ``theorem1`` section): the constants of (28), the
    fitted rate beside ``alpha1`` and whether (28) and (40) held at every row. Empty without it."""
    th = summary.get("theorem1")
    if not th:
        return []
    lines = [f"Theorem 1 (28): β0 = {th['beta0']:.3g}, β1 = α1 = {th['beta1']:g} 1/s, ‖Ψ(0)‖ = {th['psi0']:.3g}",
             f"fitted decay rate {format_number(th.get('fitted_decay_rate'))} 1/s = {format_number(th.get('fitted_over_alpha1'))} × α1"]
    for key, what in (("error_bound", "bound (28) on the pose error"), ("input_bound", "bound (40) on ‖u‖")):
        b = th.get(key)
        if b:
            lines.append(f"{what}: " + ("held at every row" if b["held"] else
                                         f"NOT held from t = {format_number(b['first_violation_time'])} s "
                                         f"(max ratio {format_number(b['max_ratio'])})"))
    return lines


def format_number(x) -> str:
    """``x`` to three significant digits, ``n/a`` for None or a non-finite number (the summary's lines)."""
    return "n/a" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.3g}"


def status_word(status: str) -> str:
    """The first word of a result's status line: ``completed``, ``failed``, ``interrupted`` or ``terminated``."""
    for w in STATUS_WORDS:
        if status.startswith(w):
            return w
    return "failed"


class RunningSummary:
    """Final errors (7), settling time to 1 cm and 1 deg, peaks, fitted decay rate, over chunks of rows.

    Parameters
    ----------
    names : sequence of str
        Column names (``names[0] == "time"``; ``x``, ``y``, ``theta`` for the pose errors (7)).
    setpoint : (x, y, theta)
        The setpoint the errors are taken against (m, m, rad).
    decay_floor : float
        Samples of the worst pose error at or below it are left out of the decay-rate fit (the
        ``delta_min`` floor of the oscillator stops the exponential decay of Theorem 1 there).
    """

    def __init__(self, names: Sequence[str], setpoint: Sequence[float] = (0.0, 0.0, 0.0), decay_floor: float = 1e-12):
        self.names = tuple(names)
        self._col = {n: i for i, n in enumerate(self.names)}
        self.setpoint = np.asarray(setpoint, dtype=float)
        self.floor = float(decay_floor)
        self.rows = 0
        self.last: np.ndarray | None = None
        self._peaks = {n: 0.0 for n in _PEAKS if n in self._col}
        self._t0: float | None = None
        self._settle: float | None = None   # time of the first row after the last row outside the band
        self._pending = False               # the last row seen was outside the band
        # least squares of log(worst error) on t: count, means, centred sums (Chan et al.)
        self._n, self._mt, self._ml, self._stt, self._stl = 0, 0.0, 0.0, 0.0, 0.0
        self.meta: dict[str, Any] | None = None         # set by for_meta: Theorem 1 is checked from its first row
        self._t1: Theorem1Tracker | None = None

    @classmethod
    def for_meta(cls, names: Sequence[str], meta: dict[str, Any]) -> "RunningSummary":
        """The summary of a record with columns ``names`` and ``meta``: its ``setpoint`` and, as the
        decay-fit floor, 10 x its ``delta_min`` (the oscillator's floor; 1e-12 without one)."""
        acc = cls(names, meta.get("setpoint", (0.0, 0.0, 0.0)), 10 * float(meta.get("delta_min", 0.0)) or 1e-12)
        acc.meta = meta
        return acc

    def update(self, rows: np.ndarray) -> None:
        """Add a chunk of rows (the next rows of the record, in time order)."""
        if len(rows) == 0:
            return
        rows = np.asarray(rows, dtype=float)
        self.rows += len(rows)
        self.last = rows[-1].copy()
        t = rows[:, 0]
        if self._t0 is None:
            self._t0 = float(t[0])
        for n in self._peaks:
            self._peaks[n] = max(self._peaks[n], float(np.max(np.abs(rows[:, self._col[n]]))))
        if not all(k in self._col for k in ("x", "y", "theta")):
            return
        ex, ey, et = (rows[:, self._col[k]] - self.setpoint[i] for i, k in enumerate(("x", "y", "theta")))
        inside = (np.abs(np.hypot(ex, ey)) <= SETTLING_POSITION) & (np.abs(et) <= SETTLING_HEADING)
        outside = np.flatnonzero(~inside)
        if len(outside) == 0:
            if self._pending or self._settle is None:
                self._settle = float(t[0]) if self._pending else self._t0
            self._pending = False
        elif outside[-1] + 1 < len(t):
            self._settle, self._pending = float(t[outside[-1] + 1]), False
        else:
            self._settle, self._pending = None, True
        if self.meta is not None and self._t1 is None and self.rows == len(rows):     # the first chunk
            bound = theorem1_for_meta(self.meta, [rows[0, self._col[k]] for k in ("x", "y", "theta")])
            if bound is not None:
                self._t1 = Theorem1Tracker(bound, self.names, self.setpoint, self._t0)
        if self._t1 is not None:
            self._t1.update(rows)
        worst = np.maximum(np.maximum(np.abs(ex), np.abs(ey)), np.abs(et))
        keep = np.isfinite(worst) & (worst > self.floor)
        if keep.any():
            self._merge(t[keep], np.log(worst[keep]))

    def _merge(self, t: np.ndarray, lg: np.ndarray) -> None:
        nb = len(t)
        mt, ml = float(np.mean(t)), float(np.mean(lg))
        dt = t - mt
        stt, stl = float(dt @ dt), float(dt @ (lg - ml))
        na, n = self._n, self._n + nb
        d_t, d_l = mt - self._mt, ml - self._ml
        self._stt += stt + d_t * d_t * na * nb / n
        self._stl += stl + d_t * d_l * na * nb / n
        self._mt += d_t * nb / n
        self._ml += d_l * nb / n
        self._n = n

    def fitted_rate(self) -> float:
        """Least-squares decay rate β1 (1/s) of ``worst error ≈ β0·exp(-β1 t)`` over the samples above the floor."""
        if self._n < 2 or self._stt == 0.0:
            return float("nan")
        return float(-self._stl / self._stt)

    def settling_time(self) -> float | None:
        """First time after which the pose stays within 1 cm and 1 deg to the end (s); None if it ends outside."""
        return None if self._pending else self._settle

    def summary(self, status: str, meta: dict[str, Any]) -> dict[str, Any]:
        """What ``summary.json`` holds: ``status`` (one of :data:`STATUS_WORDS`), ``status_detail``
        (the one-line reason), ``rows`` and, for a non-empty record, the statistics and ``meta``."""
        out: dict[str, Any] = {"status": status_word(status), "status_detail": status, "rows": self.rows}
        if self.rows == 0 or self.last is None:
            return out | {"meta": meta}
        last = self.last
        if all(k in self._col for k in ("x", "y", "theta")):
            ex, ey, et = (float(last[self._col[k]] - self.setpoint[i]) for i, k in enumerate(("x", "y", "theta")))
            out |= {"final_time": float(last[0]),
                    "final_error": {"x_err": ex, "y_err": ey, "theta_err": et, "position_err": float(np.hypot(ex, ey))},
                    "settling_time_1cm_1deg": self.settling_time()}
        else:
            out["final_time"] = float(last[0])
        out |= {"peak_abs_v": self._peaks.get("v"), "peak_abs_omega": self._peaks.get("omega"),
                **{f"peak_abs_{n}": p for n, p in self._peaks.items() if n not in ("v", "omega")},
                "fitted_decay_rate": self.fitted_rate(),
                **({"theorem1": self._t1.report(self.fitted_rate())} if self._t1 is not None else {}),
                **({"limits": limits_report(meta["limits"], self._peaks.get("v"), self._peaks.get("omega"))}
                   if meta.get("limits") else {}),
                "units": {n: UNITS.get(n, "") for n in self.names},
                "meta": meta}
        return out


def limits_report(limits: dict[str, Any], peak_v: float | None, peak_omega: float | None) -> dict[str, Any]:
    """The peak commands set against the robot's limits: what ``summary.json``'s ``limits`` holds.

    Parameters
    ----------
    limits : dict
        ``v_max`` [m/s] and ``omega_max`` [rad/s] (a run's ``meta["limits"]``).
    peak_v, peak_omega : float or None
        The run's peak ``|v|`` and ``|omega|`` (None: the record has no such column).

    Returns
    -------
    dict
        ``v_max, omega_max, peak_v, peak_omega`` and ``exceeded``: True when a peak is above its limit
        (or is not finite: a diverged run exceeds every limit).
    """
    v_max, omega_max = float(limits["v_max"]), float(limits["omega_max"])
    return {"v_max": v_max, "omega_max": omega_max, "peak_v": peak_v, "peak_omega": peak_omega,
            "exceeded": exceeds(peak_v, v_max) or exceeds(peak_omega, omega_max)}


def exceeds(peak: float | None, limit: float) -> bool:
    """A peak command above its limit, or not finite (a diverged run exceeds every limit); None (no such
    column) exceeds nothing. The one comparison behind ``summary.json``'s ``limits.exceeded`` and the
    run's warning.

    Parameters
    ----------
    peak : float or None
        The run's peak ``|v|`` [m/s] or ``|omega|`` [rad/s].
    limit : float
        Its limit ``v_max`` or ``omega_max``.

    Returns
    -------
    bool
    """
    return peak is not None and not (math.isfinite(peak) and peak <= limit)


def jsonable(obj: Any) -> Any:
    """A JSON-ready copy of ``obj``: numpy scalars and arrays to Python, non-finite floats to ``None``,
    paths to strings (what summary.json and a sweep's records hold)."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, (np.floating, float)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, Path):
        return str(obj)
    return obj
