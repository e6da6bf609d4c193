"""Co-simulation master: the only place where plant and controller meet.

    result = simulate(plant, controller, stop_time=20.0, step=1e-2, mode="sampled",
                      initial_pose=(-1.0, -1.0, 0.0))

Modes
-----
``sampled``
    Fixed communication step ``h``; the controller is evaluated at ``t_i = i·h`` and
    its commands are held (zero-order hold) over ``[t_i, t_i + h)``. A Model Exchange
    FMU is advanced between communication points by one of the integrators of
    :mod:`orchestrate.cosim.integrators` (``solver``): CVode (BDF, error-controlled, the
    default), DOP853 (error-controlled), or the fixed-step RK4 and Euler (one step of ``h``,
    no error control); a Co-Simulation FMU is stepped with ``doStep`` (its own integrator, to the
    ``relative_tolerance`` handed to it at initialization). The controller's own state (the
    oscillator phase) is advanced exactly over the step by ``controller.advance``. A stop time
    that is not a whole number of steps after the start ends with a shorter last step.
``continuous``
    The controller is evaluated inside the ODE right-hand side of a Model Exchange FMU
    (no hold) and the joint state is integrated by DOP853 to tight tolerance; results
    are read off the dense output at the communication points. This reproduces the
    continuous-time theorem of the paper.

Every signal is recorded at every communication point into a buffer allocated once.
On any failure (FMI error status, NaN/Inf, solver failure, Ctrl-C, SIGTERM) the rows computed
so far are kept: :class:`SimulationError` is raised with ``err.result`` holding them. When the
FMU ends the simulation (``terminateSimulation``) the last row is at that time, with the values
after the event there.
A run that makes no progress ends too: an error-controlled solver may take at most
:data:`MAX_SOLVER_STEPS` internal steps per communication step (a smooth closed loop takes
1-50; a stiff or exploding one, e.g. ``k = 1e12``, would need ~1e12), so such a run stops
within seconds with :class:`NoProgressError`. A failure that looks like divergence (a math
error, NaN/Inf, an FMI error status, no progress) is reported with the likely cause: in closed
loop the controller's gains and the step (and, with a fixed-step solver, the plant's stiffness);
open loop the solver and the step (:func:`~orchestrate.cosim.failures.failure_message`).
``simulate`` checks its arguments (:mod:`orchestrate.cosim.arguments`), chooses the loop (the Python loops of :mod:`orchestrate.cosim.loops`
or the C loop of :mod:`orchestrate.cosim.native_loop`) and maps the failures; it asks the controller
only what the block protocol of :mod:`orchestrate.controllers.block` lets it ask.
It returns a result and does nothing else: writing it to disk (also on failure)
is the caller's job (:func:`orchestrate.scenario.run.run_scenario`). A caller that wants the
rows while the run goes passes a ``sink`` (:class:`RecordSink`, e.g. the result store): it gets
every ``sink.chunk_rows`` rows as they are complete, and the rest before ``simulate`` returns or
raises. With ``keep=False`` the buffer is one chunk used as a ring, so the memory a run needs does
not depend on its stop time (the result then holds only the last row).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Callable, Protocol, Sequence

import numpy as np

from orchestrate.controllers.block import describe
from orchestrate.cosim.arguments import (LAWS_FOR_KIND, LOOPS, MODES, SimulationConfigError, check_arguments,
                                         grid_steps, pose_start_values, record_layout, resolve_solver,
                                         resolve_tolerances, run_grid, start_values_for)
from orchestrate.cosim.failures import failure_message
from orchestrate.cosim.integrators import FIXED_STEP, MAX_SOLVER_STEPS, NoProgressError, SolverError, resolve_tolerance
from orchestrate.cosim.integrators.factory import make_integrator
from orchestrate.cosim.loops import (Grid, run_continuous, run_open_loop, run_sampled_cs, run_sampled_me,
                                     terminated_row)
from orchestrate.cosim.native_loop import NativeBuildError, ensure_built, native_support, run_native
from orchestrate.cosim.record import Layout, RecordRows, record_buffer, record_rows
from orchestrate.errors import Interrupted, WmrCosimError, first_line
from orchestrate.plant.errors import PlantTerminated
from orchestrate.results.result import SimulationResult

__all__ = ["ControllerBlock", "RecordSink", "RecordRows", "record_buffer", "record_rows", "SimulationError", "SimulationInterrupted",
           "SimulationConfigError", "SolverError", "NoProgressError", "failure_message", "simulate", "MODES", "LOOPS",
           "MAX_SOLVER_STEPS", "MAX_KEPT_ROWS", "check_kept_rows", "pose_start_values", "LAWS_FOR_KIND"]

#: Wall time [s] a run with ``progress=True`` takes before its progress bar appears.
PROGRESS_DELAY = 2.0
#: Most rows a run keeps in memory (``keep=True``, the default): 10 million, 80 MB a column, so a
#: record of the plants' 10-40 columns stays under ~3 GB. A longer run streams its rows to a sink with
#: ``keep=False`` (the CLI's ``run`` does), bounded only by the scenario's ``MAX_ROWS``.
MAX_KEPT_ROWS = 10**7


class ControllerBlock(Protocol):
    """What the master needs of a controller: the required members of the block protocol
    (:mod:`orchestrate.controllers.block`, which also lists the optional ones)."""

    measured_roles: tuple[str, ...]
    command_names: tuple[str, ...]
    signal_names: tuple[str, ...]
    n_states: int

    def initial_state(self) -> np.ndarray: ...
    def signals(self, t: float, measured: np.ndarray, xc: np.ndarray, out: np.ndarray | None = None) -> np.ndarray: ...
    def derivative(self, t: float, measured: np.ndarray, xc: np.ndarray) -> np.ndarray: ...
    def advance(self, t: float, h: float, measured: np.ndarray, xc: np.ndarray) -> np.ndarray: ...


class RecordSink(Protocol):
    """Where :func:`simulate` hands the record's rows while it runs (e.g. ``ResultStore``).

    Two optional members let a sink see the rows before they are handed over (the proxy of an
    isolated run, :mod:`orchestrate.cosim.isolated`, whose parent process reads them after a crash):
    ``record_buffer(rows, cols)`` returns the array the record is written into (NaN-filled), and
    ``live``, a writable buffer of int64 slots, is kept at the rows complete (slot 0) and, by the
    native loop, at the FMI function being called (slot 1; :func:`~orchestrate.cosim.native_loop.run_native`).
    """

    chunk_rows: int

    def start(self, names: Sequence[str], meta: dict[str, Any], expected_rows: int) -> None: ...
    def write(self, rows: np.ndarray) -> None: ...


class SimulationError(WmrCosimError, RuntimeError):
    """A run stopped early; ``result`` holds every row computed before the failure."""

    def __init__(self, message: str, result: SimulationResult):
        super().__init__(message)
        self.result = result


class SimulationInterrupted(SimulationError, Interrupted):
    """The run was stopped by SIGINT (Ctrl-C), SIGTERM or SIGHUP (``signum``); ``result`` holds the rows so far."""

    def __init__(self, message: str, result: SimulationResult, signum: int = Interrupted.signum):
        super().__init__(message, result)
        self.signum = signum


def _plant_note(plant) -> str | None:
    """Why the plant itself (its events or variable types) keeps a run off the native loop, or None."""
    blocker = getattr(plant, "native_blocker", None)
    note = blocker() if blocker is not None else None
    if note is None and plant.kind == "ME" and getattr(plant, "needs_completed_step", False):
        note = "the FMU needs completedIntegratorStep, which may ask for step events (the native loop does not handle them)"
    return note


def _choose_loop(loop: str, plant, controller, integrator: str, mode: str) -> str:
    """``"native"`` or ``"python"`` for the requested ``loop``; SimulationConfigError if native cannot run the pair."""
    if loop == "python":
        return loop
    if loop == "auto" and _plant_note(plant) is not None:
        return "python"         # the plant's events or types (or a step event it may ask for) keep it off the C loop
    reason = native_support(plant, controller, integrator, mode)
    if reason is None:
        try:
            ensure_built()      # gcc at first use; a failure sends "auto" to the Python loop
            return "native"
        except NativeBuildError as exc:
            reason = str(exc)
    if loop == "native":
        raise SimulationConfigError(f"loop 'native' is not available: {reason}")
    return "python"


def check_kept_rows(span: float, step: float, hint: str = "a larger step, a shorter run, or a sink with "
                                                             "keep=False") -> int:
    """The rows a run of ``span`` seconds at ``step`` records (the start row included), refused with one
    line naming that number and :data:`MAX_KEPT_ROWS` when the record would not fit in memory.

    Parameters
    ----------
    span, step : float
        The run's length and its communication (output) step [s], both positive and finite.
    hint : str
        What the caller can change, ending the message.

    Returns
    -------
    int
        The number of rows.

    Raises
    ------
    SimulationConfigError
        ``<span> s at a step of <step> s is <rows> rows; at most <MAX_KEPT_ROWS> are kept in memory: <hint>``;
        also for a step that is not > 0 or a span that is not >= 0 (NaN included).
    """
    if not (step > 0 and span >= 0):            # also NaN; a step of 0 would divide by zero below
        raise SimulationConfigError(f"a record needs a step > 0 and a span >= 0, got {span:g} s at a step of "
                                    f"{step:g} s")
    ratio = span / step
    if not ratio <= MAX_KEPT_ROWS - 1:          # also NaN; before ceil, which overflows on inf
        raise SimulationConfigError(f"{span:g} s at a step of {step:g} s is {ratio + 1:.4g} rows; at most "
                                    f"{MAX_KEPT_ROWS:g} rows are kept in memory: {hint}")
    return grid_steps(span, step)[0] + 1


def simulate(
    plant,
    controller: ControllerBlock,
    *,
    stop_time: float,
    step: float,
    mode: str = "sampled",
    initial_pose: Sequence[float] | None = None,
    start_values: dict[str, float] | None = None,
    solver: str | None = None,
    relative_tolerance: float | None = None,
    integrator: str | None = None,
    rtol: float = 1e-10,
    atol: float = 1e-12,
    progress: bool | Callable[[float], None] = False,
    meta: dict[str, Any] | None = None,
    loop: str = "auto",
    sink: RecordSink | None = None,
    keep: bool = True,
    start_time: float = 0.0,
) -> SimulationResult:
    """Run ``controller`` in closed loop with ``plant`` from ``start_time`` (default 0) to ``stop_time`` (s).

    Parameters
    ----------
    plant : :class:`orchestrate.plant.adapter.Plant` (or an object with the same methods).
    controller : a :class:`ControllerBlock`, e.g. ``DixonRegulator``.
    stop_time, step : end time and communication step ``h`` (s); a span that is not a whole number of
        steps ends with a shorter last step.
    mode : ``"sampled"`` or ``"continuous"`` (Model Exchange only); see the module docstring.
    initial_pose : ``(x, y, theta)`` in m, m, rad, set as start values of the pose variables.
    start_values : further start values by FMU variable name (parameters, states).
    solver : the integrator of a Model Exchange plant in sampled mode, one of
        :data:`~orchestrate.cosim.integrators.SOLVERS`: ``"cvode"`` (default: BDF, error-controlled),
        ``"dop853"`` (error-controlled), ``"rk4"`` or ``"euler"`` (one fixed step of ``h``, no error
        control). Continuous mode integrates the joint state with DOP853 (``solver`` None or ``"dop853"``).
    relative_tolerance : of ``cvode``/``dop853``, and handed to a Co-Simulation FMU at initialization
        for its own integrator; default: the FMU's default-experiment tolerance, else 1e-5 (fmpy's).
        In continuous mode it replaces ``rtol`` (and ``atol`` becomes 1e-2 of it).
    integrator : the former name of ``solver`` (``"rk4"`` or ``"dop853"``); ``solver`` wins.
    rtol, atol : tolerances of the continuous mode.
    progress : ``True`` for a tqdm bar shown after 2 s, or a callable receiving the simulated time.
    loop : ``"python"``, ``"native"`` (the same loop in C, :mod:`orchestrate.cosim.native_loop`: a
        ``CompiledDixonRegulator`` in sampled mode with ``rk4`` or a Co-Simulation plant; the record
        is bit-identical) or ``"auto"`` (native when it can run the pair, else Python).
    start_time : time [s] of the first row (the native loop starts at 0 only).
    meta : entries for the result's metadata (``summary.json``); the run's own (mode, step, plant, ...) win.
    sink : a :class:`RecordSink` that receives the rows in chunks of ``sink.chunk_rows`` while the run goes
        (``sink.start`` first, with the column names and meta); its exceptions end the run as failures.
    keep : keep the whole record in the result (default). ``False`` (needs a ``sink``): a buffer of one
        chunk, reused; the result then holds the last row only and the sink has them all.

    Returns
    -------
    SimulationResult
        The record (``status == "completed"``, or ``"terminated by the FMU at t = ..."``); on a failure
        :class:`SimulationError` carries it instead.
    """
    run = _prepare(plant, controller, mode=mode, start_time=start_time, stop_time=stop_time, step=step,
                   solver=solver if solver is not None else integrator, relative_tolerance=relative_tolerance,
                   rtol=rtol, atol=atol, loop=loop, sink=sink, keep=keep, meta=meta, start_values=start_values,
                   initial_pose=initial_pose)
    _start_record(run, sink, progress, stop_time)
    try:
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):   # non-finite values are checked
            _initialize(plant, run, start_time)
            _run_loop(plant, controller, run)
    except PlantTerminated as exc:          # the FMU ended the simulation: not a failure
        return run.result(f"terminated by the FMU at t = {exc.time:.6g} s")
    except SimulationConfigError:
        raise
    except KeyboardInterrupt as exc:   # Ctrl-C, or SIGTERM/SIGHUP as orchestrate.errors.SignalReceived
        raise _interrupted(exc, run) from None
    except Exception as exc:  # FMI error status, PlantError, NaN/Inf, solver failure, a bug
        raise _failed(exc, run, controller, plant.kind) from exc
    finally:
        run.done.close()
        plant.close()
    return run.result("completed")


@dataclass
class _Run:
    """One run as :func:`simulate` prepared it: the record's layout, grid and buffer, the metadata, the
    loop and the solver with its tolerances, the start values; ``done`` once the rows are counted."""

    lay: Layout
    grid: Grid
    data: np.ndarray
    meta: dict[str, Any]
    keep: bool
    loop: str
    mode: str
    solver: str
    relative_tolerance: float | None
    rtol: float
    atol: float
    start_values: dict[str, float]
    done: RecordRows | None = None

    def result(self, status: str) -> SimulationResult:
        """The run's result once its rows are flushed to the sink: the record (a view of ``data``, no
        second copy), or with ``keep=False`` its last row only."""
        done, data = self.done, self.data
        done.flush()
        if self.keep:
            return SimulationResult(self.lay.names, data[:done.n], self.meta, status)
        last = (done.n - 1) % len(data)
        return SimulationResult(self.lay.names, data[last:last + 1].copy() if done.n else data[:0].copy(),
                                self.meta, status)

    def last_time(self) -> float:
        """The time of the last complete row (0 before the first)."""
        return self.data[(self.done.n - 1) % len(self.data), 0] if self.done.n else 0.0


def _prepare(plant, controller, *, mode: str, start_time: float, stop_time: float, step: float,
             solver: str | None, relative_tolerance: float | None, rtol: float, atol: float, loop: str,
             sink: RecordSink | None, keep: bool, meta: dict[str, Any] | None,
             start_values: dict[str, float] | None, initial_pose: Sequence[float] | None) -> _Run:
    """:func:`simulate`'s arguments checked (:mod:`orchestrate.cosim.arguments`), the loop chosen, the
    record's buffer allocated and the metadata written: everything before the plant is initialized."""
    span = check_arguments(plant, controller, mode, start_time, stop_time, step, loop=loop, keep=keep, sink=sink)
    solver = resolve_solver(solver, mode)
    relative_tolerance, rtol, atol = resolve_tolerances(relative_tolerance, mode, rtol, atol)
    if keep:
        check_kept_rows(span, step)
    lay, grid = record_layout(plant, controller), run_grid(start_time, stop_time, step)
    requested, loop = loop, _loop_for(loop, plant, controller, solver, mode, grid)
    data = record_buffer(sink, grid.n + 1 if keep else min(grid.n + 1, sink.chunk_rows), len(lay.names))
    meta = _run_meta(meta, plant, controller, mode=mode, step=step, stop_time=stop_time, solver=solver, loop=loop,
                     requested=requested, rtol=rtol, relative_tolerance=relative_tolerance)
    sv = start_values_for(plant, start_values, initial_pose)
    return _Run(lay, grid, data, meta, keep, loop, mode, solver, relative_tolerance, rtol, atol, sv)


