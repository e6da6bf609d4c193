"""Monte-Carlo sweeps of initial poses: many closed-loop runs in parallel, each result kept as it finishes.

    res = sweep(200, seed=1, out_dir="results/sweep")                # local processes
    res = sweep(200, seed=1, out_dir="results/sweep", dask_address="tcp://host:8786")
    res.converged_fraction, res.summary()["settling_time_s"]

    wmr-cosim sweep [--n N] [--seed S] [--out DIR] [--dask ADDRESS|local] [--workers W]

Poses. Run ``i`` draws its initial pose ``setpoint + U(-1, 1) * pose_box`` (and, with
``random_gains``, its gains) from its own generator ``default_rng(SeedSequence(seed).spawn(n)[i])``:
the same ``seed`` gives the same runs on any executor, and the first ``m`` runs of a sweep
of ``n > m`` are the runs of the sweep of ``m``.

Executors (:mod:`orchestrate.studies.executors`). By default a :class:`concurrent.futures.ProcessPoolExecutor` (spawned
processes; ``workers`` of them, default the CPU count; ``workers=0`` runs in this
process); with ``dask_address`` a Dask cluster (``"local"`` starts an embedded
``LocalCluster`` of ``workers`` single-threaded processes). Every run opens its own
plant (FMUs are not picklable, and fmpy's ``freeInstance`` unloads the library), so
workers share nothing; on a remote Dask cluster the workers must see the plant file
at the same path. Results travel back to this process, which writes
``runs/run_NNNNNN.json`` into the folder's staging folder the moment a run finishes, so a worker
that dies loses only the run it was doing.

The folder. ``out_dir`` is locked and written as one set, like a run's
(:mod:`orchestrate.results.outdir`): ``runs/``, ``runs.csv``, the plots and ``sweep.json`` (last)
replace the earlier sweep's files at the end -- also when a signal or an error ends the sweep --
so no stale run file of a larger or an earlier sweep stays beside them, and a second sweep into a
folder in use is refused naming the first. A sweep killed by SIGKILL leaves its finished runs in
``out_dir/.wmr-run-<pid>/runs/``; the next sweep into the folder removes that folder, and with
``resume`` first takes its finished runs.

A dead worker. Runs that were in flight when a worker process died are *suspects*.
Each is re-run on its own (one process, one run at a time, so a second death is
attributable) up to ``retries`` times (default once); a run that kills its worker
every time is reported with status ``failed: worker died ...`` and the others are kept.
On Dask the scheduler first re-schedules on its own (``allowed-failures``, set to 0 for
the embedded cluster; an external scheduler keeps its own setting, default 3) and
reports ``KilledWorker``, which makes the run a suspect as above.

Dixon's law runs with the default gains of :class:`~orchestrate.controllers.dixon.gains.DixonGains`
and, as in the default scenario, ``phase0 = "aligned"`` (:data:`ALIGNED`): each run's ``z_d(0)`` along
its own ``z(0)`` (:func:`~orchestrate.controllers.dixon.regulator.aligned_phase`, resolved per pose into
the run's task, so a record names the angle it ran with). A number for ``phase0`` in ``gains`` is used
as given for every pose. Why: with one fixed ``phase0 = 0`` the start-up commands from poses up to 2 m
and pi rad off are far beyond any robot (peak ``|v|`` median 6.8 m/s, max 67 m/s over seed 1's 200
runs); aligned per pose median 2.4 m/s, max 44 m/s (``benchmarks/sweep_peaks.py``). The law is not
scale invariant (its start-up command grows with the square of the distance, (14), (40)): runs started
within 1 m of the setpoint peak at a median 1.0 m/s (max 2.8), those 2-2.8 m away at 12 m/s (max 44),
so a sweep over the default box measures convergence, not what a small robot could follow
(``settling_hist.png`` sets the peaks against the default ``[limits]``). The default step suits these
gains (every one of 2 x 200 runs settles, seeds 1 and 2). With
``random_gains`` some draws command ``|omega|`` ~ 20 rad/s (``k w^2 / delta_d``, (14)-(16)) and
the zero-order-hold loop at h = 0.05 s can diverge (1 of 200 runs, seed 1: ``|omega| h`` ~ 1
rad, NaN after 4 s; the same run settles at h = 0.02 s): give a smaller ``step`` there.

Aggregates (``sweep.json``, ``runs.csv``): the fraction of runs that converged (settled
to 1 cm and 1° and stayed there, :func:`~orchestrate.results.result.settling_time`; heading
wrapped), the settling-time distribution, the worst cases; plots
``settling_hist.png`` and ``initial_poses.png`` (start poses coloured by settling time).
"""

