"""Co-simulation master: the only place where plant and controller meet.

    result = simulate(plant, controller, stop_time=20.0, step=1e-2, mode="sampled",
                      initial_pose=(-1.0, -1.0, 0.0))

Modes
-----
``sampled``
    Fixed communication step ``h``; the controller is evaluated at ``t_i = i·h`` and
    its commands are held (zero-order hold) over ``[t_i, t_i + h)``. A Model Exchange
    FMU is integrated by the master with fixed-step RK4 (``integrator="rk4"``) or with
    a DOP853 solve restarted at every input change (``integrator="dop853"``); a
    Co-Simulation FMU is stepped with ``doStep``. The controller's own state (the
    oscillator phase) is advanced exactly over the step by ``controller.advance``.
``continuous``
    The controller is evaluated inside the ODE right-hand side of a Model Exchange FMU
    (no hold) and the joint state is integrated by DOP853 to tight tolerance; results
    are read off the dense output at the communication points. This reproduces the
    continuous-time theorem of the paper.

Every signal is recorded at every communication point into a buffer allocated once.
On any failure (FMI error status, NaN/Inf, solver failure, Ctrl-C, SIGTERM) the rows computed
so far are kept: :class:`SimulationError` is raised with ``err.result`` holding them.
A run that makes no progress ends too: the DOP853 solver may take at most
:data:`MAX_SOLVER_STEPS` internal steps per communication step (a smooth closed loop takes
1-10; a stiff or exploding one, e.g. ``k = 1e12``, would need ~1e12), so such a run stops
within seconds with :class:`NoProgressError`. A failure that looks like divergence (a math
error, NaN/Inf, an FMI error status, no progress) is reported with the likely cause: the
controller's gains and the step.
``simulate`` returns a result and does nothing else: writing it to disk (also on failure)
is the caller's job (:func:`orchestrate.scenario.run.run_scenario`). A caller that wants the
rows while the run goes passes a ``sink`` (:class:`RecordSink`, e.g. the result store): it gets
every ``sink.chunk_rows`` rows as they are complete, and the rest before ``simulate`` returns or
raises. With ``keep=False`` the buffer is one chunk used as a ring, so the memory a run needs does
not depend on its stop time (the result then holds only the last row).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, is_dataclass
from typing import Any, Callable, Mapping, Protocol, Sequence

import numpy as np
from fmpy.fmi1 import FMICallException

from orchestrate.controllers.block import describe
from orchestrate.controllers.sensors import SensedBlock
from orchestrate.cosim.native_loop import NativeBuildError, ensure_built, native_support, run_native
from orchestrate.cosim.record import NonFiniteError, check_row as _check_row
from orchestrate.errors import Interrupted, WmrCosimError, first_line, signals_blocked
from orchestrate.plant.errors import PlantTerminated
from orchestrate.plant.events import EVENT_TOLERANCE, crossed, step_with_events
from orchestrate.results.result import SimulationResult

__all__ = ["ControllerBlock", "RecordSink", "RecordRows", "SimulationError", "SimulationInterrupted",
           "SimulationConfigError", "SolverError", "NoProgressError", "failure_message", "simulate", "MODES", "LOOPS",
           "MAX_SOLVER_STEPS"]

MODES = ("sampled", "continuous")
LOOPS = ("auto", "python", "native")
POSE_ROLES = ("x", "y", "theta")
#: Most internal DOP853 steps per communication step before a run is ended as making no progress.
MAX_SOLVER_STEPS = 5000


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
    """Where :func:`simulate` hands the record's rows while it runs (e.g. ``ResultStore``)."""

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


class SolverError(WmrCosimError, ArithmeticError):
    """The ODE solver of a Model Exchange plant failed (inside a run: reported as :class:`SimulationError`)."""


class NoProgressError(SolverError):
    """The ODE solver took :data:`MAX_SOLVER_STEPS` steps without reaching the next communication point."""


