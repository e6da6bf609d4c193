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
open loop the solver and the step.
``simulate`` checks its arguments, chooses the loop (the Python loops of :mod:`orchestrate.cosim.loops`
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

import math
import time
from dataclasses import asdict, is_dataclass
from typing import Any, Callable, Mapping, Protocol, Sequence

import numpy as np
from fmpy.fmi1 import FMICallException

from orchestrate.checks import check_members, is_number, step_count
from orchestrate.controllers.block import describe
from orchestrate.cosim.integrators import (DEFAULT_SOLVER, FIXED_STEP, MAX_SOLVER_STEPS, NoProgressError,
                                           SolverError, resolve_tolerance, solver_name)
from orchestrate.cosim.integrators.factory import make_integrator
from orchestrate.cosim.loops import (Grid, run_continuous, run_open_loop, run_sampled_cs, run_sampled_me,
                                     terminated_row)
from orchestrate.cosim.native_loop import NativeBuildError, ensure_built, native_support, run_native
from orchestrate.cosim.record import Layout, RecordRows, column_index, record_buffer, record_rows
from orchestrate.errors import Interrupted, WmrCosimError, first_line
from orchestrate.plant.errors import PlantTerminated
from orchestrate.results.result import SimulationResult

__all__ = ["ControllerBlock", "RecordSink", "RecordRows", "record_buffer", "record_rows", "SimulationError", "SimulationInterrupted",
           "SimulationConfigError", "SolverError", "NoProgressError", "failure_message", "simulate", "MODES", "LOOPS",
           "MAX_SOLVER_STEPS", "MAX_KEPT_ROWS", "check_kept_rows", "pose_start_values"]

MODES = ("sampled", "continuous")
LOOPS = ("auto", "python", "native")
#: Wall time [s] a run with ``progress=True`` takes before its progress bar appears.
PROGRESS_DELAY = 2.0
POSE_ROLES = ("x", "y", "theta")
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


class SimulationConfigError(WmrCosimError, ValueError):
    """The arguments of :func:`simulate` do not describe a run (mode, times, loop, roles, initial pose)."""



def failure_message(exc: BaseException, gains: Any, step: float, t: float, *, open_loop: bool = False,
                    solver: str | None = None) -> str:
    """The one-line message of a run failure; for one that looks like divergence, with its likely cause.

    A math error of the law (``math domain error``, ``math range error``, a division by zero),
    NaN/Inf, a solver failure or no progress (:class:`SolverError`), or an FMI error status of
    the plant's ``doStep`` is what a closed loop that is too stiff for its step, or unstable,
    produces; the message then names the likely cause. Open loop (no controller) the cause is the
    plant and its integration: the solver and the step, never a controller's gains.

    Parameters
    ----------
    exc : BaseException
        What ended the run.
    gains : dataclass instance, mapping or None
        The controller's gains (e.g. :class:`~orchestrate.controllers.dixon.gains.DixonGains`, or the
        ``gains`` a block's ``describe()`` reports); its numeric entries are named in the message.
    step : float
        The communication step h [s].
    t : float
        The time of the last row recorded [s].
    open_loop : bool
        The run has no controller (inputs from a table, ``wmr-cosim simulate``).
    solver : str or None
        The integrator of a Model Exchange plant (``"cvode"``, ``"rk4"``, ...); None for Co-Simulation.

    Returns
    -------
    str
        ``exc``'s first line, or ``the closed loop diverged or stalled after t = ... (<first line>);
        likely cause: ...``, or for an open-loop run ``the FMU's simulation failed after t = ...
        (<first line>); likely cause: ...``.
    """
    msg = first_line(exc)
    math_error = isinstance(exc, ArithmeticError) or (isinstance(exc, ValueError) and msg.startswith("math "))
    step_failed = isinstance(exc, FMICallException) and "dostep" in msg.lower()
    if not (math_error or step_failed):
        return msg
    fixed = solver in FIXED_STEP
    if open_loop:
        if fixed:
            cause = (f"the fixed-step {solver} at h = {step:g} s is unstable or inaccurate for this plant (a stiff "
                     f"plant needs a far smaller step): try --solver cvode or a smaller --output-interval")
        elif solver is None:
            cause = (f"the FMU's own integrator could not take the step h = {step:g} s: try a smaller "
                     f"--output-interval or a tighter --relative-tolerance")
        else:
            cause = (f"the plant is stiff, discontinuous or unstable beyond what {solver} resolves: check the "
                     f"inputs and start values, try a tighter --relative-tolerance or --solver cvode")
        return f"the FMU's simulation failed after t = {t:.6g} s ({msg}); likely cause: {cause}"
    values = asdict(gains) if is_dataclass(gains) else dict(gains) if isinstance(gains, Mapping) else None
    if values:
        named = "gains (" + ", ".join(f"{k}={v:.3g}" for k, v in values.items()
                                      if is_number(v)) + ")"
    else:
        named = "controller's gains"
    also = (f"; or the plant is too stiff for the fixed-step {solver} at this step: try solver = cvode"
            if fixed else "")
    return (f"the closed loop diverged or stalled after t = {t:.6g} s ({msg}); likely cause: the {named} "
            f"are too large or badly conditioned for the step h = {step:g} s: try smaller gains or a smaller step"
            f"{also}")



#: The laws whose commands each plant kind takes (class, and the scenario's ``[controller] type``).
LAWS_FOR_KIND = {
    "kinematic": "DixonRegulator (type dixon) or a baseline (aicardi, samson, ...)",
    "rigid_body": "BacksteppingController (type backstepping)",
    "motor_driven": "VoltageBacksteppingController (type backstepping-voltage) or "
                    "BacksteppingCurrentController (type backstepping-current)",
}


def _layout(plant, controller) -> Layout:
    out_roles = tuple(plant.output_roles)
    missing = [r for r in controller.measured_roles if r not in out_roles]
    if missing:
        raise SimulationConfigError(f"plant {plant.path.name} has no output for role(s) {', '.join(missing)} "
                                    f"that the controller measures")
    cmds = tuple(controller.command_names)
    if set(cmds) != set(plant.input_roles):
        raise SimulationConfigError(f"controller commands ({', '.join(cmds)}) do not match the plant's inputs "
                                    f"({', '.join(plant.input_roles)}): a {plant.interface.kind} plant takes "
                                    f"{LAWS_FOR_KIND.get(plant.interface.kind, 'a law with those commands')}")
    sig = tuple(s if s not in out_roles else f"{s}_cmd" for s in controller.signal_names)
    return Layout(
        names=("time",) + out_roles + sig,
        meas_idx=column_index([out_roles.index(r) for r in controller.measured_roles]),
        cmd_perm=column_index([cmds.index(r) for r in plant.input_roles]),
        n_out=len(out_roles),
        n_sig=len(sig),
    )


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


def pose_start_values(plant, pose: Sequence[float] | None) -> dict[str, float]:
    if pose is None:
        return {}
    if len(pose) != 3 or not all(math.isfinite(float(p)) for p in pose):
        raise SimulationConfigError(f"initial pose must be three finite numbers x y theta, got {list(pose)}")
    maps = {m.role: m for m in plant.interface.outputs}
    variable = getattr(plant, "variable", None)
    for r in POSE_ROLES:
        var = variable(maps[r].name) if variable is not None else None
        # FMI 2.0.4 / 3.0: an output without 'initial' is calculated; a calculated variable cannot be set
        initial = getattr(var, "initial", None) or ("calculated" if getattr(var, "causality", None) == "output" else None)
        if initial == "calculated":
            raise SimulationConfigError(f"{plant.path.name}: the initial pose cannot be set: variable '{var.name}' "
                                        f"(role {r}) is calculated by the FMU (initial=\"calculated\"); set the "
                                        f"FMU's own start-pose parameters through start values instead")
    return {maps[r].name: float(p) / maps[r].scale for r, p in zip(POSE_ROLES, pose)}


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
    return _steps(span, step)[0] + 1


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
    span = _check_arguments(plant, controller, mode, start_time, stop_time, step, loop=loop, keep=keep, sink=sink)
    solver = _solver(solver if solver is not None else integrator, mode)
    relative_tolerance, rtol, atol = _tolerances(relative_tolerance, mode, rtol, atol)
    if keep:
        check_kept_rows(span, step)
    lay, grid = _layout(plant, controller), _grid(start_time, stop_time, step)
    requested, loop = loop, _loop_for(loop, plant, controller, solver, mode, grid)
    data = record_buffer(sink, grid.n + 1 if keep else min(grid.n + 1, sink.chunk_rows), len(lay.names))
    meta = _run_meta(meta, plant, controller, mode=mode, step=step, stop_time=stop_time, solver=solver, loop=loop,
                     requested=requested, rtol=rtol, relative_tolerance=relative_tolerance)
    sv = _start_values(plant, start_values, initial_pose)
    if sink is not None:
        sink.start(lay.names, meta, grid.n + 1)
    done = record_rows(_progress(progress, stop_time), data, sink)
    try:
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):   # non-finite values are checked
            plant.initialize(sv, start_time=start_time,
                             **({"tolerance": relative_tolerance} if relative_tolerance is not None else {}))
            _run_loop(plant, controller, lay, data, grid, done, meta, loop=loop, mode=mode, solver=solver,
                      relative_tolerance=relative_tolerance, rtol=rtol, atol=atol)
    except PlantTerminated as exc:          # the FMU ended the simulation: not a failure
        return _result(lay, data, meta, done, keep, f"terminated by the FMU at t = {exc.time:.6g} s")
    except SimulationConfigError:
        raise
    except KeyboardInterrupt as exc:   # Ctrl-C, or SIGTERM/SIGHUP as orchestrate.errors.SignalReceived
        t, word = _last_time(data, done), getattr(exc, "word", "interrupted")
        raise SimulationInterrupted(f"{word} at t = {t:.6g} s; {done.n} rows kept",
                                    _result(lay, data, meta, done, keep, f"{word} at t = {t:.6g} s"),
                                    getattr(exc, "signum", Interrupted.signum)) from None
    except Exception as exc:  # FMI error status, PlantError, NaN/Inf, solver failure, a bug
        msg = _failure_line(exc, controller, meta, step, _last_time(data, done),
                            solver if plant.kind == "ME" else None)
        raise SimulationError(msg, _result(lay, data, meta, done, keep, f"failed: {msg}")) from exc
    finally:
        done.close()
        plant.close()
    return _result(lay, data, meta, done, keep, "completed")


