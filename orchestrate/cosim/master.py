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
``simulate`` returns a result and does nothing else: writing it to disk (also on failure)
is the caller's job (:func:`orchestrate.scenario.run.run_scenario`). A caller that wants the
rows while the run goes passes a ``sink`` (:class:`RecordSink`, e.g. the result store): it gets
every ``sink.chunk_rows`` rows as they are complete, and the rest before ``simulate`` returns or
raises. With ``keep=False`` the buffer is one chunk used as a ring, so the memory a run needs does
not depend on its stop time (the result then holds only the last row).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, is_dataclass
from typing import Any, Callable, Mapping, Protocol, Sequence

import numpy as np
from fmpy.fmi1 import FMICallException

from orchestrate.checks import check_members
from orchestrate.controllers.block import describe
from orchestrate.controllers.sensors import SensedBlock
from orchestrate.cosim.integrators import (DEFAULT_SOLVER, FIXED_STEP, MAX_SOLVER_STEPS, NoProgressError,
                                           SolverError, resolve_tolerance, solver_name)
from orchestrate.cosim.integrators import base as _integrators_base
from orchestrate.cosim.integrators.factory import make_integrator, rk4_step
from orchestrate.cosim.integrators.fixed import make_stages
from orchestrate.cosim.native_loop import NativeBuildError, ensure_built, native_support, run_native
from orchestrate.cosim.record import NonFiniteError, check_row as _check_row
from orchestrate.errors import Interrupted, WmrCosimError, first_line, signals_blocked
from orchestrate.plant.errors import PlantTerminated
from orchestrate.plant.events import EVENT_TOLERANCE, crossed
from orchestrate.results.result import SimulationResult

__all__ = ["ControllerBlock", "RecordSink", "RecordRows", "record_buffer", "record_rows", "SimulationError", "SimulationInterrupted",
           "SimulationConfigError", "SolverError", "NoProgressError", "failure_message", "simulate", "MODES", "LOOPS",
           "MAX_SOLVER_STEPS", "MAX_KEPT_ROWS", "check_kept_rows"]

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
    """What the master needs of a controller (see ``orchestrate.controllers``)."""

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


def _no_progress(solver, target: float) -> NoProgressError:
    return NoProgressError(f"no progress: the ODE solver took {_integrators_base.MAX_SOLVER_STEPS} steps (the last "
                           f"{solver.step_size:.3g} s) "
                           f"without reaching t = {target:.6g} s from t = {solver.t:.6g} s")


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
                                      if isinstance(v, (int, float)) and not isinstance(v, bool)) + ")"
    else:
        named = "controller's gains"
    also = (f"; or the plant is too stiff for the fixed-step {solver} at this step: try solver = cvode"
            if fixed else "")
    return (f"the closed loop diverged or stalled after t = {t:.6g} s ({msg}); likely cause: the {named} "
            f"are too large or badly conditioned for the step h = {step:g} s: try smaller gains or a smaller step"
            f"{also}")


@dataclass
class _Layout:
    """Column layout of the record: time, plant outputs, controller signals."""

    names: tuple[str, ...]
    meas_idx: np.ndarray | slice   # plant-output indices of the controller's measured roles
    cmd_perm: np.ndarray | slice   # controller-command indices in plant input order
    n_out: int
    n_sig: int


def _index(idx: list[int]) -> np.ndarray | slice:
    """A slice (a view, no copy) when the indices are consecutive, else an index array."""
    if not idx:
        return slice(0, 0)
    if idx == list(range(idx[0], idx[0] + len(idx))):
        return slice(idx[0], idx[0] + len(idx))
    return np.array(idx)


#: The laws whose commands each plant kind takes (class, and the scenario's ``[controller] type``).
LAWS_FOR_KIND = {
    "kinematic": "DixonRegulator (type dixon) or a baseline (aicardi, samson, ...)",
    "rigid_body": "BacksteppingController (type backstepping)",
    "motor_driven": "VoltageBacksteppingController (type backstepping-voltage) or "
                    "BacksteppingCurrentController (type backstepping-current)",
}