from __future__ import annotations

import csv
import json
import math
import os
import socket
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from orchestrate.controllers.baselines.common import BASELINES, make_baseline
from orchestrate.controllers.dixon.gains import DixonGains
from orchestrate.checks import check_int, is_number
from orchestrate.controllers.dixon.regulator import aligned_phase
from orchestrate.cosim.master import check_kept_rows, simulate, SimulationConfigError, SimulationError
from orchestrate.errors import WmrCosimError, first_line
from orchestrate.plant.adapter import open_plant, PlantError
from orchestrate.results.outdir import STAGING_PREFIX, FileKinds, OutputFolder
from orchestrate.results.summary import status_word
from orchestrate.scenario.run import ensure_project_fmu
from orchestrate.scenario.scenario import PROJECT_FMU_DIR
from orchestrate.scenario.schema import DEFAULT_LIMITS
from orchestrate.studies.benchmark_controllers import (CONTROLLER_TYPES, default_stop_time, make_controller_block,
                                                       run_metrics)
from orchestrate.studies.executors import check_workers, execute, plan, worker_plant
from orchestrate.textfile import atomic_write_file, atomic_write_text
from orchestrate.results.signal_plot import agg_pyplot

__all__ = [
    "SweepError",
    "SweepResult",
    "DEFAULT_STEP",
    "DEFAULT_POSE_BOX",
    "MAX_RUNS",
    "ALIGNED",
    "make_tasks",
    "run_task",
    "sweep",
    "worker_plant",
    "write_json",
    "settling_figure",
]

#: Communication step of a sweep run [s]: coarse, and every run of Dixon's law still settles in the
#: 1 cm / 1° band. Its settling times differ from those at h = 0.01 s by a median 0.3 s, at most 3.5 s
#: over 30 poses: the last entry into the band is sensitive, the error creeps along the band's edge.
DEFAULT_STEP = 0.05

#: Half-widths of the box of initial poses about the setpoint: x, y [m], theta [rad].
DEFAULT_POSE_BOX = (2.0, 2.0, math.pi)

#: ``phase0`` given as this word: ``z_d(0)`` along each run's own ``z(0)`` (the default of a Dixon sweep,
#: as of the default scenario's ``[controller]`` table).
ALIGNED = "aligned"

#: Most runs of one sweep: its task list, records and ``runs/`` files are held whole (about 2 kB a run
#: in memory, one file each on disk); 100,000 runs of ~0.1 s are ~3 hours on one core.
MAX_RUNS = 100_000

#: The files of a sweep's folder (written as one set, ``sweep.json`` last: :mod:`orchestrate.results.outdir`).
SWEEP_KINDS = FileKinds((r"sweep\.json", r"runs\.csv", r"settling_hist\.png", r"initial_poses\.png",
                         r"runs/run_\d{6,}\.json"), last="sweep.json", folders=("runs",))

#: Fields of a run record that depend on where and how fast it ran, not on what it computed.
VOLATILE_FIELDS = ("wall_time_s", "worker", "attempts")


class SweepError(WmrCosimError, ValueError):
    """A sweep option is malformed."""


