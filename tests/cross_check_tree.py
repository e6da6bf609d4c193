"""A local FMI Cross-Check tree (issue 22) and the cross-check itself: which (FMU, interface type)
pairs fmpy's ``simulate_fmu`` reproduces inside the reference band, and which ``wmr-cosim simulate``
reproduces. Shared by ``benchmarks/bench_cross_check.py`` (the whole tree) and
``tests/cli/test_cross_check.py`` (a few pairs).

The tree has the FMI Cross-Check's layout, one folder per FMU::

    ROOT/FMI_<version>/<ModelExchange|CoSimulation>/<platform>/<tool>/<tool version>/<Model>/
        <Model>.fmu  <Model>_ref.csv  <Model>_ref.opt  [<Model>_in.csv]

``_ref.opt`` holds ``StartTime``, ``StopTime``, ``StepSize`` (the output interval) and ``RelTol``;
``_ref.csv`` the reference result (``time`` and the outputs it checks, an FMI 3 array as one column
per element ``name[i,j]``, 1-based, row-major); ``_in.csv`` the inputs in fmpy's format (a step is
two rows at one time, an array one column whose cells hold the elements separated by spaces).

The FMUs are ones this project did not write -- the hand-written C Model Exchange FMUs of
``tests/plant/fmus_c`` (:mod:`c_fmus`) and the pythonfmu/pythonfmu3 Co-Simulation robots
(:mod:`pythonfmu_robots`) -- and the project's own (``fmus/``, all four variants). The references
are independent of both importers where possible (:data:`REFERENCE_KINDS`): the analytic
solutions of the C files' headers, SciPy ``solve_ivp`` runs on equations written again in numpy
(:mod:`stiff_reference`, :mod:`reference_plants`, :mod:`friction_reference`), and, for the one FMU
without such a reference (the closed loop), fmpy's CVode at rtol 1e-12, which favours fmpy.

A pair is *reproduced* (:func:`validate`) when the run reaches the reference's last time and every
reference signal is in the result, finite, and inside ``fmpy.util.validate_signal``'s band (the
FMI Cross-Check's measure: the reference resampled to 1000 points, widened by 20 samples in time and
10 % of its range in value) at every point: no outlier. That is stricter than the cross-check's own
report, which counts "passed" below 10 % outliers and does not look at the end time or NaN.

    pairs = write_tree(root, cases(fmus_dir), scratch)
    for pair in pairs:
        a, b = run_fmpy(pair), run_wmr_cosim(pair, out_dir)
"""

from __future__ import annotations

import contextlib
import csv
import functools
import io
import math
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np

from c_fmus import build_c_fmu
from pythonfmu_robots import build_pythonfmu

__all__ = ["Options", "Case", "Pair", "Run", "Verdict", "REFERENCE_KINDS", "cases", "write_tree", "read_tree",
           "run_fmpy", "fmpy_process_wall", "run_wmr_cosim", "validate", "check", "without_event_rows", "read_reference", "step_table", "output_grid", "wmr_cosim_command"]

#: Reference kinds, as the table prints them.
REFERENCE_KINDS = {
    "analytic": "the closed-form solution in the C file's header",
    "radau": "SciPy solve_ivp Radau, rtol 1e-10, on the equations written again in numpy (stiff_reference.py)",
    "scipy": "SciPy solve_ivp (DOP853, rtol 1e-10, the friction modes as events) on the plant written again from the physics "
             "(reference_plants.py, friction_reference.py)",
    "fmpy-1e-12": "fmpy's CVode at rtol 1e-12 on the ME3 FMU (favours fmpy: the only reference from an importer under test)",
}

INTEGER_TYPES = {"Integer", "Boolean", "Enumeration", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32",
                 "Int64", "UInt64"}
PLATFORM = {"2.0": "linux64", "3.0": "x86_64-linux"}
#: The longest any one run may take [s] (a hung run is a failure, not a hung benchmark).
TIMEOUT = 300.0


@dataclass(frozen=True)
class Options:
    """The ``_ref.opt`` of a folder: start and stop time [s], output interval [s], relative tolerance."""

    start: float
    stop: float
    step: float
    rtol: float

    def text(self) -> str:
        return (f"StartTime,{self.start!r}\nStopTime,{self.stop!r}\nStepSize,{self.step!r}\n"
                f"RelTol,{self.rtol!r}\n")


#: An input table: rows ``(time, {name: value})``, a value a float or a tuple (an array's elements).
Table = list[tuple[float, dict[str, object]]]
#: A reference: ``(fmu, options, table) -> (times, {column: values})``.
ReferenceFn = Callable[[Path, Options, "Table | None"], tuple[np.ndarray, dict[str, np.ndarray]]]


@dataclass
class Case:
    """One folder of the tree: an FMU, how to make it, its options, inputs and reference.

    ``make(scratch)`` returns the FMU (built into ``scratch``, or an existing file); ``reference``
    computes the reference result; ``ref_kind`` is a key of :data:`REFERENCE_KINDS`; ``quick`` puts
    the pair into ``--quick`` runs; ``source`` is the FMU file ``make`` returns when it builds nothing."""

    model: str
    fmi_version: str
    fmi_type: str
    tool: str
    make: Callable[[Path], Path]
    options: Options
    table: Table | None
    reference: ReferenceFn
    ref_kind: str
    quick: bool = False
    source: Path | None = None

    @property
    def label(self) -> str:
        return f"{self.model} (FMI {self.fmi_version} {'ME' if self.fmi_type == 'ModelExchange' else 'CS'})"


@dataclass(frozen=True)
class Pair:
    """A folder of a written tree: the FMU, its interface type, its files and its reference kind."""

    label: str
    folder: Path
    fmu: Path
    fmi_type: str
    ref_kind: str

    @property
    def opt(self) -> Path:
        return self.folder / f"{self.fmu.stem}_ref.opt"

    @property
    def ref(self) -> Path:
        return self.folder / f"{self.fmu.stem}_ref.csv"

    @property
    def inputs(self) -> Path | None:
        p = self.folder / f"{self.fmu.stem}_in.csv"
        return p if p.is_file() else None


@dataclass
class Run:
    """One importer's run of a pair: its columns (``time`` first) or the error, and its wall time."""

    columns: dict[str, np.ndarray] | None
    error: str = ""
    wall: float = 0.0