def _layout(plant, controller) -> _Layout:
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
    return _Layout(
        names=("time",) + out_roles + sig,
        meas_idx=_index([out_roles.index(r) for r in controller.measured_roles]),
        cmd_perm=_index([cmds.index(r) for r in plant.input_roles]),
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


def _pose_start_values(plant, pose: Sequence[float] | None) -> dict[str, float]:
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
        ``<span> s at a step of <step> s is <rows> rows; at most <MAX_KEPT_ROWS> are kept in memory: <hint>``.
    """
    ratio = span / step
    if not ratio <= MAX_KEPT_ROWS - 1:          # also NaN; before ceil, which overflows on inf
        raise SimulationConfigError(f"{span:g} s at a step of {step:g} s is {ratio + 1:.4g} rows; at most "
                                    f"{MAX_KEPT_ROWS:g} rows are kept in memory: {hint}")
    n_steps = int(round(ratio))
    return (n_steps if abs(n_steps * step - span) <= 1e-9 * span else math.ceil(ratio)) + 1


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
    solver = _solver(solver if solver is not None else integrator, mode)
    if relative_tolerance is not None:
        try:
            relative_tolerance = resolve_tolerance(None, relative_tolerance)
        except SolverError as exc:
            raise SimulationConfigError(str(exc)) from None
        if mode == "continuous":
            rtol, atol = relative_tolerance, 1e-2 * relative_tolerance
    if loop not in LOOPS:
        raise SimulationConfigError(f"loop must be one of {', '.join(LOOPS)}, got {loop!r}")
    if mode == "continuous" and getattr(controller, "sampled_only", False):
        raise SimulationConfigError(f"{type(controller).__name__} samples at the communication step (a sensor "
                                    f"between plant and controller): use mode = sampled")
    if keep:
        check_kept_rows(span, step)
    lay = _layout(plant, controller)
    n_steps = int(round(span / step))
    uniform = abs(n_steps * step - span) <= 1e-9 * span
    if not uniform:
        n_steps = math.ceil(span / step)        # the last step is shorter: it ends at the stop time
    loop = "python" if (start_time != 0 or not uniform) and loop == "auto" else loop
    if start_time != 0 and loop == "native":
        raise SimulationConfigError("loop 'native' is not available: the native loop starts at t = 0 only")
    if not uniform and loop == "native":
        raise SimulationConfigError(f"loop 'native' is not available: the stop time {stop_time:g} is not a whole "
                                    f"number of steps {step:g} after {start_time:g}")
    requested, loop = loop, _choose_loop(loop, plant, controller, solver, mode)
    if not keep and sink is None:
        raise SimulationConfigError("keep=False needs a sink to receive the rows")
    cap = n_steps + 1 if keep else min(n_steps + 1, sink.chunk_rows)
    data = record_buffer(sink, cap, len(lay.names))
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
    elif requested == "auto" and loop == "python" and isinstance(controller, SensedBlock):
        meta["loop_note"] = native_support(plant, controller, solver, mode)   # the sensor is not dropped
    for key, value in describe(controller).items():     # name, setpoint, gains: the block's own account
        meta.setdefault(key, value)
    sv = dict(start_values or {}) | _pose_start_values(plant, initial_pose)
    find = getattr(plant, "find", None)
    for name in sv if find is not None else ():     # refused before the run, not as a failure of it
        if (found := find(name)) is not None and found[0].causality == "independent":
            raise SimulationConfigError(f"{plant.path.name}: '{name}' is the independent variable (time) and "
                                        f"takes no value: give the start time instead (start_time, --start-time)")
    if sink is not None:
        sink.start(lay.names, meta, n_steps + 1)
    done = record_rows(_progress(progress, stop_time), data, sink)
    grid = _Grid(start_time, step, n_steps, stop_time, uniform)
    open_loop = not controller.measured_roles

    def finish(status: str) -> SimulationResult:
        done.flush()
        if keep:
            return SimulationResult(lay.names, data[:done.n], meta, status)   # a view: no second copy of the record
        last = data[(done.n - 1) % cap:(done.n - 1) % cap + 1] if done.n else data[:0]
        return SimulationResult(lay.names, last.copy(), meta, status)

    integ = None
    try:
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):   # non-finite values are checked
            plant.initialize(sv, start_time=start_time,
                             **({"tolerance": relative_tolerance} if relative_tolerance is not None else {}))
            if loop == "native" and (blocker := plant.native_blocker()) is not None:
                loop = meta["loop"] = "python"          # known only now: a time event announced at initialization
                meta["loop_note"] = blocker
            if loop == "native":
                def terminated(rows: int, t_end: float, xc: np.ndarray) -> None:
                    prev = data[(rows - 1) % cap]
                    meas = prev[1:1 + lay.n_out][lay.meas_idx].copy()
                    _terminated_row(plant, controller, lay, data, rows, t_end, done, prev[0], xc, meas)
                run_native(plant, controller, lay, data, step, n_steps, done.rows_done, on_terminate=terminated,
                           live=done.live)
            elif mode == "continuous":
                _run_continuous(plant, controller, lay, data, grid, rtol, atol, done)
            else:
                integ = make_integrator(solver, plant, relative_tolerance) if me else None
                runner = _run_open_loop if open_loop else _run_sampled_me if me else _run_sampled_cs
                runner(plant, controller, lay, data, grid, integ, done)
    except PlantTerminated as exc:          # the FMU ended the simulation: not a failure
        return finish(f"terminated by the FMU at t = {exc.time:.6g} s")
    except SimulationConfigError:
        raise
    except KeyboardInterrupt as exc:   # Ctrl-C, or SIGTERM/SIGHUP as orchestrate.errors.SignalReceived
        t = data[(done.n - 1) % cap, 0] if done.n else 0.0
        word = getattr(exc, "word", "interrupted")
        raise SimulationInterrupted(f"{word} at t = {t:.6g} s; {done.n} rows kept",
                                    finish(f"{word} at t = {t:.6g} s"), getattr(exc, "signum", Interrupted.signum)) from None
    except Exception as exc:  # FMI error status, PlantError, NaN/Inf, solver failure, a bug
        msg = failure_message(exc, meta.get("gains"), step, data[(done.n - 1) % cap, 0] if done.n else 0.0,
                              open_loop=open_loop, solver=solver if me else None)
        if isinstance(controller, SensedBlock) and msg != first_line(exc):
            msg += "; with a sensor in the loop, also its noise against delta_min or its delay and period"
        raise SimulationError(msg, finish(f"failed: {msg}")) from exc
    finally:
        done.close()
        if integ is not None and hasattr(integ, "describe"):
            meta.update({k: v for k, v in integ.describe().items() if k == "solver_statistics"})
        if hasattr(integ, "free"):
            integ.free()
        plant.close()
    return finish("completed")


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


class _Grid:
    """The communication points: ``t_i = t0 + i h`` for ``i < n``, and ``t_n`` the stop time (equal to
    ``t0 + n h`` when the span is a whole number of steps; otherwise the last step is shorter)."""

    __slots__ = ("t0", "h", "n", "stop", "uniform", "last_h")

    def __init__(self, t0: float, h: float, n: int, stop: float, uniform: bool):
        self.t0, self.h, self.n, self.stop, self.uniform = t0, h, n, stop, uniform
        self.last_h = h if uniform else stop - (t0 + (n - 1) * h)

    def time(self, i: int) -> float:
        """``t_i`` [s]."""
        return self.t0 + i * self.h if (i < self.n or self.uniform) else self.stop

    def step(self, i: int) -> float:
        """The length of the step from ``t_i`` [s]."""
        return self.h if i < self.n - 1 else self.last_h


class RecordRows:
    """How many record rows are complete (``n``), the chunks handed to the sink, and the progress
    display every 50 rows (``tick(t)``, or None). Row ``i`` lives in ``data[i % len(data)]``: the
    whole record, or a ring of one chunk (``len(data) == sink.chunk_rows``) that :meth:`flush`
    empties into the sink each time it is full; call :meth:`flush` once more at the end."""

    __slots__ = ("n", "_tick", "data", "sink", "flushed", "chunk", "broken", "live")

    def __init__(self, tick, data: np.ndarray, sink):
        self.n, self._tick, self.data, self.sink, self.flushed = 0, tick, data, sink, 0
        self.chunk = min(len(data), sink.chunk_rows) if sink is not None else len(data) + 1
        self.broken = False
        self.live = None        # the sink's live slots (:class:`_LiveRecordRows`)

    def row_done(self, i: int, t: float) -> None:
        """Row ``i`` (time ``t``) is complete."""
        self.n = i + 1
        if self.n - self.flushed >= self.chunk:
            self.flush()
        if self._tick is not None and i % 50 == 0:
            self._tick(t)

    def rows_done(self, n: int, t: float) -> None:
        """Rows ``0 .. n-1`` are complete, the last at time ``t`` (the native loop, once per chunk)."""
        self.n = n
        if self.n - self.flushed >= self.chunk:
            self.flush()
        if self._tick is not None:
            self._tick(t)

    def flush(self) -> None:
        """Hand the complete rows not yet handed to the sink (they never wrap around the buffer)."""
        if self.sink is None or self.broken or self.n == self.flushed:
            return
        a = self.flushed % len(self.data)
        with signals_blocked():     # a signal now would leave rows written but not counted: it waits
            try:
                self.sink.write(self.data[a:a + self.n - self.flushed])
            except BaseException:
                self.broken = True      # the sink failed: not again from the failure path
                raise
            self.flushed = self.n

    def close(self) -> None:
        if self._tick is not None:
            self._tick(None)


class _LiveRecordRows(RecordRows):
    """:class:`RecordRows` that also keeps the sink's live slot 0 at the rows complete (a sink with
    ``live``, :class:`RecordSink`): a separate class, so a run into any other sink pays nothing for it."""

    __slots__ = ()

    def __init__(self, tick, data: np.ndarray, sink):
        super().__init__(tick, data, sink)
        self.live = memoryview(sink.live).cast("B").cast("q")

    def row_done(self, i: int, t: float) -> None:
        self.n = n = i + 1
        self.live[0] = n
        if n - self.flushed >= self.chunk:
            self.flush()
        if self._tick is not None and i % 50 == 0:
            self._tick(t)

    def rows_done(self, n: int, t: float) -> None:
        self.live[0] = n
        super().rows_done(n, t)


def record_rows(tick, data: np.ndarray, sink) -> RecordRows:
    """The :class:`RecordRows` of a run into ``sink``: one that keeps the sink's live slots if it has them.

    Parameters
    ----------
    tick : callable or None
        The progress display (see :class:`RecordRows`).
    data : ndarray
        The record's buffer (:func:`record_buffer`).
    sink : RecordSink or None

    Returns
    -------
    RecordRows
    """
    return (_LiveRecordRows if getattr(sink, "live", None) is not None else RecordRows)(tick, data, sink)


def record_buffer(sink, rows: int, cols: int) -> np.ndarray:
    """The NaN-filled ``(rows, cols)`` float64 array a run records into: the sink's own when it has
    ``record_buffer`` (memory another process can read, :class:`RecordSink`), else a new one.

    Parameters
    ----------
    sink : RecordSink or None
    rows, cols : int
        The buffer's rows (the whole record or one chunk) and the record's columns.

    Returns
    -------
    ndarray
    """
    make = getattr(sink, "record_buffer", None)
    return make(rows, cols) if make is not None else np.full((rows, cols), np.nan)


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


def _record(plant_out: np.ndarray, controller, lay: _Layout, data: np.ndarray, i: int, t: float,
            xc: np.ndarray) -> np.ndarray:
    """Fill row ``i``: time, plant outputs, controller signals; return the controller's commands."""
    row = data[i % len(data)]
    row[0] = t
    row[1:1 + lay.n_out] = plant_out
    sig = row[1 + lay.n_out:]
    controller.signals(t, plant_out[lay.meas_idx], xc, out=sig)
    if not math.isfinite(sum(row.tolist())):   # cheapest whole-row test (0.25 µs); names the column below
        _check_row(row, lay.names, t)
    return sig[lay.cmd_perm]                     # the commands are the first signals


