r"""Robustness of the laws to the sensor: a grid of noise, delay and encoder levels, several seeds each.

    res = robustness_study(out_dir="results/robustness", noise=(1e-4, 1e-3, 1e-2), delay=(0, 0.01, 0.05),
                           seeds=4, controllers=("dixon",), delta_mins=(1e-3, 1e-2))
    res.cells[0]["bound_median_m"]

    wmr-cosim robustness [--plant FMU] [--controller TYPE ...|all] [--delta-min D ...] [--noise LEVEL ...]
                         [--delay D ...] [--encoder-ticks N ...] [--seeds N] [--stop-time T] [--out DIR]

Every run is the default scenario (``wmr-cosim run``: the kinematic plant, the default scenario's
Dixon gains, from ``(-1, -1, pi/2)`` to the origin at ``h = 0.01 s``) with a sensor
(:class:`~orchestrate.controllers.sensors.SensedBlock`) between plant and controller: Gaussian
noise of standard deviation ``LEVEL`` on ``x`` and ``y`` [m] and the same number on ``theta`` [rad],
a measurement delay, optionally wheel-encoder odometry. The grid is every combination of the levels,
for every law: ``dixon`` once per ``--delta-min`` (the floor of Remark 4), the baselines with their
registry gains. Seed ``s`` of a cell is the sensor seed ``seed + s`` in every cell and for every law
(common random numbers: the cells differ by the level, not by the draw).

Definitions (position error ``e(t) = |(x, y)(t) - (x_d, y_d)|``, heading error wrapped to (-pi, pi]):

- **final error**: ``e(T)`` and ``|theta~(T)|`` at the stop time ``T``;
- **ultimate bound** ``b``: the largest position error over the last quarter of the run,
  ``b = max_{t in [3T/4, T]} e(t)`` [m] (``inf`` for a run that diverged); likewise the heading
  bound, the largest ``|theta~|`` over the last quarter [rad];
- **time to enter it**: the first time after which the error stays within the bound,
  ``t_b = min{t : e(s) <= b for all s >= t}`` (so ``t_b <= 3T/4``);
- **peak commands**: ``max |v|`` and ``max |omega|`` over the run.

Per cell (law x levels) the CSV and the report give the median and the maximum over the seeds.
The runs go through the sweep's executors (:mod:`orchestrate.studies.sweep`): local processes, a Dask
cluster (``dask_address``) or this process (``workers = 0``); each worker reuses its plant between runs.

Files (written as one set into the locked folder, replacing the earlier study's: as a run's,
:mod:`orchestrate.results.outdir`): ``robustness.csv`` (one row per cell),
``runs.csv`` (one row per run; also written, with the runs that finished, when a signal stops the
study), ``robustness.md`` (definitions, the per-law tables, the laws side by side), and
``bound_vs_noise.png``, ``bound_vs_delay.png``, ``bound_vs_encoder.png`` (each for a disturbance given
at two levels or more): the ultimate bound against that disturbance, the others at their mildest
level, log axes (a level 0 on a linear stretch below the smallest positive one), each Dixon law's
``delta_min`` (the floor of ``delta_d``) marked.
"""

from __future__ import annotations

import csv
import math
import textwrap
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from orchestrate.checks import check_int, check_number, is_number, whole_steps
from orchestrate.controllers.sensors import SensedBlock, SensorConfig, SensorError
from orchestrate.cosim.master import SimulationConfigError, SimulationError, check_kept_rows, simulate
from orchestrate.errors import WmrCosimError
from orchestrate.plant.adapter import open_plant
from orchestrate.results.outdir import FileKinds, OutputFolder
from orchestrate.scenario.registry import controller_params, make_controller, odometry_geometry
from orchestrate.scenario.scenario import Scenario, default_scenario
from orchestrate.studies.benchmark_controllers import CONTROLLER_TYPES, resolve_plant, wrapped_heading_error
from orchestrate.studies.executors import check_workers, execute, worker_plant
from orchestrate.studies.sweep import MAX_RUNS
from orchestrate.textfile import atomic_write_text
from orchestrate.results.signal_plot import agg_pyplot, save_figure