# --------------------------------------------------------------------------------------------
# Tasks: what one run is (plain data, picklable)
# --------------------------------------------------------------------------------------------
def _random_gains(rng: np.random.Generator, controller: str, base: dict[str, Any]) -> dict[str, float]:
    """Gains drawn for one run. Dixon: ``alpha1 ~ U(0.1, 0.3)``, ``k ~ U(2.2, 4) alpha1`` (so (29) and
    ``k > 2 alpha1`` hold), ``alpha0 ~ U(1, 3)``, ``phase0 ~ U(-pi, pi)``; baselines: each default gain
    times ``2^U(-1, 1)``."""
    if controller == "dixon":
        a1 = rng.uniform(0.1, 0.3)
        return base | {"alpha1": a1, "k": rng.uniform(2.2, 4.0) * a1, "alpha0": rng.uniform(1.0, 3.0),
                       "phase0": rng.uniform(-math.pi, math.pi)}

    defaults = make_baseline(controller).gains if controller in BASELINES else None
    names = list(defaults.__dataclass_fields__) if defaults is not None else []
    return base | {n: float(getattr(defaults, n)) * 2.0 ** rng.uniform(-1.0, 1.0) for n in names}


def dixon_phase_rule(controller: str, gains: dict[str, Any], random_gains: bool = False) -> tuple[dict[str, Any], bool]:
    """The gains of a sweep without the ``phase0`` rule, and whether each run aligns ``phase0`` to its pose.

    Parameters
    ----------
    controller : str
        The sweep's law: only Dixon's has a ``phase0`` (15).
    gains : dict
        The gains given (``phase0`` may be a number or :data:`ALIGNED`).
    random_gains : bool
        Whether each run draws its gains (then ``phase0`` is drawn too unless given).

    Returns
    -------
    base, aligned : dict, bool
        ``gains`` without ``phase0 = "aligned"``; True when ``phase0`` is ``"aligned"`` or, for a sweep of
        Dixon's law that neither gives nor draws it, left out (the default scenario's rule).
    """
    base = dict(gains)
    if controller != "dixon":
        return base, False
    if base.get("phase0") == ALIGNED:
        del base["phase0"]
        return base, True
    return base, "phase0" not in base and not random_gains


def _stop_time_for(controller: str, gains: dict[str, Any]) -> float:

    return default_stop_time(DixonGains(**gains) if controller == "dixon" else None)