def _terminated_row(plant, controller, lay: _Layout, data: np.ndarray, i: int, t_end: float, done,
                    t_prev: float | None = None, xc: np.ndarray | None = None, meas: np.ndarray | None = None) -> None:
    """Row ``i`` at the time ``t_end`` the FMU ended the simulation (``terminateSimulation``), with the
    plant's values after the event there. ``t_prev``: the row follows a step from ``t_prev``, so its
    signals are the controller's at ``t_end`` (its state ``xc`` advanced with ``meas`` held), or for a
    block that measures nothing the held inputs of the row before; a step that ended no later than
    ``t_prev`` (a Co-Simulation FMU's discarded step, its last successful time the step's start) adds
    no row. None: row ``i``'s signals are already written (the termination came while its inputs were
    written)."""
    if t_prev is not None and t_end <= t_prev + 1e-12 * max(1.0, abs(t_prev)):
        return
    row = data[i % len(data)]
    y = plant.outputs()
    if t_prev is not None:
        if meas is None:
            row[1 + lay.n_out:] = data[(i - 1) % len(data)][1 + lay.n_out:]
        else:
            xc_end = controller.advance(t_prev, t_end - t_prev, meas, xc) if t_end > t_prev else xc
            controller.signals(t_end, y[lay.meas_idx], xc_end, out=row[1 + lay.n_out:])
    row[0] = t_end
    row[1:1 + lay.n_out] = y
    if not math.isfinite(sum(row.tolist())):
        _check_row(row, lay.names, t_end)
    done.row_done(i, t_end)