__all__ = ["RobustnessError", "RobustnessResult", "DEFAULT_NOISE", "DEFAULT_DELAY", "DEFAULT_SEEDS",
           "DEFAULT_STOP_TIME", "CELL_COLUMNS", "RUN_COLUMNS", "make_tasks", "run_robustness_task", "run_metrics",
           "aggregate", "robustness_study"]

#: The files of a robustness study's folder (one set, ``robustness.csv`` last: :mod:`orchestrate.results.outdir`).
ROBUSTNESS_KINDS = FileKinds.of_names(("robustness.csv", "runs.csv", "robustness.md", "bound_vs_noise.png",
                                       "bound_vs_delay.png", "bound_vs_encoder.png"), last="robustness.csv")

DEFAULT_NOISE: tuple[float, ...] = (1e-4, 1e-3, 1e-2)
DEFAULT_DELAY: tuple[float, ...] = (0.0, 0.01, 0.05)
DEFAULT_SEEDS = 4
#: Long enough for the default Dixon gains (alpha1 = 0.4) to bring delta_d to its floor: exp(-0.4 * 30) ~ 6e-6.
DEFAULT_STOP_TIME = 60.0

RUN_COLUMNS = ("law", "controller", "delta_min", "noise", "delay", "encoder_ticks", "seed", "status", "final_time_s",
               "final_position_error_m", "final_heading_error_rad", "ultimate_bound_m", "ultimate_heading_bound_rad",
               "time_to_bound_s", "peak_abs_v_m_s", "peak_abs_omega_rad_s")
_STATS = ("final_position_error_m", "final_heading_error_rad", "ultimate_bound_m", "ultimate_heading_bound_rad",
          "time_to_bound_s", "peak_abs_v_m_s", "peak_abs_omega_rad_s")
CELL_COLUMNS = (("law", "controller", "delta_min", "noise", "delay", "encoder_ticks", "seeds", "diverged")
                + tuple(f"{s}_{q}" for s in _STATS for q in ("median", "max")))


class RobustnessError(WmrCosimError, ValueError):
    """A robustness option is malformed (a level, a law, the seeds, the horizon)."""


# ---------------------------------------------------------------------------------------------
# What one run is
# ---------------------------------------------------------------------------------------------
def _law_label(controller: str, delta_min: float | None) -> str:
    return controller if delta_min is None else f"dixon(delta_min={delta_min:g})"


def _levels(name: str, values: Sequence[Any], *, integer: bool = False) -> list[Any]:
    values = list(values)
    if not values:
        raise RobustnessError(f"{name} needs at least one level")
    out = []
    for v in values:
        if v is None and integer:
            out.append(None)
            continue
        if integer:
            out.append(check_int(v, f"{name} (ticks per revolution)", low=1, error=RobustnessError))
        else:
            out.append(check_number(v, f"{name} level", low=0, error=RobustnessError))
    if len(set(out)) != len(out):
        raise RobustnessError(f"{name} has a level twice: {values}")
    return out