@dataclass(frozen=True)
class Verdict:
    passed: bool
    why: str


# -- small pieces ---------------------------------------------------------------------------------------

def output_grid(o: Options) -> np.ndarray:
    """The output points of a run: ``start + k step`` up to the stop time, a last shorter step ending at it."""
    span = o.stop - o.start
    n = int(math.floor(span / o.step + 1e-9))
    t = o.start + np.arange(n + 1) * o.step
    return t if t[-1] >= o.stop - 1e-9 * span else np.append(t, o.stop)


def step_table(pieces: Sequence[tuple[float, dict[str, object]]], stop: float) -> Table:
    """A table of piecewise-constant inputs: each piece ``(from, values)`` holds until the next one's
    time, where the table has two rows (before and after the step), and the last until ``stop``."""
    rows: Table = []
    for k, (t0, values) in enumerate(pieces):
        t1 = pieces[k + 1][0] if k + 1 < len(pieces) else stop
        rows += [(t0, dict(values)), (t1, dict(values))]
    return rows


def _cell(value) -> str:
    if isinstance(value, (tuple, list, np.ndarray)):
        return " ".join(repr(float(v)) for v in value)
    return repr(float(value))


def _write_csv(path: Path, header: Sequence[str], rows: Sequence[Sequence[str]]) -> None:
    with open(path, "x", newline="") as f:        # a fresh tree: never over an existing file
        w = csv.writer(f, lineterminator="\n")
        w.writerow(header)
        w.writerows(rows)


def _piece_values(pieces, t: np.ndarray, name: str):
    """Per time, the value of ``name`` of the piece holding it (the later piece at a step)."""
    starts = np.array([p[0] for p in pieces])
    k = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(pieces) - 1)
    return np.array([pieces[i][1][name] for i in k], dtype=float)


def _pieces(table: Table) -> list[tuple[float, dict[str, object]]]:
    """The constant pieces of a :func:`step_table` (every other row)."""
    return [table[k] for k in range(0, len(table), 2)]


# -- analytic references (the C files' headers) ---------------------------------------------------------

def _ball(fmu: Path, o: Options, table) -> tuple[np.ndarray, dict]:
    """bouncing_ball.c: h0 = 1, g = 9.81, e = 0.8; impacts t_1 = sqrt(2 h0/g), t_{k+1} = t_k + 2 e^k v_1/g."""
    g, e, h0 = 9.81, 0.8, 1.0
    t = output_grid(o)
    t1 = math.sqrt(2 * h0 / g)
    h, v, n = np.empty(t.size), np.empty(t.size), np.zeros(t.size)
    for k, tt in enumerate(t):
        if tt < t1:
            h[k], v[k] = h0 - 0.5 * g * tt ** 2, -g * tt
            continue
        tk, vk, bounces = t1, e * g * t1, 1
        while tt >= tk + 2 * vk / g:
            tk, vk, bounces = tk + 2 * vk / g, vk * e, bounces + 1
        h[k], v[k], n[k] = vk * (tt - tk) - 0.5 * g * (tt - tk) ** 2, vk - g * (tt - tk), bounces
    cols = {"h": h, "v": v, "bounces": n, "falling": (v < 0).astype(float)}
    if fmu.stem.endswith("3"):
        cols["h_f32"] = h
    return t, cols


def _stair(fmu: Path, o: Options, table) -> tuple[np.ndarray, dict]:
    """stair.c: level = floor(t), y = level/2, s = (n (n - 1)/2 + n (t - n))/2, latched from s = 1 (t = 2.5)."""
    t = output_grid(o)
    n = np.floor(t + 1e-12)
    return t, {"s": 0.5 * (n * (n - 1) / 2 + n * (t - n)), "y": 0.5 * n, "level": n, "odd": n % 2,
               "latched": (t >= 2.5).astype(float)}


def _stair_stop(fmu: Path, o: Options, table) -> tuple[np.ndarray, dict]:
    """stair_stop.c: counter = floor(t) + 1, s = n (n + 1)/2 + (n + 1)(t - n); terminated at t = 9 with counter 10, s = 45."""
    t = output_grid(o)
    t = t[t <= 9.0 + 1e-12]
    n = np.floor(t + 1e-12)
    return t, {"s": n * (n + 1) / 2 + (n + 1) * (t - n), "counter": n + 1}


def _discrete_io(fmu: Path, o: Options, table: Table) -> tuple[np.ndarray, dict]:
    """discrete_io.c: doubled = 2 n_in, flag = on, mode = 2 if on else 1, y = k n_in + (on ? sin t : 0);
    k interpolated linearly, n_in and on the last table value (after a step)."""
    t = output_grid(o)
    times = np.array([r[0] for r in table])
    k = np.interp(t, times, [r[1]["k"] for r in table])
    last = np.searchsorted(times, t, side="right") - 1          # discrete inputs: the last row at or before t
    n_in, on = (np.array([table[i][1][name] for i in last], dtype=float) for name in ("n_in", "on"))
    return t, {"y": k * n_in + on * np.sin(t), "doubled": 2 * n_in, "mode": np.where(on > 0, 2.0, 1.0), "flag": on}


def _first_order(pieces, t, a: float, b_of, x0: float):
    """``x' = -a x + b`` with ``b = b_of(piece values)`` constant on each piece, from ``x(t_0) = x0``:
    ``(x, integral of x from t_0)`` at the times ``t`` (closed form per piece)."""
    x_out, q_out = np.empty(t.size), np.empty(t.size)
    x, q = x0, 0.0
    for k, (t0, values) in enumerate(pieces):
        t1 = pieces[k + 1][0] if k + 1 < len(pieces) else math.inf
        b = b_of(values)
        sel = (t >= t0) & (t < t1) if k + 1 < len(pieces) else t >= t0
        xs = b / a

        def at(dt):
            return xs + (x - xs) * np.exp(-a * dt), q + xs * dt + (x - xs) * (1 - np.exp(-a * dt)) / a
        x_out[sel], q_out[sel] = at(t[sel] - t0)
        if k + 1 < len(pieces):
            x, q = at(t1 - t0)
    return x_out, q_out