def _result(lay: Layout, data: np.ndarray, meta: dict[str, Any], done: RecordRows, keep: bool,
            status: str) -> SimulationResult:
    """The run's result once its rows are flushed to the sink: the record (a view of ``data``, no second
    copy), or with ``keep=False`` its last row only."""
    done.flush()
    if keep:
        return SimulationResult(lay.names, data[:done.n], meta, status)
    last = (done.n - 1) % len(data)
    return SimulationResult(lay.names, data[last:last + 1].copy() if done.n else data[:0].copy(), meta, status)


def _last_time(data: np.ndarray, done: RecordRows) -> float:
    """The time of the last complete row (0 before the first)."""
    return data[(done.n - 1) % len(data), 0] if done.n else 0.0


def _failure_line(exc: BaseException, controller, meta: dict[str, Any], step: float, t: float,
                  solver: str | None) -> str:
    """The one line a failed run reports: :func:`failure_message`, then the block's own ``failure_note``."""
    msg = failure_message(exc, meta.get("gains"), step, t, open_loop=not controller.measured_roles, solver=solver)
    note = getattr(controller, "failure_note", None)     # the block's own part of the likely cause
    return f"{msg}; {note}" if note and msg != first_line(exc) else msg


def _tolerances(relative_tolerance: float | None, mode: str, rtol: float, atol: float
                ) -> tuple[float | None, float, float]:
    """``(relative_tolerance, rtol, atol)``: the relative tolerance checked; in continuous mode it
    replaces ``rtol`` (and ``atol`` becomes 1e-2 of it)."""
    if relative_tolerance is None:
        return None, rtol, atol
    try:
        relative_tolerance = resolve_tolerance(None, relative_tolerance)
    except SolverError as exc:
        raise SimulationConfigError(str(exc)) from None
    if mode == "continuous":
        return relative_tolerance, relative_tolerance, 1e-2 * relative_tolerance
    return relative_tolerance, rtol, atol