def make_tasks(*, plant: Path, base: Scenario, controllers: Sequence[str], delta_mins: Sequence[float],
               noise: Sequence[float], delay: Sequence[float], encoder_ticks: Sequence[int | None],
               seeds: int, seed: int = 0) -> list[dict[str, Any]]:
    """The runs of the grid (plain, picklable dicts), in the order law, noise, delay, ticks, seed."""
    seeds = check_int(seeds, "seeds", low=1, error=RobustnessError)
    seed = check_int(seed, "seed", low=0, error=RobustnessError)
    unknown = [c for c in controllers if c not in CONTROLLER_TYPES]
    if unknown or not controllers:
        raise RobustnessError(f"unknown controller(s) {', '.join(unknown) or '(none given)'}; "
                              f"known: {', '.join(CONTROLLER_TYPES)} or all")
    noise, delay = _levels("--noise", noise), _levels("--delay", delay)
    ticks = _levels("--encoder-ticks", encoder_ticks, integer=True)
    for d in delay:
        try:
            SensorConfig(delay=d).sample_counts(base.step)
        except SensorError as exc:
            raise RobustnessError(f"--delay: {exc}") from None
    dixon = dict(base.controller) if base.controller.get("type") == "dixon" else {"type": "dixon"}
    laws: list[tuple[str, str, dict[str, Any], float | None]] = []
    for c in dict.fromkeys(controllers):
        if c == "dixon":
            for dm in _levels("--delta-min", delta_mins):
                laws.append((_law_label(c, dm), c, dixon | {"delta_min": dm}, dm))
        else:
            laws.append((c, c, {"type": c}, None))
    runs = len(laws) * len(noise) * len(delay) * len(ticks) * seeds
    if runs > MAX_RUNS:
        raise RobustnessError(f"the grid has {runs} runs ({len(laws)} laws x {len(noise)} noise x {len(delay)} delay "
                              f"x {len(ticks)} ticks x {seeds} seeds), more than the {MAX_RUNS} one study holds")
    try:        # every run's record is kept in memory: refused before any run, not per run
        check_kept_rows(base.stop_time, base.step, "a larger --step or a shorter --stop-time")
    except SimulationConfigError as exc:
        raise RobustnessError(str(exc)) from None
    tasks = []
    for label, controller, params, dm in laws:
        make_controller(_resolved(params, base), base.setpoint)   # bad gains: one error now, not one per run
        for sigma in noise:
            for d in delay:
                for n in ticks:
                    for s in range(seeds):
                        tasks.append({"index": len(tasks), "law": label, "controller": controller, "params": params,
                                      "delta_min": dm, "noise": sigma, "delay": d, "encoder_ticks": n,
                                      "seed": seed + s, "plant": str(plant), "initial": list(base.initial),
                                      "setpoint": list(base.setpoint), "step": base.step,
                                      "stop_time": base.stop_time})
    return tasks


def _resolved(params: dict[str, Any], base: Scenario) -> dict[str, Any]:
    """The controller table with ``phase0 = "aligned"`` resolved for the base scenario's poses."""
    return controller_params(Scenario(initial=base.initial, setpoint=base.setpoint, controller=params))


def run_metrics(t: np.ndarray, x: np.ndarray, y: np.ndarray, theta: np.ndarray, v: np.ndarray, omega: np.ndarray,
                setpoint: Sequence[float], stop_time: float, completed: bool) -> dict[str, Any]:
    """The figures of one run (see the module docstring for the definitions); a run that did not
    complete has an infinite bound and no time to enter it."""
    e = np.hypot(x - setpoint[0], y - setpoint[1])
    eth = np.abs(wrapped_heading_error(theta, setpoint[2]))
    out = {"final_time_s": float(t[-1]), "peak_abs_v_m_s": float(np.max(np.abs(v))),
           "peak_abs_omega_rad_s": float(np.max(np.abs(omega)))}
    if not completed or not np.all(np.isfinite(e)):
        return out | {"final_position_error_m": math.inf, "final_heading_error_rad": math.inf,
                      "ultimate_bound_m": math.inf, "ultimate_heading_bound_rad": math.inf, "time_to_bound_s": None}
    tail = t >= 0.75 * stop_time - 1e-9
    b = float(np.max(e[tail]))
    above = np.nonzero(e > b)[0]
    t_b = float(t[above[-1] + 1]) if len(above) else float(t[0])
    return out | {"final_position_error_m": float(e[-1]), "final_heading_error_rad": float(eth[-1]),
                  "ultimate_bound_m": b, "ultimate_heading_bound_rad": float(np.max(eth[tail])), "time_to_bound_s": t_b}