def _start_record(run: _Run, sink: RecordSink | None, progress: bool | Callable[[float], None],
                  stop_time: float) -> None:
    """The record started: the sink told its columns, the metadata and the rows to come; the rows counted
    as they complete (``run.done``, which also drives the progress bar)."""
    if sink is not None:
        sink.start(run.lay.names, run.meta, run.grid.n + 1)
    run.done = record_rows(_progress(progress, stop_time), run.data, sink)


def _initialize(plant, run: _Run, start_time: float) -> None:
    """The plant initialized at ``start_time`` with the run's start values (and its relative tolerance,
    when one is given, for a Co-Simulation FMU's own integrator)."""
    plant.initialize(run.start_values, start_time=start_time,
                     **({"tolerance": run.relative_tolerance} if run.relative_tolerance is not None else {}))


def _interrupted(exc: KeyboardInterrupt, run: _Run) -> SimulationInterrupted:
    """The error of a run stopped by Ctrl-C, SIGTERM or SIGHUP (``exc``), with the rows so far."""
    t, word = run.last_time(), getattr(exc, "word", "interrupted")
    return SimulationInterrupted(f"{word} at t = {t:.6g} s; {run.done.n} rows kept",
                                 run.result(f"{word} at t = {t:.6g} s"), getattr(exc, "signum", Interrupted.signum))