def make_tasks(n: int, seed: int, *, controller: str = "dixon", gains: dict[str, Any] | None = None,
               random_gains: bool = False, plant: str | Path | None = None,
               setpoint: Sequence[float] = (0.0, 0.0, 0.0), pose_box: Sequence[float] = DEFAULT_POSE_BOX,
               step: float = DEFAULT_STEP, stop_time: float | None = None,
               integrator: str = "rk4", compiled: bool = False) -> list[dict[str, Any]]:
    """The ``n`` run descriptions of a sweep (see the module docstring for the random draws).

    ``stop_time=None`` uses :func:`~orchestrate.studies.benchmark_controllers.default_stop_time` of each
    run's Dixon gains (the defaults of :class:`~orchestrate.controllers.dixon.gains.DixonGains`, read now),
    rounded to a whole number of steps. ``compiled``: the Dixon regulator as its C kernel, which
    the master then runs on its native loop (same numbers; the task carries ``compiled: true``).
    """

    n = check_int(n, "number of runs", low=1, error=SweepError)
    if n > MAX_RUNS:
        raise SweepError(f"number of runs {n} is more than the {MAX_RUNS} one sweep holds (its tasks and "
                         f"records are kept whole): split it into sweeps with other seeds")
    seed = check_int(seed, "seed", low=0, error=SweepError)
    if controller not in CONTROLLER_TYPES:
        raise SweepError(f"unknown controller {controller!r}; known: {', '.join(CONTROLLER_TYPES)}")
    if compiled and controller != "dixon":
        raise SweepError(f"compiled applies to the dixon controller only, not {controller!r}")
    if not (is_number(step) and math.isfinite(step) and step > 0):
        raise SweepError(f"step must be a positive number of seconds, got {step!r}")
    if stop_time is not None and not (is_number(stop_time) and math.isfinite(stop_time) and stop_time >= step):
        raise SweepError(f"stop time must be a number of seconds >= the step, got {stop_time!r}")
    box = np.asarray(pose_box, dtype=float)
    sp = np.asarray(setpoint, dtype=float)
    if box.shape != (3,) or not np.all(np.isfinite(box)) or np.any(box < 0):
        raise SweepError(f"pose_box must be three non-negative half-widths (x, y, theta), got {list(pose_box)}")
    if sp.shape != (3,) or not np.all(np.isfinite(sp)):
        raise SweepError(f"setpoint must be three finite numbers, got {list(setpoint)}")
    plant_path = Path(plant) if plant is not None else PROJECT_FMU_DIR / "Kinematic_ME3.fmu"
    base, aligned = dixon_phase_rule(controller, dict(gains or {}), random_gains)
    make_controller_block(controller, base, tuple(sp))  # bad gain names/values fail here, once, with one line
    tasks = []
    for i, child in enumerate(np.random.SeedSequence(seed).spawn(n)):
        rng = np.random.default_rng(child)
        pose = sp + rng.uniform(-1.0, 1.0, 3) * box
        g = _random_gains(rng, controller, base) if random_gains else dict(base)
        if aligned:
            g["phase0"] = aligned_phase(pose, sp)
        t_end = float(stop_time) if stop_time is not None else _stop_time_for(controller, g)
        try:            # the record of every run is kept in memory: refused before any run, not per run
            check_kept_rows(t_end, step, "a larger --step or a shorter --stop-time")
        except SimulationConfigError as exc:
            raise SweepError(f"run {i}: {exc}") from None
        t_end = max(1, math.ceil(t_end / step - 1e-9)) * step
        tasks.append({"index": i, "seed": seed, "controller": controller, "gains": g,
                      "initial": [float(p) for p in pose], "setpoint": [float(p) for p in sp],
                      "plant": str(plant_path.resolve()), "step": float(step), "stop_time": float(t_end),
                      "integrator": integrator} | ({"compiled": True} if compiled else {}))
    return tasks


def run_task(task: dict[str, Any]) -> dict[str, Any]:
    """Run one task in this process (the plant reused from the previous run on the same FMU, reset);
    return its record (task, metrics, ``converged``).

    A run that stops early (:class:`~orchestrate.cosim.master.SimulationError`) is a record with its
    ``status``; any other exception propagates (and is recorded by the caller).
    """

    t0 = time.perf_counter()
    params = task["gains"] | ({"compiled": True} if task.get("compiled") else {})
    ctrl = make_controller_block(task["controller"], params, task["setpoint"])
    plant = worker_plant(task["plant"])
    try:
        res = simulate(plant, ctrl, stop_time=task["stop_time"], step=task["step"], initial_pose=task["initial"],
                       integrator=task.get("integrator", "rk4"), meta={"initial": task["initial"]})
    except SimulationError as exc:
        res = exc.result
    metrics = run_metrics(res, task["setpoint"])
    return {"index": task["index"], "task": task} | metrics | {
        "converged": metrics.get("settling_time_s") is not None and res.status == "completed",
        "wall_time_s": time.perf_counter() - t0,
        "worker": f"{socket.gethostname()}:{os.getpid()}",
    }