def _no_progress(solver, target: float) -> NoProgressError:
    return NoProgressError(f"no progress: the ODE solver took {MAX_SOLVER_STEPS} steps (the last {solver.step_size:.3g} s) "
                           f"without reaching t = {target:.6g} s from t = {solver.t:.6g} s")


def failure_message(exc: BaseException, gains: Any, step: float, t: float) -> str:
    """The one-line message of a run failure; for one that looks like divergence, with the gains and step.

    A math error of the law (``math domain error``, ``math range error``, a division by zero),
    NaN/Inf, a solver failure or no progress (:class:`SolverError`), or an FMI error status of
    the plant's ``doStep`` is what a closed loop that is too stiff for its step, or unstable,
    produces; the message then names the likely cause.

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

    Returns
    -------
    str
        ``exc``'s first line, or ``the closed loop diverged or stalled after t = ... (<first line>);
        likely cause: the gains (k=..., ...) ... for the step h = ... s ...``.
    """
    msg = first_line(exc)
    math_error = isinstance(exc, ArithmeticError) or (isinstance(exc, ValueError) and msg.startswith("math "))
    step_failed = isinstance(exc, FMICallException) and "dostep" in msg.lower()
    if not (math_error or step_failed):
        return msg
    values = asdict(gains) if is_dataclass(gains) else dict(gains) if isinstance(gains, Mapping) else None
    if values:
        named = "gains (" + ", ".join(f"{k}={v:.3g}" for k, v in values.items()
                                      if isinstance(v, (int, float)) and not isinstance(v, bool)) + ")"
    else:
        named = "controller's gains"
    return (f"the closed loop diverged or stalled after t = {t:.6g} s ({msg}); likely cause: the {named} "
            f"are too large or badly conditioned for the step h = {step:g} s: try smaller gains or a smaller step")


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


def _layout(plant, controller) -> _Layout:
    out_roles = tuple(plant.output_roles)
    missing = [r for r in controller.measured_roles if r not in out_roles]
    if missing:
        raise SimulationConfigError(f"plant {plant.path.name} has no output for role(s) {', '.join(missing)} "
                                    f"that the controller measures")
    cmds = tuple(controller.command_names)
    if set(cmds) != set(plant.input_roles):
        raise SimulationConfigError(f"controller commands ({', '.join(cmds)}) do not match the plant's inputs "
                                    f"({', '.join(plant.input_roles)}): wrong controller for a {plant.interface.kind} plant?")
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