def _failed(exc: Exception, run: _Run, controller, plant_kind: str) -> SimulationError:
    """The error of a run that ``exc`` ended, with the rows so far: :func:`failure_message`, then the
    block's own ``failure_note``."""
    solver = run.solver if plant_kind == "ME" else None
    msg = failure_message(exc, run.meta.get("gains"), run.grid.h, run.last_time(),
                          open_loop=not controller.measured_roles, solver=solver)
    note = getattr(controller, "failure_note", None)     # the block's own part of the likely cause
    msg = f"{msg}; {note}" if note and msg != first_line(exc) else msg
    return SimulationError(msg, run.result(f"failed: {msg}"))


def _loop_for(loop: str, plant, controller, solver: str, mode: str, grid: Grid) -> str:
    """The loop that runs (``"native"`` or ``"python"``) for the requested ``loop`` on ``grid``."""
    loop = "python" if (grid.t0 != 0 or not grid.uniform) and loop == "auto" else loop
    if grid.t0 != 0 and loop == "native":
        raise SimulationConfigError("loop 'native' is not available: the native loop starts at t = 0 only")
    if not grid.uniform and loop == "native":
        raise SimulationConfigError(f"loop 'native' is not available: the stop time {grid.stop:g} is not a whole "
                                    f"number of steps {grid.h:g} after {grid.t0:g}")
    return _choose_loop(loop, plant, controller, solver, mode)