# --------------------------------------------------------------------------------------------
# Result
# --------------------------------------------------------------------------------------------
@dataclass
class SweepResult:
    """All run records (sorted by index), what ran them, and the files written."""

    config: dict[str, Any]
    runs: list[dict[str, Any]]
    wall_time_s: float
    files: dict[str, Path] = field(default_factory=dict)
    #: ``completed`` (every run was attempted), ``interrupted`` / ``terminated`` (a signal stopped the
    #: sweep; its workers ended) or ``failed: <reason>``.
    status: str = "completed"

    @property
    def n(self) -> int:
        return len(self.runs)

    @property
    def failed(self) -> list[dict[str, Any]]:
        """Runs that did not complete (worker died, exception, or the simulation stopped early)."""
        return [r for r in self.runs if r.get("status") != "completed"]

    @property
    def converged(self) -> list[dict[str, Any]]:
        return [r for r in self.runs if r.get("converged")]

    @property
    def converged_fraction(self) -> float:
        """Converged runs / all runs (failed runs count as not converged)."""
        return len(self.converged) / self.n if self.n else float("nan")

    @property
    def settling_times(self) -> np.ndarray:
        """Settling times [s] of the converged runs, in index order."""
        return np.array([r["settling_time_s"] for r in self.converged], dtype=float)

    @property
    def throughput(self) -> float:
        """Completed runs per second of wall time."""
        done = sum(1 for r in self.runs if r.get("status") == "completed")
        return done / self.wall_time_s if self.wall_time_s > 0 else float("nan")

    def worst(self, k: int = 5) -> list[dict[str, Any]]:
        """The ``k`` worst runs: not converged first, then by settling time, longest first."""
        key = lambda r: (bool(r.get("converged")), -(r.get("settling_time_s") or 0.0))  # noqa: E731
        return sorted(self.runs, key=key)[:k]

    def summary(self) -> dict[str, Any]:
        st = self.settling_times
        pct = (lambda q: float(np.percentile(st, q))) if len(st) else (lambda q: None)  # noqa: E731
        brief = lambda r: {"index": r["index"], "initial": r["task"]["initial"], "status": r.get("status"),  # noqa: E731
                           "converged": r.get("converged"), "settling_time_s": r.get("settling_time_s"),
                           "final_position_error_m": r.get("final_position_error_m"),
                           "final_heading_error_rad": r.get("final_heading_error_rad")}
        return {
            "status": status_word(self.status),
            "status_detail": self.status,
            "n": self.n,
            "completed": sum(1 for r in self.runs if r.get("status") == "completed"),
            "converged": len(self.converged),
            "converged_fraction": self.converged_fraction,
            "failed": [{"index": r["index"], "status": r.get("status")} for r in self.failed],
            "settling_time_s": {"min": pct(0), "median": pct(50), "mean": float(st.mean()) if len(st) else None,
                                "p90": pct(90), "p99": pct(99), "max": pct(100)},
            "worst": [brief(r) for r in self.worst()],
            "wall_time_s": self.wall_time_s,
            "throughput_runs_per_s": self.throughput,
            "config": self.config,
        }


# --------------------------------------------------------------------------------------------
# The sweep
# --------------------------------------------------------------------------------------------
def _plain(obj: Any) -> Any:
    """JSON-ready copy: numpy scalars to Python, non-finite floats to ``None``, paths to strings."""
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, Path):
        return str(obj)
    return obj


def write_json(path: Path, obj: Any) -> None:
    atomic_write_text(path, json.dumps(_plain(obj), indent=1) + "\n")   # a reader never sees half a file