def _run_sampled_me(plant, controller, lay, data, grid: _Grid, integ, done):
    """Sampled mode on a Model Exchange plant: the controller's commands held over each step while the
    integrator (:mod:`orchestrate.cosim.integrators`) advances the plant through its events."""
    x = plant.states()
    xc = np.array(controller.initial_state(), dtype=float)
    y = np.empty(lay.n_out)
    u = np.zeros(len(plant.input_roles))
    n_steps = grid.n
    # RK4 on a plant without events: the stages inlined (the hot path; the arithmetic of rk4_step)
    fast = getattr(integ, "name", None) == "rk4" and not getattr(integ, "events", True)
    f, stages = plant.state_derivatives, make_stages(plant.nx)
    for i in range(n_steps + 1):
        t = grid.time(i)
        plant.outputs_at(t, x, u, out=y)
        u = _record(y, controller, lay, data, i, t, xc)
        done.row_done(i, t)
        if i == n_steps:
            return
        h = grid.step(i)
        meas = y[lay.meas_idx]
        try:
            plant.set_inputs(u)              # a changed discrete input: event mode inside
            if plant.states_reset:
                x = plant.states()
            x = rk4_step(f, t, x, h, stages) if fast else integ.advance(t, h, x)
        except PlantTerminated as exc:
            _terminated_row(plant, controller, lay, data, i + 1, exc.time, done, t, xc, meas.copy())
            raise
        xc = controller.advance(t, h, meas, xc)
        if not math.isfinite(sum(x.tolist())):
            raise NonFiniteError(f"non-finite plant state at t = {t + h:.6g} s")