def _run_meta(meta: dict[str, Any] | None, plant, controller, *, mode: str, step: float, stop_time: float,
              solver: str, loop: str, requested: str, rtol: float, relative_tolerance: float | None) -> dict[str, Any]:
    """The run's metadata: the caller's ``meta``, then mode, times, plant, solver and loop (with the note
    of why an ``auto`` run is on the Python loop), then the block's own account (:func:`describe`)."""
    me = plant.kind == "ME"
    meta = dict(meta or {}) | {"mode": mode, "step": step, "stop_time": stop_time,
                               "plant": str(plant.path), "plant_interface": plant.kind,
                               "fmi_version": plant.fmi_version, "integrator": solver if me else "doStep",
                               "solver": solver if me else "doStep (the FMU's own)",
                               "error_controlled": (solver not in FIXED_STEP) if me else None,
                               "loop": loop}
    if me:
        meta["relative_tolerance"] = (rtol if mode == "continuous" else None if solver in FIXED_STEP else
                                      resolve_tolerance(plant.model_description, relative_tolerance))
    else:
        meta["relative_tolerance"] = relative_tolerance     # None: the FMU's own default
    if requested == "auto" and loop == "python" and (note := _plant_note(plant)) is not None:
        meta["loop_note"] = note             # the native loop was possible but for the plant
    elif requested == "auto" and loop == "python" and (note := getattr(controller, "loop_note", None)):
        meta["loop_note"] = note             # the block's own reason (a sensor is not dropped for speed)
    for key, value in describe(controller).items():     # name, setpoint, gains: the block's own account
        meta.setdefault(key, value)
    return meta