def sweep(
    n: int,
    seed: int,
    out_dir: str | Path,
    workers: int | None = None,
    dask_address: str | None = None,
    random_gains: bool = False,
    *,
    controller: str = "dixon",
    gains: dict[str, Any] | None = None,
    plant: str | Path | None = None,
    setpoint: Sequence[float] = (0.0, 0.0, 0.0),
    pose_box: Sequence[float] = DEFAULT_POSE_BOX,
    step: float = DEFAULT_STEP,
    stop_time: float | None = None,
    retries: int = 1,
    resume: bool = False,
    plots: bool = True,
    compiled: bool = False,
    progress: Callable[[int, int], None] | None = None,
    run_function: Callable[[dict[str, Any]], dict[str, Any]] | None = None,
) -> SweepResult:
    """Run ``n`` closed-loop runs from random initial poses (``seed``) and aggregate them in ``out_dir``.

    ``workers``: processes (default ``os.cpu_count()``; 0 = in this process). ``dask_address``:
    a Dask scheduler address, or ``"local"`` for an embedded ``LocalCluster`` of ``workers``
    processes. ``random_gains``: draw each run's gains too. ``retries``: how many times a run
    whose worker died is re-run alone before it is reported failed. ``resume``: reuse the
    records in ``out_dir/runs`` whose task is unchanged. ``compiled``: the Dixon regulator as its
    C kernel on the master's native loop (identical records, see :mod:`orchestrate.cosim.native_loop`). ``run_function``: replaces
    :func:`run_task` (a picklable, module-level callable; a hook for tests).
    Returns the :class:`SweepResult`; the files are listed in the module docstring.
    """

    workers = check_workers(workers, dask_address, error=SweepError)
    retries = check_int(retries, "retries", low=0, error=SweepError)
    plant_path = Path(plant) if plant is not None else PROJECT_FMU_DIR / "Kinematic_ME3.fmu"
    plant_path = ensure_project_fmu(plant_path)
    if not plant_path.is_file():
        raise PlantError(f"plant FMU not found: {plant_path}")
    open_plant(plant_path).close()      # a file that is no usable FMU: one error before any run, not one per run
    tasks = make_tasks(n, seed, controller=controller, gains=gains, random_gains=random_gains, plant=plant_path,
                       setpoint=setpoint, pose_box=pose_box, step=step, stop_time=stop_time, compiled=compiled)
    out = Path(out_dir)
    salvaged: list[dict[str, Any]] = []

    def take_killed_runs(staging: Path) -> None:      # a sweep killed by SIGKILL: its finished runs, for resume
        salvaged.extend(_read_records(staging, sorted(p.relative_to(staging).as_posix()
                                                      for p in staging.glob("runs/run_*.json"))))

    def killed_note(staging: Path, where: Path) -> tuple[str, str]:
        pid = staging.name[len(STAGING_PREFIX):].split("-")[0]
        kept = f"; {len(salvaged)} of them kept for --resume" if resume else ""
        what = (f"{staging} was left by sweep {pid}, killed before it finished "
                f"({len(list(staging.glob('runs/run_*.json')))} finished runs in its runs/{kept})")
        try:
            earlier = json.loads((where / "sweep.json").read_text())
            last = (f"the last complete set in {where} is the earlier sweep's ({earlier.get('status')}, "
                    f"{earlier.get('completed')} of {earlier.get('n')} runs)")
        except (OSError, ValueError, AttributeError):
            last = f"{where} holds no complete set"
        return what, last

    folder = OutputFolder(out, SWEEP_KINDS, note=killed_note, on_stale=take_killed_runs if resume else None)
    with folder:        # locked; the files go to its staging folder and replace the earlier set at the end
        return _sweep_into(folder, tasks, n, resume, salvaged, run_function or run_task, progress,
                           workers, dask_address, retries, plots,
                           {"n": n, "seed": seed, "controller": controller, "compiled": compiled,
                            "gains": _recorded_gains(controller, dict(gains or {}), random_gains, tuple(setpoint)),
                            "random_gains": random_gains, "plant": str(plant_path),
                            "setpoint": list(map(float, setpoint)), "pose_box": list(map(float, pose_box)),
                            "step": step,
                            "stop_time": stop_time if stop_time is not None else "per run (default_stop_time)"})


def _recorded_gains(controller: str, gains: dict[str, Any], random_gains: bool, setpoint: tuple) -> dict[str, Any]:
    """``sweep.json``'s gains: :func:`resolved_gains`, with ``phase0 = "aligned"`` when each run aligns it."""
    base, aligned = dixon_phase_rule(controller, gains, random_gains)
    out = resolved_gains(make_controller_block(controller, base, setpoint), base)
    return out | {"phase0": ALIGNED} if aligned else out


def resolved_gains(block: Any, given: dict[str, Any]) -> dict[str, Any]:
    """The gains a sweep's law runs with: those ``given``, and the defaults it filled in (a law with a
    :class:`~orchestrate.controllers.dixon.gains.DixonGains` reports every field), so ``sweep.json``
    says which gains ran even when none were given."""
    g = getattr(block, "gains", None)
    if g is not None and hasattr(g, "__dataclass_fields__"):
        return {name: getattr(g, name) for name in g.__dataclass_fields__} | {k: v for k, v in given.items()
                                                                              if k not in g.__dataclass_fields__}
    return dict(given)