def _run_open_loop(plant, controller, lay, data, grid: _Grid, integ, done):
    """A block that measures nothing (inputs from a table, :mod:`orchestrate.cosim.open_loop`): the
    inputs of row ``i`` are written before its outputs are read, so each row shows the outputs under
    that row's inputs (fmpy's convention after an input change). Model Exchange through the
    integrator (:mod:`orchestrate.cosim.integrators`), Co-Simulation with ``doStep``."""
    me = plant.kind == "ME"
    x = plant.states() if me else None
    xc = np.array(controller.initial_state(), dtype=float)
    none = np.zeros(0)
    out_sl, sig_sl = slice(1, 1 + lay.n_out), slice(1 + lay.n_out, None)
    n_steps = grid.n
    for i in range(n_steps + 1):
        t = grid.time(i)
        row = data[i % len(data)]
        row[0] = t
        sig = row[sig_sl]
        controller.signals(t, none, xc, out=sig)
        u = sig[lay.cmd_perm]
        try:
            plant.set_inputs(u)
            if me:
                if plant.states_reset:
                    x = plant.states()
                x = integ.inputs_written(t, x)       # a relation of the inputs that moved: its event first
                plant.outputs_at(t, x, u, out=row[out_sl])
            else:
                plant.outputs(out=row[out_sl])
        except PlantTerminated as exc:      # a discrete input's event ended it: this row, after the event
            _terminated_row(plant, controller, lay, data, i, exc.time, done)
            raise
        if not math.isfinite(sum(row.tolist())):
            _check_row(row, lay.names, t)
        done.row_done(i, t)
        if i == n_steps:
            return
        h = grid.step(i)
        try:
            if me:
                x = integ.advance(t, h, x)
            else:
                plant.do_step(t, h, u)
        except PlantTerminated as exc:
            _terminated_row(plant, controller, lay, data, i + 1, exc.time, done, t)
            raise
        if me and not math.isfinite(sum(x.tolist())):
            raise NonFiniteError(f"non-finite plant state at t = {t + h:.6g} s")