def _run_loop(plant, controller, run: _Run) -> None:
    """Run the chosen loop on the initialized ``plant`` (:mod:`orchestrate.cosim.loops`, or the C loop of
    :mod:`orchestrate.cosim.native_loop`); the integrator's statistics go into ``run.meta``."""
    lay, data, grid, done, meta, loop = run.lay, run.data, run.grid, run.done, run.meta, run.loop
    if loop == "native" and (blocker := plant.native_blocker()) is not None:
        loop = meta["loop"] = "python"          # known only now: a time event announced at initialization
        meta["loop_note"] = blocker
    if loop == "native":
        cap = len(data)

        def terminated(rows: int, t_end: float, xc: np.ndarray) -> None:
            prev = data[(rows - 1) % cap]
            meas = prev[1:1 + lay.n_out][lay.meas_idx].copy()
            terminated_row(plant, controller, lay, data, rows, t_end, done, prev[0], xc, meas)
        run_native(plant, controller, lay, data, grid.h, grid.n, done.rows_done, on_terminate=terminated,
                   live=done.live)
        return
    if run.mode == "continuous":
        run_continuous(plant, controller, lay, data, grid, run.rtol, run.atol, done)
        return
    me = plant.kind == "ME"
    integ = make_integrator(run.solver, plant, run.relative_tolerance) if me else None
    runner = run_open_loop if not controller.measured_roles else run_sampled_me if me else run_sampled_cs
    try:
        runner(plant, controller, lay, data, grid, integ, done)
    finally:
        if integ is not None and hasattr(integ, "describe"):
            meta.update({k: v for k, v in integ.describe().items() if k == "solver_statistics"})
        if hasattr(integ, "free"):
            integ.free()


def _progress(progress, stop_time: float):
    if callable(progress):
        return lambda t: None if t is None else progress(t)
    if not progress:
        return None
    started = time.time()             # tqdm's clock
    bar = None

    def tick(t):
        nonlocal bar
        if t is None:
            if bar is not None:
                bar.close()
        elif bar is not None:
            bar.update(float(t) - bar.n)
        elif time.time() - started >= PROGRESS_DELAY:
            # tqdm only now: its import (~0.05 s, it looks up its installed version) is not paid by
            # the runs shorter than the delay, which never show a bar
            from tqdm import tqdm

            # disable=None: no bar when stderr is not a terminal (CI logs); its clock and delay start
            # with the run (the delay is over, so the update below draws it)
            bar = tqdm(total=round(stop_time, 6), unit="s", delay=PROGRESS_DELAY, leave=False, disable=None,
                       bar_format="{l_bar}{bar}| t={n:.2f}/{total:.2f} s [{elapsed}<{remaining}]")
            bar.start_t = bar.last_print_t = started
            bar.update(float(t))
    return tick