def _alias_inertia(fmu: Path, o: Options, table: Table) -> tuple[np.ndarray, dict]:
    """alias_inertia.c: J w' = tau - d w, phi' = w, L = J w (J = 1, d = 0.5, from rest), every alias of phi and w."""
    J, d = 1.0, 0.5
    t = output_grid(o)
    w, phi = _first_order(_pieces(table), t, d / J, lambda u: u["tau"] / J, 0.0)
    cols = {"phi": phi, "J1.phi": phi, "w": w, "L": J * w}
    if fmu.stem.endswith("3"):
        cols |= {"clutch1.flange_a.phi": phi, "J1.w": w}
    return t, cols


def _string_io(fmu: Path, o: Options, table: Table) -> tuple[np.ndarray, dict]:
    """string_io.c at its start values ('wheel', 'robot', key 0a 0b 0c): y = 5 u, s' = y, the lengths 5, key_sum 33."""
    t = output_grid(o)
    u = _piece_values(_pieces(table), t, "u")
    s = np.concatenate([[0.0], np.cumsum(5 * u[:-1] * np.diff(t))])   # u steps on the grid only
    cols = {"s": s, "y": 5 * u, "label_len": np.full(t.size, 5.0), "prefix_len": np.full(t.size, 5.0)}
    if fmu.stem.endswith("3"):
        cols["key_sum"] = np.full(t.size, 33.0)
    return t, cols


def _unicycle(pose, v: float, w: float, dt):
    """The exact pose after ``dt`` at constant speed ``v`` and turn rate ``w`` (Dixon et al. 2000, eqs. (1)-(4))."""
    x, y, th = pose
    if abs(w) < 1e-14:
        return x + v * dt * np.cos(th), y + v * dt * np.sin(th), th + 0 * dt
    return x + v / w * (np.sin(th + w * dt) - np.sin(th)), y - v / w * (np.cos(th + w * dt) - np.cos(th)), th + w * dt


def _arcs(pieces, t: np.ndarray, speeds: Callable[[dict], tuple[float, float]], pose0=(0.0, 0.0, 0.0)):
    """``(x, y, theta)`` at the times ``t`` of a unicycle under piecewise-constant ``speeds(piece values)``."""
    out = np.empty((3, t.size))
    pose = pose0
    for k, (t0, values) in enumerate(pieces):
        last = k + 1 == len(pieces)
        t1 = math.inf if last else pieces[k + 1][0]
        sel = t >= t0 if last else (t >= t0) & (t < t1)
        v, w = speeds(values)
        out[:, sel] = np.array(_unicycle(pose, v, w, t[sel] - t0))
        if not last:
            pose = tuple(float(c) for c in _unicycle(pose, v, w, t1 - t0))
    return out


def _wall_robot(fmu: Path, o: Options, table: Table) -> tuple[np.ndarray, dict]:
    """wall_robot.c: the unicycle, crossings counts the sign changes of x - wall (wall = -0.5), located on a 1e-5 s grid."""
    pieces = _pieces(table)
    t = output_grid(o)
    x, y, th = _arcs(pieces, t, lambda u: (u["v"], u["omega"]))
    fine = np.arange(o.start, o.stop + 5e-6, 1e-5)
    side = _arcs(pieces, fine, lambda u: (u["v"], u["omega"]))[0] + 0.5 > 0
    flips = np.concatenate([[0], np.cumsum(side[1:] != side[:-1])])
    return t, {"x": x, "y": y, "theta": th, "crossings": flips[np.searchsorted(fine, t - 1e-12)].astype(float)}


def _array_gain(fmu: Path, o: Options, table: Table) -> tuple[np.ndarray, dict]:
    """array_gain.c: x[i]' = -k[i] x[i] + (u[1] + u[2] + u[3]), k = (1, 2), x(0) = (1, -1), Y[i,j] = x[i] u[j]."""
    pieces = _pieces(table)
    t = output_grid(o)
    cols = {}
    x = [_first_order(pieces, t, k, lambda p: sum(p["u"]), x0)[0] for k, x0 in ((1.0, 1.0), (2.0, -1.0))]
    u = [_piece_values([(p[0], {"u": p[1]["u"][j]}) for p in pieces], t, "u") for j in range(3)]
    for i in range(2):
        cols[f"x[{i + 1}]"] = x[i]
    for i in range(2):
        for j in range(3):
            cols[f"Y[{i + 1},{j + 1}]"] = x[i] * u[j]
    cols["total"] = sum(cols[f"Y[{i + 1},{j + 1}]"] for i in range(2) for j in range(3))
    return t, cols


def _array_robot(fmu: Path, o: Options, table: Table) -> tuple[np.ndarray, dict]:
    """array_robot.c: q = [x, y, theta] under cmd = [v, omega], q also known as chassis.pose."""
    q = _arcs(_pieces(table), output_grid(o), lambda u: (u["cmd"][0], u["cmd"][1]))
    cols = {f"{name}[{i + 1}]": q[i] for name in ("q", "chassis.pose") for i in range(3)}
    return output_grid(o), cols


def _foreign_robot(fmu: Path, o: Options, table: Table) -> tuple[np.ndarray, dict]:
    """The pythonfmu robots (Co-Simulation, one doStep per output interval, inputs held over it):
    pose in mm and deg under speed gear * cmd.lin [m/s] and turn rate cmd.ang [deg/s]; steps =
    doStep calls so far; elapsed_ms = 1000 t; moving = a nonzero command over the last step."""
    deg = math.pi / 180.0
    pieces = _pieces(table)
    t = output_grid(o)
    gear = (lambda u: u.get("gear", 1.0))
    x, y, th = _arcs(pieces, t, lambda u: (gear(u) * u["cmd.lin"], u["cmd.ang"] * deg))
    cols = {"pose.x_mm": 1000 * x, "pose.y_mm": 1000 * y, "pose.heading": th / deg,
            "steps": np.round((t - o.start) / o.step)}
    before = np.maximum(t - o.step, o.start)
    lin, ang = (_piece_values(pieces, before, n) for n in ("cmd.lin", "cmd.ang"))
    g = _piece_values([(p[0], {"gear": gear(p[1])}) for p in pieces], before, "gear")
    cols["moving"] = np.where(t > o.start, ((g * lin != 0) | (ang != 0)).astype(float), 0.0)
    if "gear" in pieces[0][1]:
        cols["elapsed_ms"] = np.round(1000 * t)
    return t, cols