def simulate(
    plant,
    controller: ControllerBlock,
    *,
    stop_time: float,
    step: float,
    mode: str = "sampled",
    initial_pose: Sequence[float] | None = None,
    start_values: dict[str, float] | None = None,
    integrator: str = "rk4",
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
    stop_time, step : end time and communication step ``h`` (s).
    mode : ``"sampled"`` or ``"continuous"`` (Model Exchange only); see the module docstring.
    initial_pose : ``(x, y, theta)`` in m, m, rad, set as start values of the pose variables.
    start_values : further start values by FMU variable name (parameters, states).
    integrator : ``"rk4"`` or ``"dop853"`` for a Model Exchange plant in sampled mode.
    rtol, atol : tolerances of the continuous mode (and of ``dop853``).
    progress : ``True`` for a tqdm bar shown after 2 s, or a callable receiving the simulated time.
    loop : ``"python"``, ``"native"`` (the same loop in C, :mod:`orchestrate.cosim.native_loop`: a
        ``CompiledDixonRegulator`` in sampled mode with ``rk4`` or a Co-Simulation plant; the record
        is bit-identical) or ``"auto"`` (native when it can run the pair, else Python).
    start_time : time [s] of the first row (the native loop starts at 0 only).
    sink : a :class:`RecordSink` that receives the rows in chunks of ``sink.chunk_rows`` while the run goes
        (``sink.start`` first, with the column names and meta); its exceptions end the run as failures.
    keep : keep the whole record in the result (default). ``False`` (needs a ``sink``): a buffer of one
        chunk, reused; the result then holds the last row only and the sink has them all.

    Returns
    -------
    SimulationResult
        The record (``status == "completed"``); on a failure :class:`SimulationError` carries it instead.
    """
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
    if integrator not in ("rk4", "dop853"):
        raise SimulationConfigError(f"integrator must be rk4 or dop853, got {integrator!r}")
    if loop not in LOOPS:
        raise SimulationConfigError(f"loop must be one of {', '.join(LOOPS)}, got {loop!r}")
    if mode == "continuous" and getattr(controller, "sampled_only", False):
        raise SimulationConfigError(f"{type(controller).__name__} samples at the communication step (a sensor "
                                    f"between plant and controller): use mode = sampled")
    lay = _layout(plant, controller)
    loop = "python" if start_time != 0 and loop == "auto" else loop
    if start_time != 0 and loop == "native":
        raise SimulationConfigError("loop 'native' is not available: the native loop starts at t = 0 only")
    requested, loop = loop, _choose_loop(loop, plant, controller, integrator, mode)
    n_steps = int(round(span / step))
    if abs(n_steps * step - span) > 1e-9 * span:
        raise SimulationConfigError(f"stop time {stop_time} is not a whole number of steps {step} after {start_time:g}")
    if not keep and sink is None:
        raise SimulationConfigError("keep=False needs a sink to receive the rows")
    cap = n_steps + 1 if keep else min(n_steps + 1, sink.chunk_rows)
    data = np.full((cap, len(lay.names)), np.nan)
    meta = dict(meta or {}) | {"mode": mode, "step": step, "stop_time": stop_time,
                               "plant": str(plant.path), "plant_interface": plant.kind,
                               "fmi_version": plant.fmi_version, "integrator": integrator if plant.kind == "ME" else "doStep",
                               "loop": loop}
    if requested == "auto" and loop == "python" and (note := _plant_note(plant)) is not None:
        meta["loop_note"] = note             # the native loop was possible but for the plant
    elif requested == "auto" and loop == "python" and isinstance(controller, SensedBlock):
        meta["loop_note"] = native_support(plant, controller, integrator, mode)   # the sensor is not dropped
    for key, value in describe(controller).items():     # name, setpoint, gains: the block's own account
        meta.setdefault(key, value)
    sv = dict(start_values or {}) | _pose_start_values(plant, initial_pose)
    if sink is not None:
        sink.start(lay.names, meta, n_steps + 1)
    done = RecordRows(_progress(progress, stop_time), data, sink)

    def finish(status: str) -> SimulationResult:
        done.flush()
        if keep:
            return SimulationResult(lay.names, data[:done.n], meta, status)   # a view: no second copy of the record
        last = data[(done.n - 1) % cap:(done.n - 1) % cap + 1] if done.n else data[:0]
        return SimulationResult(lay.names, last.copy(), meta, status)

    try:
        plant.initialize(sv, start_time=start_time)
        if loop == "native" and (blocker := plant.native_blocker()) is not None:
            loop = meta["loop"] = "python"          # known only now: a time event announced at initialization
            meta["loop_note"] = blocker
        if loop == "native":
            run_native(plant, controller, lay, data, step, n_steps, done.rows_done)
        else:
            runner = _run_continuous if mode == "continuous" else (
                _run_open_loop if not controller.measured_roles else
                _run_sampled_me if plant.kind == "ME" else _run_sampled_cs)
            runner(plant, controller, lay, data, step, n_steps, integrator, rtol, atol, done, start_time)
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
        msg = failure_message(exc, meta.get("gains"), step, data[(done.n - 1) % cap, 0] if done.n else 0.0)
        if isinstance(controller, SensedBlock) and msg != first_line(exc):
            msg += "; with a sensor in the loop, also its noise against delta_min or its delay and period"
        raise SimulationError(msg, finish(f"failed: {msg}")) from exc
    finally:
        done.close()
        plant.close()
    return finish("completed")


class RecordRows:
    """How many record rows are complete (``n``), the chunks handed to the sink, and the progress
    display every 50 rows (``tick(t)``, or None). Row ``i`` lives in ``data[i % len(data)]``: the
    whole record, or a ring of one chunk (``len(data) == sink.chunk_rows``) that :meth:`flush`
    empties into the sink each time it is full; call :meth:`flush` once more at the end."""

    __slots__ = ("n", "_tick", "data", "sink", "flushed", "chunk", "broken")

    def __init__(self, tick, data: np.ndarray, sink):
        self.n, self._tick, self.data, self.sink, self.flushed = 0, tick, data, sink, 0
        self.chunk = min(len(data), sink.chunk_rows) if sink is not None else len(data) + 1
        self.broken = False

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


def _progress(progress, stop_time: float):
    if callable(progress):
        return lambda t: None if t is None else progress(t)
    if not progress:
        return None
    from tqdm import tqdm

    # disable=None: no bar when stderr is not a terminal (CI logs); delay: only runs longer than 2 s.
    bar = tqdm(total=round(stop_time, 6), unit="s", delay=2.0, leave=False, disable=None,
               bar_format="{l_bar}{bar}| t={n:.2f}/{total:.2f} s [{elapsed}<{remaining}]")

    def tick(t):
        if t is None:
            bar.close()
        else:
            bar.update(float(t) - bar.n)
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


def _run_sampled_me(plant, controller, lay, data, h, n_steps, integrator, rtol, atol, done, t0=0.0):
    """Sampled mode on a Model Exchange plant. An FMU with events takes each step through
    :func:`~orchestrate.plant.events.step_with_events` (the same RK4 or DOP853, cut at events);
    without events the RK4 stages are inlined here (the hot path)."""
    x = plant.states()
    xc = np.array(controller.initial_state(), dtype=float)
    y = np.empty(lay.n_out)
    u = np.zeros(len(plant.input_roles))
    k1, k2, k3, k4 = (np.empty(plant.nx) for _ in range(4))
    xt = np.empty(plant.nx)
    f = plant.state_derivatives          # inputs are held over the step: written once per step
    events = getattr(plant, "has_events", False)
    substep = _substep(plant, integrator, rtol, atol) if events else None
    for i in range(n_steps + 1):
        t = t0 + i * h
        plant.outputs_at(t, x, u, out=y)
        u = _record(y, controller, lay, data, i, t, xc)
        done.row_done(i, t)
        if i == n_steps:
            return
        meas = y[lay.meas_idx]
        plant.set_inputs(u)              # a changed discrete input: event mode inside
        if events:
            if plant.states_reset:
                x = plant.states()
            x = step_with_events(plant, t, h, x, substep)
        elif integrator == "rk4":
            f(t, x, k1)
            np.multiply(k1, 0.5 * h, out=xt); xt += x; f(t + 0.5 * h, xt, k2)
            np.multiply(k2, 0.5 * h, out=xt); xt += x; f(t + 0.5 * h, xt, k3)
            np.multiply(k3, h, out=xt); xt += x; f(t + h, xt, k4)
            k2 += k3; k2 *= 2.0; k1 += k2; k1 += k4; k1 *= h / 6.0
            x += k1
        else:
            x = _dop853_step(lambda tt, xx: f(tt, xx), t, x, h, rtol, atol)
        xc = controller.advance(t, h, meas, xc)
        if not math.isfinite(sum(x.tolist())):
            raise NonFiniteError(f"non-finite plant state at t = {t + h:.6g} s")


def _substep(plant, integrator: str, rtol: float, atol: float):
    """``substep(t, x, dt) -> x(t + dt)`` of a Model Exchange plant with its inputs held: one RK4 step
    (the arithmetic of :func:`_run_sampled_me`) or a DOP853 solve."""
    f = plant.state_derivatives
    stages = tuple(np.empty(plant.nx) for _ in range(5))

    def rk4(t, x, dt):
        k1, k2, k3, k4, xt = stages
        f(t, x, k1)
        np.multiply(k1, 0.5 * dt, out=xt); xt += x; f(t + 0.5 * dt, xt, k2)
        np.multiply(k2, 0.5 * dt, out=xt); xt += x; f(t + 0.5 * dt, xt, k3)
        np.multiply(k3, dt, out=xt); xt += x; f(t + dt, xt, k4)
        k2 += k3; k2 *= 2.0; k1 += k2; k1 += k4; k1 *= dt / 6.0
        return x + k1

    def dop853(t, x, dt):
        return _dop853_step(lambda tt, xx: f(tt, xx), t, x, dt, rtol, atol) if plant.nx else x

    return rk4 if integrator == "rk4" else dop853


def _run_open_loop(plant, controller, lay, data, h, n_steps, integrator, rtol, atol, done, t0=0.0):
    """A block that measures nothing (inputs from a table, :mod:`orchestrate.cosim.open_loop`): the
    inputs of row ``i`` are written before its outputs are read, so each row shows the outputs under
    that row's inputs (fmpy's convention after an input change). Model Exchange through
    :func:`~orchestrate.plant.events.step_with_events`, Co-Simulation with ``doStep``."""
    me = plant.kind == "ME"
    x = plant.states() if me else None
    substep = _substep(plant, integrator, rtol, atol) if me else None
    xc = np.array(controller.initial_state(), dtype=float)
    none = np.zeros(0)
    out_sl, sig_sl = slice(1, 1 + lay.n_out), slice(1 + lay.n_out, None)
    for i in range(n_steps + 1):
        t = t0 + i * h
        row = data[i % len(data)]
        row[0] = t
        sig = row[sig_sl]
        controller.signals(t, none, xc, out=sig)
        u = sig[lay.cmd_perm]
        plant.set_inputs(u)
        if me:
            if plant.states_reset:
                x = plant.states()
            plant.outputs_at(t, x, u, out=row[out_sl])
        else:
            plant.outputs(out=row[out_sl])
        if not math.isfinite(sum(row.tolist())):
            _check_row(row, lay.names, t)
        done.row_done(i, t)
        if i == n_steps:
            return
        if me:
            x = step_with_events(plant, t, h, x, substep)
            if not math.isfinite(sum(x.tolist())):
                raise NonFiniteError(f"non-finite plant state at t = {t + h:.6g} s")
        else:
            plant.do_step(t, h, u)


def _dop853_step(fun, t, x, h, rtol, atol):
    from scipy.integrate import DOP853   # scipy.integrate costs ~0.3 s to import: only runs that use it pay

    solver = DOP853(fun, t, x, t + h, rtol=rtol, atol=atol)
    for _ in range(MAX_SOLVER_STEPS):
        if solver.status != "running":
            break
        solver.step()
    else:
        if solver.status == "running":
            raise _no_progress(solver, t + h)
    if solver.status != "finished":
        raise SolverError(f"ODE solver failed at t = {solver.t:.6g} s: {solver.status}")
    return solver.y


def _run_sampled_cs(plant, controller, lay, data, h, n_steps, integrator, rtol, atol, done, t0=0.0):
    # The loop body of _record, inlined with names bound once: on a Co-Simulation FMU a step
    # of the plant costs only 3-4 us, so every Python operation here shows in the overhead.
    xc = np.array(controller.initial_state(), dtype=float)
    out_sl, sig_sl = slice(1, 1 + lay.n_out), slice(1 + lay.n_out, None)
    meas_idx, cmd, names = lay.meas_idx, lay.cmd_perm, lay.names
    outputs, do_step = plant.outputs, plant.do_step
    signals, advance = controller.signals, controller.advance
    isfinite, row_done, cap = math.isfinite, done.row_done, len(data)
    for i in range(n_steps + 1):
        t = t0 + i * h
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
        do_step(t, h, sig[cmd])
        xc = advance(t, h, meas, xc)


def _run_continuous(plant, controller, lay, data, h, n_steps, integrator, rtol, atol, done, t0=0.0):
    nx = plant.nx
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

    t, s, t_end = t0, np.concatenate([x0, xc0]), t0 + n_steps * h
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
            if taken == MAX_SOLVER_STEPS:
                raise _no_progress(solver, t0 + i * h)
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
            while i <= n_steps and (t0 + i * h < last if event else t0 + i * h <= last):
                tt = t0 + i * h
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
