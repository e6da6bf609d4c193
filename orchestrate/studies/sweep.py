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
``settling_hist.png`` and ``initial_poses.png`` (start poses coloured by settling time); written by
:mod:`orchestrate.studies.sweep_result`.
"""

from __future__ import annotations

import json
import math
import os
import socket
import time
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
from orchestrate.scenario.run import ensure_project_fmu
from orchestrate.scenario.scenario import PROJECT_FMU_DIR
from orchestrate.studies.benchmark_controllers import (CONTROLLER_TYPES, default_stop_time, make_controller_block,
                                                       run_metrics)
from orchestrate.studies.executors import check_workers, execute, plan, worker_plant
from orchestrate.results.summary import jsonable
from orchestrate.studies.sweep_result import SweepResult, settling_figure, write_json, write_outputs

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
# The sweep
# --------------------------------------------------------------------------------------------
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
            if rec is not None and rec.get("task") == jsonable(task) and rec.get("status") == "completed":
                records[task["index"]] = rec
                write_json(runs_dir / f"run_{task['index']:06d}.json", rec)    # part of the new set
    todo = [t for t in tasks if t["index"] not in records]

    def on_done(rec: dict[str, Any]) -> None:
        rec = jsonable(rec)  # the record in memory is the record on disk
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
            write_outputs(result, stage, plots=plots and len(records) == n)
        finally:        # a figure that fails keeps the runs
            folder.commit()
        result.files = {k: out / p.relative_to(stage) for k, p in result.files.items()}
    return result