def _stopper(fmu: Path, o: Options, table) -> tuple[np.ndarray, dict]:
    """Stopper2.py: t = the end of the last step; the step to 0.5 s ends the simulation: pythonfmu
    reports it as ``fmi2Discard`` with ``fmi2Terminated`` and ``fmi2LastSuccessfulTime`` 0.49 s (the
    step's start), where the record ends."""
    t = output_grid(o)
    t = t[t <= 0.5 - o.step + 1e-12]
    return t, {"t": t.copy()}


# -- references by SciPy on equations written again ----------------------------------------------------

@functools.lru_cache(maxsize=None)
def _stiff_solution(name: str, stop: float):
    from stiff_reference import MODELS, solve

    return solve(MODELS[name][0], stop)


def _stiff(name: str, solution: Callable = _stiff_solution) -> ReferenceFn:
    """The Radau reference of :mod:`stiff_reference` model ``name`` on the output grid (the bridge's
    diode modes as 0/1 columns ``D1_on`` ... from the pieces of the run); ``solution(name, stop)`` gives
    the run (``stiff_reference.solve`` of the model to ``stop``)."""
    def reference(fmu: Path, o: Options, table) -> tuple[np.ndarray, dict]:
        ref = solution(name, o.stop)
        t = output_grid(o)
        cols = dict(ref(t))
        if name == "VanDerPol":
            # x2 = x1' runs up the fold to 0.04 (and 1.3e3 in the jumps) within one output interval
            # of each jump: a peak narrower than validate_signal's resampling (2000 s / 1000), so
            # the reference itself fails its own band on x2 (see write_tree's check); x1 is judged
            del cols["x2"]
        if name == "DiodeBridge":
            starts = np.array([p[0] for p in ref.pieces])
            which = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(ref.pieces) - 1)
            for k in range(4):
                cols[f"D{k + 1}_on"] = np.array([float(ref.pieces[i][3][k]) for i in which])
        return t, cols
    return reference