def _check_arguments(plant, controller, mode: str, start_time: float, stop_time: float, step: float, *,
                     loop: str, keep: bool, sink) -> float:
    """The run's span [s] once plant, controller, mode, times, loop and sink describe a run;
    SimulationConfigError if not."""
    check_members(plant, ("kind", "initialize"), "plant",
                  "an opened FMU (orchestrate.open_plant(path))", error=SimulationConfigError)
    check_members(controller, ("measured_roles", "command_names", "initial_state"), "controller", "a controller block (e.g. orchestrate.DixonRegulator())",
                  error=SimulationConfigError)
    if mode not in MODES:
        raise SimulationConfigError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
    if not math.isfinite(start_time):
        raise SimulationConfigError(f"start time must be a finite number of seconds, got {start_time}")
    if not (math.isfinite(stop_time) and stop_time > start_time):
        raise SimulationConfigError(f"stop time must be a number of seconds after the start time {start_time:g}, "
                                    f"got {stop_time}")
    span = stop_time - start_time
    if not (math.isfinite(step) and 0 < step <= span):
        raise SimulationConfigError(f"step must be in (0, stop time], got {step}")
    if mode == "continuous" and plant.kind != "ME":
        raise SimulationConfigError("continuous mode needs a Model Exchange plant FMU (the controller runs inside its ODE)")
    if mode == "continuous" and getattr(plant, "has_discrete_inputs", False):   # before any file or instance exists
        raise SimulationConfigError("continuous mode cannot drive discrete inputs (they change only at "
                                    "events, the controller's commands continuously): use mode = sampled")
    if loop not in LOOPS:
        raise SimulationConfigError(f"loop must be one of {', '.join(LOOPS)}, got {loop!r}")
    if mode == "continuous" and getattr(controller, "sampled_only", False):
        raise SimulationConfigError(f"{type(controller).__name__} samples at the communication step (a sensor "
                                    f"between plant and controller): use mode = sampled")
    if not keep and sink is None:
        raise SimulationConfigError("keep=False needs a sink to receive the rows")
    return span