def _read_records(root: Path, rels: Sequence[str]) -> list[dict[str, Any]]:
    """The run records ``root/rel`` that read as JSON objects (a cut or foreign file is skipped)."""
    records = []
    for rel in rels:
        try:
            rec = json.loads((root / rel).read_text())
        except (OSError, ValueError, UnicodeDecodeError):
            continue
        if isinstance(rec, dict):
            records.append(rec)
    return records


def _sweep_into(folder: OutputFolder, tasks: list[dict[str, Any]], n: int, resume: bool,
                salvaged: list[dict[str, Any]], fn: Callable[[dict[str, Any]], dict[str, Any]],
                progress: Callable[[int, int], None] | None, workers: int, dask_address: str | None,
                retries: int, plots: bool, config: dict[str, Any]) -> SweepResult:
    """Run the tasks not resumed, each record written into the staging folder as it finishes; write
    the aggregates and commit the set (also when a signal or an error ends the sweep)."""
    out, stage = folder.out, folder.staging
    runs_dir = stage / "runs"
    runs_dir.mkdir()
    records: dict[int, dict[str, Any]] = {}
    if resume:      # the earlier set's records (those its record proves) and a killed sweep's
        earlier = [rel for rel in folder.earlier_files() if rel.startswith("runs/")]
        found = {rec.get("index"): rec for rec in _read_records(out, earlier) + salvaged}
        for task in tasks:
            rec = found.get(task["index"])
            if rec is not None and rec.get("task") == _plain(task) and rec.get("status") == "completed":
                records[task["index"]] = rec
                write_json(runs_dir / f"run_{task['index']:06d}.json", rec)    # part of the new set
    todo = [t for t in tasks if t["index"] not in records]

    def on_done(rec: dict[str, Any]) -> None:
        rec = _plain(rec)  # the record in memory is the record on disk
        records[rec["index"]] = rec
        write_json(runs_dir / f"run_{rec['index']:06d}.json", rec)
        if progress is not None:
            progress(len(records), n)

    executor = "none (all resumed)"
    status = "completed"
    t0 = time.perf_counter()
    try:
        if todo:
            executor = plan(len(todo), workers, dask_address, inline_single=False)   # named if interrupted
            executor = execute(todo, fn, on_done, workers=workers, dask_address=dask_address, retries=retries,
                               inline_single=False, error=SweepError)
    except KeyboardInterrupt as exc:        # SIGINT, SIGTERM, SIGHUP: the workers have ended; say so in sweep.json
        status = getattr(exc, "word", "interrupted")
        raise
    except BaseException as exc:
        status = f"failed: {first_line(exc)}"
        raise
    finally:
        wall = time.perf_counter() - t0
        config = config | {"executor": executor, "workers": workers, "resumed": n - len(todo)}
        result = SweepResult(config, [records[i] for i in sorted(records)], wall, status=status)
        try:
            _write_outputs(result, stage, plots=plots and len(records) == n)
        finally:        # a figure that fails keeps the runs
            folder.commit()
        result.files = {k: out / p.relative_to(stage) for k, p in result.files.items()}
    return result