def _fmu_parameters(fmu: Path) -> dict[str, float]:
    from fmpy import read_model_description

    md = read_model_description(str(fmu), validate=False)
    return {v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter"}


def _segments(table: Table, names: Sequence[str]):
    """The table's pieces between distinct times: ``(t0, t1, u0, u1)``, the inputs going linearly from
    ``u0`` (the value after any step at ``t0``) to ``u1`` (the value before any step at ``t1``)."""
    times = sorted({r[0] for r in table})
    first = {t: next(r[1] for r in table if r[0] == t) for t in times}
    last = {t: next(r[1] for r in reversed(table) if r[0] == t) for t in times}
    return [(t0, t1, np.array([last[t0][n] for n in names], dtype=float), np.array([first[t1][n] for n in names], dtype=float))
            for t0, t1 in zip(times[:-1], times[1:])]


def _plant(short: str) -> ReferenceFn:
    """The plant ``short`` of :mod:`reference_plants` (numpy, written from the physics) at the FMU's
    parameters, integrated by DOP853 (rtol 1e-10, atol 1e-12; the armature's 0.93 ms is not stiff at
    that accuracy: Radau agrees to 1e-13 of the speed and takes four times as long) piece by piece
    of the input table."""
    def reference(fmu: Path, o: Options, table: Table) -> tuple[np.ndarray, dict]:
        from scipy.integrate import solve_ivp

        from reference_plants import PLANTS

        _, rhs, outputs, defaults, states, inputs, out_names = PLANTS[short]
        declared = _fmu_parameters(fmu)
        p = {k: declared[k] for k in defaults}
        t = output_grid(o)
        x = np.zeros(len(states))
        cols = np.empty((len(out_names), t.size))
        segs = _segments(table, inputs)
        for k, (t0, t1, u0, u1) in enumerate(segs):
            def u_at(tt, t0=t0, t1=t1, u0=u0, u1=u1):
                return u0 + (u1 - u0) * (min(max(tt, t0), t1) - t0) / (t1 - t0)
            sol = solve_ivp(lambda tt, xx: rhs(tt, xx, u_at(tt), p), (t0, t1), x, method="DOP853", rtol=1e-10,
                            atol=1e-12, dense_output=True)
            if sol.status != 0:
                raise RuntimeError(f"{short} reference: {sol.message}")
            sel = (t >= t0) & ((t < t1) if k + 1 < len(segs) else (t <= t1))
            for j in np.flatnonzero(sel):
                cols[:, j] = outputs(t[j], sol.sol(t[j]), u_at(t[j]), p)
            x = sol.y[:, -1]
        return t, dict(zip(out_names, cols))
    return reference


def _friction(fmu: Path, o: Options, table: Table) -> tuple[np.ndarray, dict]:
    """:func:`friction_reference.simulate_reference` (DOP853 with the mode switches as events) under the table."""
    from friction_reference import parameters_of_fmu, simulate_reference

    times = np.array([r[0] for r in table])
    vr, vl = (np.array([r[1][n] for r in table]) for n in ("V_R", "V_L"))
    t = output_grid(o)
    ref = simulate_reference(parameters_of_fmu(fmu), lambda s: np.array([np.interp(s, times, vr), np.interp(s, times, vl)]),
                             t, breaks=sorted(set(times.tolist())))
    ref.pop("events")
    return t, ref


def _fmpy_tight(me3: Path) -> ReferenceFn:
    """fmpy's CVode at rtol 1e-12 on the Model Exchange FMU ``me3`` (for the closed loop, which has no
    independent reference here), its event rows dropped (the value after an event is kept)."""
    def reference(fmu: Path, o: Options, table) -> tuple[np.ndarray, dict]:
        import fmpy

        res = fmpy.simulate_fmu(str(me3), start_time=o.start, stop_time=o.stop, output_interval=o.step,
                                relative_tolerance=1e-12)
        keep = np.r_[res["time"][1:] != res["time"][:-1], True]
        return res["time"][keep], {n: res[n][keep].astype(float) for n in res.dtype.names[1:]}
    return reference


# -- the cases -----------------------------------------------------------------------------------------

def _c(name: str, fmi: int) -> Callable[[Path], Path]:
    return lambda scratch: build_c_fmu(name, scratch, fmi=fmi)


def _existing(path: Path) -> Callable[[Path], Path]:
    def make(scratch: Path) -> Path:
        if not path.is_file():
            raise FileNotFoundError(f"{path} is missing (run `wmr-cosim build`)")
        return path
    return make


def _pythonfmu(tool: str, script: str) -> Callable[[Path], Path]:
    return lambda scratch: build_pythonfmu(tool, script, scratch)


ME, CS = "ModelExchange", "CoSimulation"
C_TOOL = "wmr-cosim-tests-C"

#: Inputs of the C models and robots (piecewise constant unless said).
_DISCRETE_IO = [(0.0, {"k": 1.0, "n_in": 0, "on": 0}), (1.0, {"k": 1.5, "n_in": 0, "on": 0}),
                (1.0, {"k": 1.5, "n_in": 3, "on": 0}), (2.0, {"k": 2.0, "n_in": 3, "on": 1}),
                (2.5, {"k": 2.25, "n_in": 3, "on": 1}), (2.5, {"k": 2.25, "n_in": -2, "on": 1}),
                (4.0, {"k": 3.0, "n_in": -2, "on": 1})]     # k: a ramp (linear between rows)
_TAU = [(0.0, {"tau": 1.0}), (2.0, {"tau": -0.5})]
_U = [(0.0, {"u": 1.0}), (1.0, {"u": 2.0})]
_WALL = [(0.0, {"v": 1.0, "omega": 0.5}), (4.0, {"v": -0.5, "omega": -0.2})]
_ARRAY_U = [(0.0, {"u": (1.0, 2.0, 4.0)}), (1.5, {"u": (2.0, 0.0, 1.0)})]
_CMD = [(0.0, {"cmd": (0.4, 0.3)}), (5.0, {"cmd": (-0.2, 0.6)})]
_ROBOT3 = [(0.0, {"cmd.lin": 0.5, "cmd.ang": 20.0, "gear": 1}), (0.5, {"cmd.lin": 0.5, "cmd.ang": 20.0, "gear": 2}),
           (1.0, {"cmd.lin": 0.0, "cmd.ang": 0.0, "gear": 2}), (1.5, {"cmd.lin": -0.3, "cmd.ang": -30.0, "gear": 1})]
_ROBOT2 = [(0.0, {"cmd.lin": 0.5, "cmd.ang": 20.0}), (1.0, {"cmd.lin": 0.0, "cmd.ang": 0.0}),
           (1.5, {"cmd.lin": -0.3, "cmd.ang": -30.0})]
#: The project's plants: steps off the output grid, and one ramp.
_KINEMATIC = [(0.0, {"v": 0.5, "omega": 0.0}), (2.5, {"v": 0.5, "omega": 0.4}), (6.0, {"v": -0.3, "omega": -0.8})]
_TORQUES = [(0.0, {"tau_R": 0.0, "tau_L": 0.0}), (0.25, {"tau_R": 0.0, "tau_L": 0.0}), (0.25, {"tau_R": 0.5, "tau_L": 0.3}),
            (1.5, {"tau_R": 0.5, "tau_L": 0.3}), (2.5, {"tau_R": -0.4, "tau_L": 0.1}), (3.0, {"tau_R": -0.4, "tau_L": 0.1}),
            (3.0, {"tau_R": 0.0, "tau_L": 0.0}), (4.0, {"tau_R": 0.0, "tau_L": 0.0})]
_VOLTAGES = [(0.0, {"V_R": 0.0, "V_L": 0.0}), (0.1, {"V_R": 0.0, "V_L": 0.0}), (0.1, {"V_R": 6.0, "V_L": 4.0}),
             (1.0, {"V_R": 6.0, "V_L": 4.0}), (2.0, {"V_R": -3.0, "V_L": 5.0}), (2.5, {"V_R": -3.0, "V_L": 5.0}),
             (2.5, {"V_R": 1.0, "V_L": 1.0}), (3.0, {"V_R": 1.0, "V_L": 1.0})]
#: The friction plant (tests/plant/test_friction_plant.py's phases): a breakaway, the 12 V limit, a
#: reversal through zero with a wheel sticking, both stuck.
_FRICTION = [(0.0, {"V_R": 3.0, "V_L": 0.0}), (1.0, {"V_R": 20.0, "V_L": 15.0}), (2.0, {"V_R": -2.0, "V_L": 0.2}),
             (3.0, {"V_R": 0.0, "V_L": 0.0})]


def cases(fmus_dir: Path, stiff_solution: Callable | None = None) -> list[Case]:
    """Every folder of the tree (the project's FMUs taken from ``fmus_dir``); ``stiff_solution(name, stop)``,
    if given, returns ``stiff_reference.solve(MODELS[name][0], stop)`` for the stiff models' references
    (a test run's shared copy; by default solved here, once per process)."""
    out: list[Case] = []

    def add(model, version, kind, tool, make, options, table, reference, ref_kind, quick=False, source=None):
        out.append(Case(model, version, kind, tool, make, options, table, reference, ref_kind, quick, source))

    for fmi, v in ((2, "2.0"), (3, "3.0")):
        s = "" if fmi == 2 else "3"
        add("bouncing_ball" + s, v, ME, C_TOOL, _c("bouncing_ball", fmi), Options(0.0, 3.0, 1e-3, 1e-6), None, _ball,
            "analytic", quick=fmi == 3)
        add("stair" + s, v, ME, C_TOOL, _c("stair", fmi), Options(0.0, 4.5, 0.01, 1e-6), None, _stair, "analytic")
        add("stair_stop" + s, v, ME, C_TOOL, _c("stair_stop", fmi), Options(0.0, 10.0, 0.02, 1e-6), None, _stair_stop,
            "analytic", quick=fmi == 3)
        add("discrete_io" + s, v, ME, C_TOOL, _c("discrete_io", fmi), Options(0.0, 4.0, 0.01, 1e-6), _DISCRETE_IO,
            _discrete_io, "analytic", quick=fmi == 2)
        add("alias_inertia" + s, v, ME, C_TOOL, _c("alias_inertia", fmi), Options(0.0, 4.0, 0.01, 1e-6),
            step_table(_TAU, 4.0), _alias_inertia, "analytic", quick=fmi == 3)
        add("string_io" + s, v, ME, C_TOOL, _c("string_io", fmi), Options(0.0, 2.0, 0.01, 1e-6), step_table(_U, 2.0),
            _string_io, "analytic", quick=fmi == 3)
        for name, stop, step, stiff in (("van_der_pol", 2000.0, 2.0, "VanDerPol"), ("robertson", 1e5, 100.0, "Robertson"),
                                        ("diode_bridge", 0.1, 1e-4, "DiodeBridge")):
            add(name + s, v, ME, C_TOOL, _c(name, fmi), Options(0.0, stop, step, 1e-6), None,
                _stiff(stiff, stiff_solution or _stiff_solution), "radau",
                quick=name == "diode_bridge" and fmi == 2)
    add("wall_robot", "2.0", ME, C_TOOL, _c("wall_robot", 2), Options(0.0, 10.0, 0.01, 1e-6), step_table(_WALL, 10.0),
        _wall_robot, "analytic")
    add("array_gain3", "3.0", ME, C_TOOL, _c("array_gain", 3), Options(0.0, 3.0, 0.01, 1e-6),
        step_table(_ARRAY_U, 3.0), _array_gain, "analytic", quick=True)
    add("array_robot3", "3.0", ME, C_TOOL, _c("array_robot", 3), Options(0.0, 10.0, 0.01, 1e-6), step_table(_CMD, 10.0),
        _array_robot, "analytic")
    add("ForeignRobot3", "3.0", CS, "pythonfmu3", _pythonfmu("pythonfmu3", "ForeignRobot3.py"),
        Options(0.0, 2.0, 0.01, 1e-6), step_table(_ROBOT3, 2.0), _foreign_robot, "analytic", quick=True)
    add("ForeignRobot2", "2.0", CS, "pythonfmu", _pythonfmu("pythonfmu", "ForeignRobot2.py"),
        Options(0.0, 2.0, 0.01, 1e-6), step_table(_ROBOT2, 2.0), _foreign_robot, "analytic")
    add("Stopper2", "2.0", CS, "pythonfmu", _pythonfmu("pythonfmu", "Stopper2.py"), Options(0.0, 1.0, 0.01, 1e-6),
        None, _stopper, "analytic", quick=True)
    project = [  # model, options, table, reference, kind
        ("Kinematic", Options(0.0, 10.0, 10.0 / 499, 1e-6), step_table(_KINEMATIC, 10.0),
         lambda f, o, tb: (output_grid(o), dict(zip(("x", "y", "theta"),
                                                    _arcs(_pieces(tb), output_grid(o), lambda u: (u["v"], u["omega"]))))),
         "analytic"),
        ("RigidBody", Options(0.0, 4.0, 0.01, 1e-6), _TORQUES, _plant("RigidBody"), "scipy"),
        ("MotorDriven", Options(0.0, 3.0, 0.005, 1e-6), _VOLTAGES, _plant("MotorDriven"), "scipy"),
        ("MotorDrivenFlat", Options(0.0, 3.0, 0.005, 1e-6), _VOLTAGES, _plant("MotorDrivenFlat"), "scipy"),
        ("MotorDrivenFriction", Options(0.0, 4.0, 0.003, 1e-6), step_table(_FRICTION, 4.0), _friction, "scipy"),
        ("KinematicClosedLoop", Options(0.0, 20.0, 0.01, 1e-6), None,
         _fmpy_tight(fmus_dir / "KinematicClosedLoop_ME3.fmu"), "fmpy-1e-12"),
    ]
    quick_variant = {"Kinematic": "CS2", "MotorDriven": "CS3", "MotorDrivenFriction": "ME3"}
    for model, options, table, reference, kind in project:
        for variant in ("ME3", "ME2", "CS3", "CS2"):
            path = fmus_dir / f"{model}_{variant}.fmu"
            add(model, f"{variant[2]}.0", ME if variant.startswith("ME") else CS, "wmr-cosim", _existing(path), options,
                table, reference, kind, quick=quick_variant.get(model) == variant, source=path)
    return out


# -- the tree ------------------------------------------------------------------------------------------

def write_tree(root: Path, selected: Sequence[Case], scratch: Path) -> list[Pair]:
    """Write the folders of ``selected`` under ``root`` (which must not exist yet: nothing is
    overwritten); FMUs are built in ``scratch`` and copied in. Returns the pairs, in order."""
    root.mkdir(parents=True)
    scratch.mkdir(parents=True, exist_ok=True)
    pairs = []
    computed: dict[tuple, tuple[np.ndarray, dict]] = {}      # one reference per model, options and table
    for case in selected:
        folder = (root / f"FMI_{case.fmi_version}" / case.fmi_type / PLATFORM[case.fmi_version] / case.tool /
                  "1.0" / case.model)
        folder.mkdir(parents=True)
        fmu = folder / f"{case.model}.fmu"
        shutil.copyfile(case.make(scratch), fmu)
        (folder / f"{case.model}_ref.opt").write_text(case.options.text())
        if case.table is not None:
            names = list(case.table[0][1])
            _write_csv(folder / f"{case.model}_in.csv", ["time", *names],
                       [[repr(float(t)), *(_cell(row[n]) for n in names)] for t, row in case.table])
        key = (case.model, case.reference, case.options, repr(case.table))
        if key not in computed:
            computed[key] = case.reference(fmu, case.options, case.table)
        t, cols = computed[key]
        own = validate({"time": t, **cols}, {"time": t, **cols})
        if not own.passed:
            raise ValueError(f"{case.label}: the reference fails its own band ({own.why}): it can judge no importer")
        cols = _as_fmpy_arrays(cols, _shapes(fmu))
        _write_csv(folder / f"{case.model}_ref.csv", ["time", *cols],
                   [[repr(float(t[k])), *(_cell(v[k]) if v.ndim > 1 else repr(float(v[k])) for v in cols.values())]
                    for k in range(t.size)])
        pairs.append(Pair(case.label, folder, fmu, case.fmi_type, case.ref_kind))
    return pairs


def read_tree(root: Path) -> list[Pair]:
    """The pairs of a written tree (each folder with one ``.fmu``), its interface type from the path;
    the reference kind is unknown (``"?"``) -- :func:`write_tree` returns them with it."""
    pairs = []
    for fmu in sorted(root.rglob("*.fmu")):
        kind = ME if ME in fmu.parts else CS
        version = next(p for p in fmu.parts if p.startswith("FMI_"))[4:]
        pairs.append(Pair(f"{fmu.stem} (FMI {version} {'ME' if kind == ME else 'CS'})", fmu.parent, fmu, kind, "?"))
    return pairs


def _shapes(fmu: Path) -> dict[str, tuple[int, ...]]:
    """Array variable name (aliases included) -> its shape, as fmpy reads it."""
    from fmpy import read_model_description

    return {v.name: tuple(v.shape) for v in read_model_description(str(fmu), validate=False).modelVariables if v.dimensions}


def _element_names(name: str, shape: tuple[int, ...]) -> list[str]:
    """``name[i,j]`` of every element, 1-based, row-major (FMI 3's serialization order)."""
    return [f"{name}[{','.join(str(i + 1) for i in idx)}]" for idx in np.ndindex(*shape)]


def _as_fmpy_arrays(cols: Mapping[str, np.ndarray], shapes: Mapping[str, tuple[int, ...]]) -> dict[str, np.ndarray]:
    """Element columns ``name[i,j]`` of each array gathered into one ``(rows, elements)`` column
    ``name``, row-major: fmpy's CSV form (one column, the elements separated by spaces)."""
    out: dict[str, np.ndarray] = {}
    for name, values in cols.items():
        base = name.split("[", 1)[0]
        if base not in shapes:
            out[name] = np.asarray(values, dtype=float)
        elif base not in out:
            out[base] = np.stack([np.asarray(cols[e], dtype=float) for e in _element_names(base, shapes[base])], axis=1)
    return out


def _read_ref_csv(path: Path, fmu: Path) -> dict[str, np.ndarray]:
    """A reference CSV (fmpy's reader) as columns, an array's column split into its elements ``name[i,j]``."""
    from fmpy.util import read_csv

    data = read_csv(str(path))
    shapes = _shapes(fmu)
    out = {}
    for n in data.dtype.names:
        values = np.array(data[n], dtype=float)
        if values.ndim == 1:
            out[n] = values
            continue
        names = _element_names(n, shapes[n])
        if len(names) != values.shape[1]:
            raise ValueError(f"{path}: column '{n}' has {values.shape[1]} elements, the FMU's '{n}' {len(names)}")
        out |= {e: values[:, j] for j, e in enumerate(names)}
    return out


def read_reference(pair: Pair) -> dict[str, np.ndarray]:
    """The reference of ``pair`` as columns (``time`` first, an array as its elements ``name[i,j]``)."""
    return _read_ref_csv(pair.ref, pair.fmu)


def _variable_types(fmu: Path) -> dict[str, str]:
    """Variable name (aliases included) -> its type (fmpy's reading)."""
    from fmpy import read_model_description

    return {v.name: v.type for v in read_model_description(str(fmu), validate=False).modelVariables}


def _typed(columns: dict[str, np.ndarray], types: Mapping[str, str]) -> dict[str, np.ndarray]:
    """Integer, Boolean and enumeration columns as int64, the rest as float64: ``validate_signal``
    interpolates the reference linearly for a float64 signal, as a step ('zero') for others, so both
    importers' results go in with the same dtype per variable."""
    out = {}
    for name, values in columns.items():
        base = name.split("[", 1)[0]
        values = np.asarray(values, dtype=float)
        if types.get(base) in INTEGER_TYPES and np.all(np.isfinite(values)):
            out[name] = np.round(values).astype(np.int64)
        else:
            out[name] = values
    return out


def _fmpy_columns(res) -> dict[str, np.ndarray]:
    """fmpy's structured result as columns; an array field as one column per element ``name[i,j]``."""
    out = {}
    for name in res.dtype.names:
        values = res[name]
        if values.ndim == 1:
            out[name] = values
            continue
        out |= {e: values[(slice(None), *idx)]
                for e, idx in zip(_element_names(name, values.shape[1:]), np.ndindex(*values.shape[1:]))}
    return out


def without_event_rows(columns: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """``columns`` with only the last row at each time: fmpy records an event as two rows at one
    time (the values before it, then after); this keeps the values after it, as a result sampled on
    the output grid has them."""
    t = np.asarray(columns["time"], dtype=float)
    keep = np.r_[t[1:] != t[:-1], True] if t.size else np.zeros(0, dtype=bool)
    return {name: np.asarray(values)[keep] for name, values in columns.items()}


def run_fmpy(pair: Pair) -> Run:
    """fmpy's ``simulate_fmu`` as the FMI Cross-Check's fmpy runner calls it (``validate=False``, the
    options file's stop time and StepSize as ``step_size``, the input file read by ``fmpy.util.read_csv``,
    the reference's variables as outputs), given as well the start time, the relative tolerance and
    the StepSize as output interval -- what ``wmr-cosim simulate --options-file`` takes from the file."""
    import fmpy
    from fmpy.util import read_csv, read_ref_opt_file

    opts = read_ref_opt_file(str(pair.opt))
    ref_names = list(_read_ref_csv(pair.ref, pair.fmu))[1:]
    outputs = list(dict.fromkeys(n.split("[", 1)[0] for n in ref_names))
    step = opts["StepSize"] or None
    t0 = time.perf_counter()
    try:
        with contextlib.redirect_stdout(io.StringIO()):       # fmpy prints "Warning: missing input ..."
            res = fmpy.simulate_fmu(str(pair.fmu), validate=False, fmi_type=pair.fmi_type, start_time=opts["StartTime"],
                                    stop_time=opts["StopTime"], step_size=step, output_interval=step,
                                    relative_tolerance=opts["RelTol"],
                                    input=read_csv(str(pair.inputs)) if pair.inputs else None, output=outputs,
                                    timeout=TIMEOUT)
    except Exception as exc:            # any failure of the importer is a result of the measurement
        return Run(None, f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"[:160],
                   time.perf_counter() - t0)
    wall = time.perf_counter() - t0
    return Run(_typed(_fmpy_columns(res), _variable_types(pair.fmu)), "", wall)


#: The child of :func:`fmpy_process_wall`: :func:`run_fmpy`'s call, nothing else imported.
_FMPY_CHILD = """import sys
import fmpy
from fmpy.util import read_csv, read_ref_opt_file
fmu, kind, opt, inputs, outputs = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4], sys.argv[5].split(",")
o = read_ref_opt_file(opt)
step = o["StepSize"] or None
fmpy.simulate_fmu(fmu, validate=False, fmi_type=kind, start_time=o["StartTime"], stop_time=o["StopTime"],
                  step_size=step, output_interval=step, relative_tolerance=o["RelTol"],
                  input=read_csv(inputs) if inputs else None, output=outputs)
"""


def fmpy_process_wall(pair: Pair) -> float | None:
    """Wall time [s] of :func:`run_fmpy`'s ``simulate_fmu`` call as a whole child process
    (``python -c``: interpreter start, fmpy's imports, the run, exit) -- what :func:`run_wmr_cosim`
    times for wmr-cosim; None if the child fails."""
    ref_names = list(read_reference(pair))[1:]
    outputs = ",".join(dict.fromkeys(n.split("[", 1)[0] for n in ref_names))
    t0 = time.perf_counter()
    try:
        proc = subprocess.run([sys.executable, "-c", _FMPY_CHILD, str(pair.fmu), pair.fmi_type, str(pair.opt),
                               str(pair.inputs or ""), outputs], capture_output=True, text=True, timeout=TIMEOUT)
    except subprocess.TimeoutExpired:
        return None
    return time.perf_counter() - t0 if proc.returncode == 0 else None


def wmr_cosim_command(pair: Pair, output_file: Path) -> list[str]:
    """``wmr-cosim simulate FMU --fmi-type T --options-file OPT [--input-file IN] --output-file OUT --no-plots``."""
    script = Path(sys.executable).parent / "wmr-cosim"
    head = [str(script)] if script.is_file() else [sys.executable, "-m", "orchestrate.cli"]
    cmd = [*head, "simulate", str(pair.fmu), "--fmi-type", pair.fmi_type, "--options-file", str(pair.opt)]
    if pair.inputs:
        cmd += ["--input-file", str(pair.inputs)]
    return cmd + ["--output-file", str(output_file), "--out", str(output_file.parent), "--no-plots"]


def run_wmr_cosim(pair: Pair, out_dir: Path, env: Mapping[str, str] | None = None) -> Run:
    """:func:`wmr_cosim_command` as a child process (what a user runs); its CSV as columns, or its
    exit code and last line of stderr. The output file is ``out_dir/<label>.csv`` (a new file)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / f"{pair.fmu.stem}_{'ME' if pair.fmi_type == ME else 'CS'}_{pair.folder.parts[-6]}.csv"
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(wmr_cosim_command(pair, target), capture_output=True, text=True, timeout=TIMEOUT,
                              env=dict(env) if env is not None else None)
    except subprocess.TimeoutExpired:
        return Run(None, f"timed out after {TIMEOUT:g} s", time.perf_counter() - t0)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or ["(no message)"])[-1]
        return Run(None, f"exit {proc.returncode}: {last}"[:200], wall)
    with open(target, newline="") as f:
        rows = list(csv.reader(f))
    header, data = rows[0], np.array([[float(c) for c in r] for r in rows[1:]]).reshape(-1, len(rows[0]))
    return Run(_typed({n: data[:, j] for j, n in enumerate(header)}, _variable_types(pair.fmu)), "", wall)


# -- the check ------------------------------------------------------------------------------------------

def validate(result: Mapping[str, np.ndarray], reference: Mapping[str, np.ndarray]) -> Verdict:
    """Whether ``result`` reproduces ``reference`` (both ``time`` and named columns): it has two rows or
    more, reaches the reference's last time (to 1e-9 of the span), and every reference signal is in it,
    finite, and has no outlier of ``fmpy.util.validate_signal`` (default band: 1000 samples, 20 wide,
    10 % of the reference's range).

    Raises ValueError on a malformed argument (no ``time``, columns of other lengths than ``time``, a
    reference of fewer than two rows)."""
    from fmpy.util import validate_signal

    for what, cols in (("result", result), ("reference", reference)):
        if "time" not in cols:
            raise ValueError(f"the {what} has no 'time' column")
        n = np.asarray(cols["time"]).shape
        bad = [k for k, v in cols.items() if np.asarray(v).shape != n or len(n) != 1]
        if bad:
            raise ValueError(f"the {what}'s columns {bad} are not 1-D of the length of its time {n}")
    t_ref = np.asarray(reference["time"], dtype=float)
    if t_ref.size < 2:
        raise ValueError("the reference has fewer than two rows")
    t = np.asarray(result["time"], dtype=float)
    if t.size < 2:
        return Verdict(False, f"{t.size} row{'s' if t.size != 1 else ''}")
    if not np.all(np.isfinite(t)):
        return Verdict(False, "time is not finite")
    span = t_ref[-1] - t_ref[0]
    if t[-1] < t_ref[-1] - 1e-9 * span:
        return Verdict(False, f"ends at t = {t[-1]:.6g} before the reference's {t_ref[-1]:.6g}")
    for name, y_ref in reference.items():
        if name == "time":
            continue
        if name not in result:
            return Verdict(False, f"no column '{name}'")
        y = np.asarray(result[name])
        if not np.all(np.isfinite(y.astype(float))):
            return Verdict(False, f"{name}: not finite")
        _, _, _, out = validate_signal(t=t.copy(), y=y, t_ref=t_ref.copy(), y_ref=np.asarray(y_ref, dtype=float))
        if np.any(out):
            first = int(np.argmax(out))
            return Verdict(False, f"{name}: {int(out.sum())} outlier{'s' if out.sum() > 1 else ''} of {out.size} "
                                  f"(first at t = {t[first]:.6g})")
    return Verdict(True, "")


def check(pair: Pair, run: Run) -> Verdict:
    """:func:`validate` of a run against the pair's reference file, or the run's error."""
    if run.columns is None:
        return Verdict(False, run.error)
    return validate(run.columns, read_reference(pair))