def _grid(start_time: float, stop_time: float, step: float) -> Grid:
    """The communication points from ``start_time`` to ``stop_time``: whole steps, the last shorter if needed."""
    n_steps, uniform = _steps(stop_time - start_time, step)
    return Grid(start_time, step, n_steps, stop_time, uniform)


def _steps(span: float, step: float) -> tuple[int, bool]:
    """``(n, uniform)``: the steps of ``step`` that cover ``span`` and whether they are whole (within
    1e-9 of the span), else the last one is shorter and ends at the span's end."""
    n_steps = step_count(span, step, "span of the run", error=SimulationConfigError)
    return (n_steps, True) if n_steps is not None else (math.ceil(span / step), False)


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


def _start_values(plant, start_values: dict[str, float] | None, pose: Sequence[float] | None) -> dict[str, float]:
    """The start values by variable name (the pose's among them); the independent variable refused."""
    sv = dict(start_values or {}) | pose_start_values(plant, pose)
    find = getattr(plant, "find", None)
    for name in sv if find is not None else ():     # refused before the run, not as a failure of it
        if (found := find(name)) is not None and found[0].causality == "independent":
            raise SimulationConfigError(f"{plant.path.name}: '{name}' is the independent variable (time) and "
                                        f"takes no value: give the start time instead (start_time, --start-time)")
    return sv


def _run_loop(plant, controller, lay: Layout, data: np.ndarray, grid: Grid, done: RecordRows,
              meta: dict[str, Any], *, loop: str, mode: str, solver: str, relative_tolerance: float | None,
              rtol: float, atol: float) -> None:
    """Run the chosen loop on the initialized ``plant`` (:mod:`orchestrate.cosim.loops`, or the C loop of
    :mod:`orchestrate.cosim.native_loop`); the integrator's statistics go into ``meta``."""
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
    if mode == "continuous":
        run_continuous(plant, controller, lay, data, grid, rtol, atol, done)
        return
    me = plant.kind == "ME"
    integ = make_integrator(solver, plant, relative_tolerance) if me else None
    runner = run_open_loop if not controller.measured_roles else run_sampled_me if me else run_sampled_cs
    try:
        runner(plant, controller, lay, data, grid, integ, done)
    finally:
        if integ is not None and hasattr(integ, "describe"):
            meta.update({k: v for k, v in integ.describe().items() if k == "solver_statistics"})
        if hasattr(integ, "free"):
            integ.free()


def _solver(name: str | None, mode: str) -> str:
    """The canonical solver for ``name`` (None: cvode in sampled mode, dop853 in continuous mode)."""
    if name is None:
        return "dop853" if mode == "continuous" else DEFAULT_SOLVER
    try:
        name = solver_name(name)
    except SolverError as exc:
        raise SimulationConfigError(str(exc)) from None
    if mode == "continuous" and name != "dop853":
        raise SimulationConfigError(f"continuous mode integrates the joint state of plant and controller with "
                                    f"dop853, not {name}: use solver = dop853 or mode = sampled")
    return name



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