def _run_sampled_cs(plant, controller, lay, data, grid: _Grid, integ, done):
    # The loop body of _record, inlined with names bound once: on a Co-Simulation FMU a step
    # of the plant costs only 3-4 us, so every Python operation here shows in the overhead.
    xc = np.array(controller.initial_state(), dtype=float)
    out_sl, sig_sl = slice(1, 1 + lay.n_out), slice(1 + lay.n_out, None)
    meas_idx, cmd, names = lay.meas_idx, lay.cmd_perm, lay.names
    outputs, do_step = plant.outputs, plant.do_step
    signals, advance = controller.signals, controller.advance
    isfinite, row_done, cap = math.isfinite, done.row_done, len(data)
    t0, h, n_steps, uniform = grid.t0, grid.h, grid.n, grid.uniform
    for i in range(n_steps + 1):
        t = t0 + i * h if (uniform or i < n_steps) else grid.stop
        row = data[i % cap]
        y = row[out_sl]
        outputs(out=y)                  # plant outputs straight into the record
        row[0] = t
        meas = y[meas_idx]              # a view into the record: not rewritten later
        sig = row[sig_sl]
        signals(t, meas, xc, out=sig)
        if not isfinite(sum(row.tolist())):
            _check_row(row, names, t)
        row_done(i, t)
        if i == n_steps:
            return
        hi = h if (uniform or i < n_steps - 1) else grid.last_h
        try:
            do_step(t, hi, sig[cmd])
        except PlantTerminated as exc:
            _terminated_row(plant, controller, lay, data, i + 1, exc.time, done, t, xc, meas.copy())
            raise
        xc = advance(t, hi, meas, xc)