def run_robustness_task(task: dict[str, Any]) -> dict[str, Any]:
    """One run of the grid in this process (the executor's unit of work, the plant reused); its record."""
    plant = worker_plant(task["plant"])
    base = Scenario(initial=tuple(task["initial"]), setpoint=tuple(task["setpoint"]), controller=task["params"])
    block = make_controller(_resolved(task["params"], base), base.setpoint)
    sensors = {"noise": (task["noise"], task["noise"]), "delay": task["delay"], "seed": task["seed"]}
    if task["encoder_ticks"] is not None:
        sensors |= {"encoder_ticks": task["encoder_ticks"]} | odometry_geometry(base, plant)
    cfg = SensorConfig(**sensors)
    if cfg.active:
        block = SensedBlock(block, cfg, task["step"])
    try:
        res = simulate(plant, block, stop_time=task["stop_time"], step=task["step"], initial_pose=task["initial"])
    except SimulationError as exc:
        res = exc.result
    m = run_metrics(res.time, res["x"], res["y"], res["theta"], res["v"], res["omega"], task["setpoint"],
                    task["stop_time"], res.status == "completed")
    return {k: task[k] for k in ("index", "law", "controller", "delta_min", "noise", "delay", "encoder_ticks", "seed")} \
        | {"status": res.status} | m