def _write_outputs(res: SweepResult, out: Path, plots: bool) -> None:
    res.files["summary"] = out / "sweep.json"
    write_json(res.files["summary"], res.summary())
    cols = ["index", "x0", "y0", "theta0", "status", "converged", "settling_time_s", "final_position_error_m",
            "final_heading_error_rad", "peak_abs_v_m_s", "peak_abs_omega_rad_s", "control_energy", "path_length_m",
            "fitted_rate_1_s", "attempts"]
    res.files["runs"] = out / "runs.csv"
    with open(res.files["runs"], "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for r in res.runs:
            x0, y0, th0 = r["task"]["initial"]
            row = {"x0": x0, "y0": y0, "theta0": th0} | r
            w.writerow(["" if row.get(c) is None else row.get(c) for c in cols])
    if plots and res.n:
        res.files |= _plot_sweep(res, out)


def settling_figure(res: SweepResult):
    """``settling_hist.png``'s figure: the settling times, and peak ``|v|`` [m/s] and ``|omega|`` [rad/s]
    per run each on its own axes against the default ``[limits]`` (a peak equal to a limit is within it).

    Parameters
    ----------
    res : SweepResult
        The sweep's records.

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = agg_pyplot()

    st = res.settling_times
    fig, (ax, axv, axw) = plt.subplots(1, 3, figsize=(15, 4))
    if len(st):
        ax.hist(st, bins=min(40, max(5, len(st) // 5)), color="C0", alpha=0.8)
        ax.axvline(np.median(st), color="k", ls="--", lw=1, label=f"median {np.median(st):.3g} s")
        ax.legend()
    ax.set_xlabel("settling time to 1 cm and 1° [s]")
    ax.set_ylabel("runs")
    ax.set_title(f"{res.config['controller']}: {len(st)}/{res.n} converged ({100 * res.converged_fraction:.1f} %)")
    ax.grid(True, alpha=0.3)
    # m/s and rad/s on their own axes, each against the default [limits] of a run (what a small robot can do)
    for a, key, label, unit, limit, c in ((axv, "peak_abs_v_m_s", "peak |v|", "m/s", DEFAULT_LIMITS["v_max"], "C0"),
                                          (axw, "peak_abs_omega_rad_s", "peak |ω|", "rad/s", DEFAULT_LIMITS["omega_max"], "C1")):
        vals = np.array([r.get(key) for r in res.runs if r.get(key) is not None], dtype=float)
        vals = vals[np.isfinite(vals)]
        if vals.size:
            a.hist(vals, bins=min(40, max(5, vals.size // 5)), color=c, alpha=0.7)
            a.set_title(f"{label} per run: median {np.median(vals):.3g}, max {vals.max():.3g} {unit}; "
                        f"{int(np.sum(vals > limit))}/{vals.size} above {limit:g}", fontsize=9)
        else:
            a.set_title(f"{label} per run: no finite value", fontsize=9)
        a.axvline(limit, color="gray", ls="--", lw=1, label=f"default limit {limit:g} {unit}")
        a.set_xlabel(f"{label} over the run [{unit}]")
        a.set_ylabel("runs")
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8)
    fig.tight_layout()
    return fig


def _plot_sweep(res: SweepResult, out: Path) -> dict[str, Path]:
    plt = agg_pyplot()

    files = {}
    fig = settling_figure(res)
    files["settling_hist"] = out / "settling_hist.png"
    atomic_write_file(files["settling_hist"], lambda tmp: fig.savefig(tmp, dpi=100))
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7.5, 6.5))
    init = np.array([r["task"]["initial"] for r in res.runs])
    conv = np.array([bool(r.get("converged")) for r in res.runs])
    ts = np.array([r.get("settling_time_s") or np.nan for r in res.runs], dtype=float)
    if conv.any():
        q = ax.quiver(init[conv, 0], init[conv, 1], np.cos(init[conv, 2]), np.sin(init[conv, 2]), ts[conv],
                      cmap="viridis", angles="xy", width=0.004, scale=30)
        ax.scatter(init[conv, 0], init[conv, 1], c=ts[conv], cmap="viridis", s=12)
        fig.colorbar(q, ax=ax, label="settling time [s]")
    if (~conv).any():
        ax.scatter(init[~conv, 0], init[~conv, 1], marker="x", color="red", s=40, label="not converged / failed")
        ax.legend(loc="upper right", fontsize=8)
    sp = res.config["setpoint"]
    ax.plot(sp[0], sp[1], "*", color="C3", ms=14)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x0 [m]")
    ax.set_ylabel("y0 [m]")
    ax.set_title("initial poses (arrows: heading), coloured by settling time")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    files["initial_poses"] = out / "initial_poses.png"
    atomic_write_file(files["initial_poses"], lambda tmp: fig.savefig(tmp, dpi=100))
    plt.close(fig)
    return files


# --------------------------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------------------------