def _run_continuous(plant, controller, lay, data, grid: _Grid, rtol, atol, done):
    nx, n_steps, t0 = plant.nx, grid.n, grid.t0
    x0 = plant.states()
    xc0 = np.array(controller.initial_state(), dtype=float)
    y = np.empty(lay.n_out)
    u = np.zeros(len(plant.input_roles))
    sig = np.empty(lay.n_sig)
    ncmd = len(controller.command_names)
    s_dot = np.empty(nx + len(xc0))

    def rhs(t, s):
        x, xc = s[:nx], s[nx:]
        plant.outputs_at(t, x, u, out=y)
        meas = y[lay.meas_idx]
        controller.signals(t, meas, xc, out=sig)
        u[:] = sig[:ncmd][lay.cmd_perm]
        plant.derivatives(t, x, u, out=s_dot[:nx])
        s_dot[nx:] = controller.derivative(t, meas, xc)
        return s_dot.copy()

    def record(i, t, s):
        plant.outputs_at(t, s[:nx], u, out=y)
        _record(y, controller, lay, data, i, t, s[nx:])

    def indicators(t, s):
        rhs(t, s)                            # the controller's inputs at (t, s) written first
        return plant.event_indicators(t, s[:nx])

    t, s, t_end = t0, np.concatenate([x0, xc0]), grid.time(n_steps)
    record(0, t0, s)
    done.row_done(0, t0)
    events = getattr(plant, "has_events", False)      # the solver restarts after every event
    from scipy.integrate import DOP853   # scipy.integrate costs ~0.3 s to import: only runs that use it pay

    i = 1
    taken = 0                                   # solver steps since the last communication point
    while i <= n_steps:
        bound = min(t_end, plant.next_event_time) if events else t_end
        solver = DOP853(rhs, t, s, bound, rtol=rtol, atol=atol)
        z0 = indicators(t, s) if events and plant.nz else None
        while i <= n_steps:
            if taken == _integrators_base.MAX_SOLVER_STEPS:
                raise _no_progress(solver, grid.time(i))
            msg = solver.step()
            taken += 1
            if solver.status == "failed":
                raise SolverError(f"ODE solver failed at t = {solver.t:.6g} s: {msg}")
            if not np.all(np.isfinite(solver.y)):
                raise NonFiniteError(f"non-finite state at t = {solver.t:.6g} s")
            dense = solver.dense_output()
            t_stop, s_stop, event = solver.t, solver.y, False
            if events:
                t_stop, s_stop, event, z0 = _continuous_event(plant, solver, dense, z0, indicators, bound < t_end)
            # rows at an event's time show the values after it (recorded from the restarted solver)
            last = t_stop - 1e-12 * max(1.0, abs(t_stop)) if event else t_stop * (1 + 1e-14)
            while i <= n_steps and (grid.time(i) < last if event else grid.time(i) <= last):
                tt = grid.time(i)
                record(i, tt, s_stop if tt == t_stop else dense(tt))
                done.row_done(i, tt)
                i += 1
                taken = 0
            if event:
                t, s = t_stop, np.concatenate([plant.handle_event(t_stop, s_stop[:nx]), s_stop[nx:]])
                break
            if solver.status == "finished":
                t, s = solver.t, solver.y
                break


def _continuous_event(plant, solver, dense, z0, indicators, time_event_at_bound: bool):
    """After one DOP853 step of the continuous mode: ``(t, s, event, z)`` -- where the step ends (the
    state event located by bisection on the dense output to EVENT_TOLERANCE, else the step's end),
    whether the FMU must enter event mode there (state, time or step event) and the indicators."""
    t_stop, s_stop = solver.t, solver.y
    if plant.nz:
        z1 = indicators(t_stop, s_stop)
        if crossed(z0, z1):
            lo, hi = solver.t_old, t_stop
            while hi - lo > EVENT_TOLERANCE:
                mid = 0.5 * (lo + hi)
                if crossed(z0, indicators(mid, dense(mid))):
                    hi = mid
                else:
                    lo = mid
            return hi, dense(hi), True, z1
        z0 = z1
    if plant.needs_completed_step and plant.completed_step(t_stop, s_stop[:plant.nx]):
        return t_stop, s_stop, True, z0
    return t_stop, s_stop, time_event_at_bound and solver.status == "finished", z0