# ---------------------------------------------------------------------------------------------
# Aggregation
# ---------------------------------------------------------------------------------------------
def aggregate(runs: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per cell (law, noise, delay, ticks): median and max over its seeds of each figure,
    the number of diverged runs (``time_to_bound_s`` over the runs that completed only)."""
    cells: dict[tuple, list[dict[str, Any]]] = {}
    for r in sorted(runs, key=lambda r: r["index"]):
        cells.setdefault((r["law"], r["noise"], r["delay"], r["encoder_ticks"]), []).append(r)
    out = []
    for (law, sigma, d, n), rs in cells.items():
        row = {"law": law, "controller": rs[0]["controller"], "delta_min": rs[0]["delta_min"], "noise": sigma,
               "delay": d, "encoder_ticks": n, "seeds": len(rs),
               "diverged": sum(1 for r in rs if r["status"] != "completed")}
        for s in _STATS:
            vals = np.array([math.nan if r.get(s) is None else r[s] for r in rs], dtype=float)
            vals = vals[~np.isnan(vals)]
            row[f"{s}_median"] = float(np.median(vals)) if len(vals) else None
            row[f"{s}_max"] = float(np.max(vals)) if len(vals) else None
        out.append(row)
    return out


@dataclass
class RobustnessResult:
    """The runs (by index), the cells, the configuration and the files written."""

    config: dict[str, Any]
    runs: list[dict[str, Any]]
    cells: list[dict[str, Any]]
    wall_time_s: float
    files: dict[str, Path] = field(default_factory=dict)

    def cell(self, law: str, noise: float, delay: float = 0.0, encoder_ticks: int | None = None) -> dict[str, Any]:
        """The cell of ``law`` at these levels (:class:`RobustnessError` if the grid has none)."""
        for c in self.cells:
            if (c["law"], c["noise"], c["delay"], c["encoder_ticks"]) == (law, noise, delay, encoder_ticks):
                return c
        raise RobustnessError(f"the grid has no cell {law} at noise {noise:g}, delay {delay:g}, "
                              f"encoder ticks {encoder_ticks}")


# ---------------------------------------------------------------------------------------------
# Files
# ---------------------------------------------------------------------------------------------
def _cell_text(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("inf" if v > 0 else "-inf")
    return str(v)


def _write_csv(path: Path, columns: Sequence[str], rows: Sequence[dict[str, Any]]) -> Path:
    def write(f) -> None:
        w = csv.writer(f)
        w.writerow(columns)
        for r in rows:
            w.writerow([_cell_text(r.get(c)) for c in columns])
    return atomic_write_text(path, write)


def _fmt(v: Any, unit: str = "") -> str:
    if v is None:
        return "–"
    if isinstance(v, float) and not math.isfinite(v):
        return "diverged"
    return f"{v:.3g}{unit}"


def _levels_text(c: dict[str, Any]) -> str:
    ticks = "" if c["encoder_ticks"] is None else f", {c['encoder_ticks']} ticks"
    return f"{c['noise']:g} | {c['delay']:g}{ticks}"


def report(res: RobustnessResult) -> str:
    """``robustness.md``: the definitions, one table per law, the laws side by side (ultimate bound)."""
    cfg = res.config
    lines = [
        "# Robustness: the laws against sensor noise, delay and encoder odometry", "",
        f"Plant `{Path(cfg['plant']).name}`, from {cfg['initial']} to {cfg['setpoint']}, h = {cfg['step']:g} s, "
        f"T = {cfg['stop_time']:g} s; {cfg['seeds']} seed(s) per cell (sensor seeds {cfg['seed']}.."
        f"{cfg['seed'] + cfg['seeds'] - 1}, the same in every cell); {len(res.runs)} runs in {res.wall_time_s:.1f} s "
        f"on {cfg['executor']}.", "",
        "Dixon law's gains: " + ", ".join(f"{k} = {v}" for k, v in cfg.get("dixon_gains", {}).items()
                                          if k != "delta_min") + " (delta_min per law).", "",
        "Noise level σ: standard deviation of the Gaussian noise on x and y [m] and on θ [rad] (the same number). "
        "Delay D [s]: the controller sees the pose of D seconds ago.", "",
        "- **final error**: position error |p(T) − p_d| [m] and heading error |θ̃(T)| [rad] at the stop time;",
        "- **ultimate bound** b: the largest position error over the last quarter of the run, "
        "b = max over t in [3T/4, T] of |p(t) − p_d| [m] (a run that diverged: *diverged*); the heading "
        "bound b_θ likewise, the largest |θ̃| over the last quarter [rad];",
        "- **time to enter it** t_b: the first time after which the position error stays within b;",
        "- **peak |v|, |ω|**: the largest commands over the run.", "",
        "Each figure: median / max over the seeds.", "",
    ]
    head = ("| σ | D [s] | diverged | final pos. err. [m] | final heading err. [rad] | ultimate bound b [m] | "
            "heading bound b_θ [rad] | t_b [s] | peak abs(v) [m/s] | peak abs(ω) [rad/s] |")
    laws = list(dict.fromkeys(c["law"] for c in res.cells))
    for law in laws:
        lines += [f"## {law}", "", head, "|" + "---|" * 10]
        for c in (c for c in res.cells if c["law"] == law):
            mm = lambda s, u="": f"{_fmt(c[s + '_median'], u)} / {_fmt(c[s + '_max'], u)}"  # noqa: E731
            lines.append(f"| {_levels_text(c)} | {c['diverged']}/{c['seeds']} | {mm('final_position_error_m')} | "
                         f"{mm('final_heading_error_rad')} | {mm('ultimate_bound_m')} | "
                         f"{mm('ultimate_heading_bound_rad')} | {mm('time_to_bound_s')} | "
                         f"{mm('peak_abs_v_m_s')} | {mm('peak_abs_omega_rad_s')} |")
        lines.append("")
    keys = list(dict.fromkeys((c["noise"], c["delay"], c["encoder_ticks"]) for c in res.cells))
    both = lambda s: lambda c: f"{_fmt(c[s + '_median'])} / {_fmt(c[s + '_max'])}"  # noqa: E731
    for title, cell_text in (("ultimate bound b [m], median / max over the seeds", both("ultimate_bound_m")),
                             ("heading bound b_θ [rad], median / max over the seeds", both("ultimate_heading_bound_rad")),
                             ("peak abs(v) [m/s], max over the seeds", lambda c: _fmt(c["peak_abs_v_m_s_max"]))):
        lines += _side_by_side(res, laws, keys, title, cell_text)
    return "\n".join(lines).rstrip("\n") + "\n"


def _side_by_side(res: RobustnessResult, laws: Sequence[str], keys: Sequence[tuple], title: str,
                  cell_text: Callable[[dict[str, Any]], str]) -> list[str]:
    """A markdown table of one figure: a row per level, a column per law (empty where the grid has no cell)."""
    lines = [f"## The laws side by side: {title}", "", "| σ | D [s] | " + " | ".join(laws) + " |",
             "|---|---|" + "---|" * len(laws)]
    for key in keys:
        row = []
        for law in laws:
            try:
                row.append(cell_text(res.cell(law, *key)))
            except RobustnessError:
                row.append("")
        ticks = "" if key[2] is None else f", {key[2]} ticks"
        lines.append(f"| {key[0]:g} | {key[1]:g}{ticks} | " + " | ".join(row) + " |")
    return lines + [""]


def _level_text(axis: str, level) -> str:
    """A disturbance level as a title says it: ``no encoder (exact pose)`` rather than ``encoder_ticks = None``."""
    if axis == "encoder_ticks":
        return "no encoder (exact pose)" if level is None else f"encoder N = {level} ticks/rev"
    unit = {"noise": " [m, rad]", "delay": " s"}.get(axis, "")
    return f"{axis} = {level:g}{unit}" if is_number(level) else f"{axis} = {level}"


def _plot_axis(res: RobustnessResult, axis: str, path: Path) -> Path:
    """The ultimate bound against one disturbance (the others at their mildest level), log axes."""
    plt = agg_pyplot()
    import matplotlib.ticker

    cfg = res.config
    mild = {"noise": min(cfg["noise"]), "delay": min(cfg["delay"]),
            "encoder_ticks": None if None in cfg["encoder_ticks"] else max(cfg["encoder_ticks"])}
    label = {"noise": "noise level σ [m, rad]", "delay": "delay D [s]", "encoder_ticks": "encoder resolution 2π/N [rad]"}
    fig, ax = plt.subplots(figsize=(7.5, 5))
    finite = []
    for i, law in enumerate(dict.fromkeys(c["law"] for c in res.cells)):
        cells = [c for c in res.cells if c["law"] == law
                 and all(c[k] == mild[k] for k in mild if k != axis) and c[axis] is not None]
        if not cells:
            continue
        xs = np.array([2 * math.pi / c[axis] if axis == "encoder_ticks" else c[axis] for c in cells], dtype=float)
        med = np.array([c["ultimate_bound_m_median"] for c in cells], dtype=float)
        top = np.array([c["ultimate_bound_m_max"] for c in cells], dtype=float)
        order = np.argsort(xs)
        xs, med, top = xs[order], med[order], top[order]
        ok = np.isfinite(med)
        finite += list(med[ok]) + list(top[np.isfinite(top)])
        line, = ax.plot(xs[ok], med[ok], "-o", color=f"C{i}", label=law)
        ax.vlines(xs[ok & np.isfinite(top)], med[ok & np.isfinite(top)], top[ok & np.isfinite(top)],
                  color=f"C{i}", alpha=0.5)
        if (~ok).any():     # diverged (median over the seeds): a cross at the top edge
            ax.plot(xs[~ok], np.full((~ok).sum(), 0.97), "x", ms=9, mew=2, color=f"C{i}",
                    transform=ax.get_xaxis_transform(), clip_on=False)
        dm = cells[0]["delta_min"]
        if dm is not None and dm > 0:
            ax.axhline(dm, color=f"C{i}", ls=":", lw=1.2, label=f"δd floor δ_min = {dm:g} ({law})")
    diverged = [c["law"] for c in res.cells if c["diverged"] and all(c[k] == mild[k] for k in mild if k != axis)]
    positive = [x for x in (cfg[axis] if axis != "encoder_ticks" else [2 * math.pi / n for n in cfg[axis] if n])
                if x > 0]
    if positive and len(positive) < len([x for x in cfg[axis] if x is not None]):
        ax.set_xscale("symlog", linthresh=min(positive))     # the level 0 on the same axis, linear below it
    else:
        ax.set_xscale("log")
    grid = sorted({2 * math.pi / n if axis == "encoder_ticks" else float(n) for n in cfg[axis] if n is not None})
    ax.set_xticks(grid, [f"{x:.3g}" for x in grid])     # a tick at every level of the grid, and no other
    ax.xaxis.set_minor_locator(matplotlib.ticker.NullLocator())
    ax.set_yscale("log")
    ax.set_xlabel(label[axis])
    ax.set_ylabel("ultimate bound b = max position error over the last quarter [m]")
    others = ", ".join(_level_text(k, mild[k]) for k in mild if k != axis)
    title = f"ultimate bound against {axis} ({others}); line: median, bar: max over {cfg['seeds']} seeds"
    if diverged:
        title += f"; diverged in some seed (x at the top: the median diverged): {', '.join(dict.fromkeys(diverged))}"
    ax.set_title("\n".join(textwrap.wrap(title, 95)), fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return save_figure(fig, path)


def _write_outputs(res: RobustnessResult, out: Path, plots: bool) -> None:
    res.files["csv"] = _write_csv(out / "robustness.csv", CELL_COLUMNS, res.cells)
    res.files["markdown"] = atomic_write_text(out / "robustness.md", report(res))
    if plots:
        for axis in ("noise", "delay", "encoder_ticks"):       # a disturbance with one level has no curve
            if len([v for v in res.config[axis] if v is not None]) < 2:
                continue
            name = "encoder" if axis == "encoder_ticks" else axis
            res.files[f"bound_vs_{name}"] = _plot_axis(res, axis, out / f"bound_vs_{name}.png")


# ---------------------------------------------------------------------------------------------
# The study
# ---------------------------------------------------------------------------------------------
def robustness_study(
    out_dir: str | Path,
    *,
    plant: str | Path | None = None,
    controllers: Sequence[str] = ("dixon",),
    delta_mins: Sequence[float] | None = None,
    noise: Sequence[float] = DEFAULT_NOISE,
    delay: Sequence[float] = DEFAULT_DELAY,
    encoder_ticks: Sequence[int | None] = (None,),
    seeds: int = DEFAULT_SEEDS,
    seed: int = 0,
    stop_time: float = DEFAULT_STOP_TIME,
    step: float | None = None,
    dixon_gains: dict[str, float] | None = None,
    workers: int | None = None,
    dask_address: str | None = None,
    plots: bool = True,
    progress: Callable[[int, int], None] | None = None,
) -> RobustnessResult:
    """Run the grid (see the module docstring) and write its files into ``out_dir``.

    Parameters
    ----------
    out_dir : the output folder (created).
    plant : the plant FMU (default: the default scenario's, the project's ``Kinematic_ME3.fmu``).
    controllers : laws of the registry (``dixon`` and the baselines).
    delta_mins : ``delta_min`` values of the Dixon law, one law each (default: the default scenario's).
    noise, delay, encoder_ticks : the levels (``None`` in ``encoder_ticks``: the pose without odometry).
    seeds, seed : runs per cell and the first sensor seed.
    stop_time, step : the horizon ``T`` and the communication step [s] (default step: the default scenario's).
    dixon_gains : gains of the Dixon law replacing the default scenario's (e.g. ``{"k": 3.0}``).
    workers : processes (default the CPU count; 0: this process); ``dask_address``: a Dask scheduler
        or ``"local"`` (as :func:`orchestrate.studies.sweep.sweep`).
    progress : ``progress(done, total)`` after each run.

    Returns
    -------
    RobustnessResult
    """
    workers = check_workers(workers, dask_address, error=RobustnessError)
    base = default_scenario()
    over: dict[str, Any] = {"stop_time": stop_time} | ({"step": step} if step is not None else {})
    check_number(stop_time, "--stop-time [s]", low=0, low_open=True, error=RobustnessError)
    base = base.with_overrides(**over)
    if dixon_gains:
        base = base.with_overrides(**dict(dixon_gains))      # the [controller] table: the dixon law's gains
    whole_steps(base.stop_time, base.step, "--stop-time", error=RobustnessError)
    plant_path = resolve_plant(plant if plant is not None else base.plant_path())
    open_plant(plant_path).close()        # a file that is no usable FMU: one error before any run
    if delta_mins is None:
        delta_mins = (float(base.controller.get("delta_min", 1e-3)),)
    tasks = make_tasks(plant=plant_path, base=base, controllers=list(controllers), delta_mins=delta_mins,
                       noise=noise, delay=delay, encoder_ticks=encoder_ticks, seeds=seeds, seed=seed)
    with OutputFolder(out_dir, ROBUSTNESS_KINDS) as folder:    # locked; one set, committed at the end
        return _study_into(folder, tasks, base, plant_path, controllers, delta_mins, noise, delay, encoder_ticks,
                           seeds, seed, workers, dask_address, plots, progress)


def _study_into(folder: OutputFolder, tasks: list[dict[str, Any]], base: Scenario, plant_path: Path,
                controllers: Sequence[str], delta_mins: Sequence[float], noise: Sequence[float],
                delay: Sequence[float], encoder_ticks: Sequence[int | None], seeds: int, seed: int,
                workers: int, dask_address: str | None, plots: bool,
                progress: Callable[[int, int], None] | None) -> RobustnessResult:
    """Run the grid, write its files into the staging folder, commit them (``runs.csv`` alone, with the
    runs that finished, when a signal or an error stops the study)."""
    out, stage = folder.out, folder.staging
    records: dict[int, dict[str, Any]] = {}

    def on_done(rec: dict[str, Any]) -> None:
        if "law" not in rec:      # the executor's record of a run that raised (a bug) or whose worker died
            task = rec["task"] if "task" in rec else tasks[rec["index"]]
            rec = {k: task[k] for k in ("index", "law", "controller", "delta_min", "noise", "delay", "encoder_ticks",
                                        "seed")} | {"status": rec.get("status", "failed")} | run_metrics(
                np.zeros(1), np.full(1, np.nan), np.full(1, np.nan), np.zeros(1), np.zeros(1), np.zeros(1),
                task["setpoint"], task["stop_time"], False)
        records[rec["index"]] = rec
        if progress is not None:
            progress(len(records), len(tasks))

    t0 = time.perf_counter()
    executor = "none"
    complete = False
    try:
        executor = execute(tasks, run_robustness_task, on_done, workers=workers, dask_address=dask_address,
                           retries=1, error=RobustnessError)
        complete = True
    finally:
        runs = [records[i] for i in sorted(records)]
        _write_csv(stage / "runs.csv", ("index",) + RUN_COLUMNS, runs)    # also what finished before a signal
        if not complete:
            folder.commit()
    config = {"plant": str(plant_path), "initial": list(base.initial), "setpoint": list(base.setpoint),
              "step": base.step, "stop_time": base.stop_time, "controllers": list(controllers),
              "delta_mins": [float(d) for d in delta_mins], "noise": [float(v) for v in noise],
              "delay": [float(v) for v in delay], "encoder_ticks": list(encoder_ticks), "seeds": seeds, "seed": seed,
              "dixon_gains": {k: v for k, v in base.controller.items() if k != "type"},
              "executor": executor, "workers": workers}
    res = RobustnessResult(config, runs, aggregate(runs), time.perf_counter() - t0)
    res.files["runs"] = stage / "runs.csv"
    try:
        _write_outputs(res, stage, plots)
    finally:            # a figure that fails keeps the runs and the tables
        folder.commit()
    res.files = {k: out / p.relative_to(stage) for k, p in res.files.items()}
    return res
