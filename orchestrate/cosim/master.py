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
``simulate`` returns a result and does nothing else: writing it to disk (also on failure)
is the caller's job (:func:`orchestrate.scenario.run.run_scenario`). A caller that wants the
rows while the run goes passes a ``sink`` (:class:`RecordSink`, e.g. the result store): it gets
every ``sink.chunk_rows`` rows as they are complete, and the rest before ``simulate`` returns or
raises. With ``keep=False`` the buffer is one chunk used as a ring, so the memory a run needs does
not depend on its stop time (the result then holds only the last row).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Protocol, Sequence

import numpy as np

from orchestrate.cosim.native_loop import NativeBuildError, ensure_built, native_support, run_native
from orchestrate.cosim.record import NonFiniteError, check_row as _check_row
from orchestrate.errors import Interrupted, WmrCosimError, first_line, signals_blocked
from orchestrate.results.result import SimulationResult

__all__ = ["ControllerBlock", "RecordSink", "RecordRows", "SimulationError", "SimulationInterrupted", "SimulationConfigError", "SolverError", "simulate",
           "MODES", "LOOPS"]

MODES = ("sampled", "continuous")
LOOPS = ("auto", "python", "native")
POSE_ROLES = ("x", "y", "theta")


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


def _choose_loop(loop: str, plant, controller, integrator: str, mode: str) -> str:
    """``"native"`` or ``"python"`` for the requested ``loop``; SimulationConfigError if native cannot run the pair."""
    if loop == "python":
        return loop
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
) -> SimulationResult:
    """Run ``controller`` in closed loop with ``plant`` from 0 to ``stop_time`` (s).

    Parameters
    ----------
    plant : :class:`orchestrate.plant.adapter.Plant` (or an object with the same methods).
    controller : a :class:`ControllerBlock`, e.g. ``DixonRegulator``.
    stop_time, step : run length and communication step ``h`` (s).
    mode : ``"sampled"`` or ``"continuous"`` (Model Exchange only); see the module docstring.
    initial_pose : ``(x, y, theta)`` in m, m, rad, set as start values of the pose variables.
    start_values : further start values by FMU variable name (parameters, states).
    integrator : ``"rk4"`` or ``"dop853"`` for a Model Exchange plant in sampled mode.
    rtol, atol : tolerances of the continuous mode (and of ``dop853``).
    progress : ``True`` for a tqdm bar shown after 2 s, or a callable receiving the simulated time.
    loop : ``"python"``, ``"native"`` (the same loop in C, :mod:`orchestrate.cosim.native_loop`: a
        ``CompiledDixonRegulator`` in sampled mode with ``rk4`` or a Co-Simulation plant; the record
        is bit-identical) or ``"auto"`` (native when it can run the pair, else Python).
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
    if not (math.isfinite(stop_time) and stop_time > 0):
        raise SimulationConfigError(f"stop time must be a positive number of seconds, got {stop_time}")
    if not (math.isfinite(step) and 0 < step <= stop_time):
        raise SimulationConfigError(f"step must be in (0, stop time], got {step}")
    if mode == "continuous" and plant.kind != "ME":
        raise SimulationConfigError("continuous mode needs a Model Exchange plant FMU (the controller runs inside its ODE)")
    if integrator not in ("rk4", "dop853"):
        raise SimulationConfigError(f"integrator must be rk4 or dop853, got {integrator!r}")
    if loop not in LOOPS:
        raise SimulationConfigError(f"loop must be one of {', '.join(LOOPS)}, got {loop!r}")
    lay = _layout(plant, controller)
    loop = _choose_loop(loop, plant, controller, integrator, mode)
    n_steps = int(round(stop_time / step))
    if abs(n_steps * step - stop_time) > 1e-9 * stop_time:
        raise SimulationConfigError(f"stop time {stop_time} is not a whole number of steps {step}")
    if not keep and sink is None:
        raise SimulationConfigError("keep=False needs a sink to receive the rows")
    cap = n_steps + 1 if keep else min(n_steps + 1, sink.chunk_rows)
    data = np.full((cap, len(lay.names)), np.nan)
    meta = dict(meta or {}) | {"mode": mode, "step": step, "stop_time": stop_time,
                               "plant": str(plant.path), "plant_interface": plant.kind,
                               "fmi_version": plant.fmi_version, "integrator": integrator if plant.kind == "ME" else "doStep",
                               "loop": loop}
    meta.setdefault("controller", type(controller).__name__)
    if getattr(controller, "setpoint", None) is not None:
        meta.setdefault("setpoint", [float(v) for v in controller.setpoint])
    gains = getattr(controller, "gains", None)
    if gains is not None and hasattr(gains, "__dataclass_fields__"):
        meta.setdefault("gains", {k: float(getattr(gains, k)) for k in gains.__dataclass_fields__})
        meta.setdefault("delta_min", float(getattr(gains, "delta_min", 0.0)))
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
        plant.initialize(sv)
        if loop == "native":
            run_native(plant, controller, lay, data, step, n_steps, done.rows_done)
        else:
            runner = _run_continuous if mode == "continuous" else (_run_sampled_me if plant.kind == "ME" else _run_sampled_cs)
            runner(plant, controller, lay, data, step, n_steps, integrator, rtol, atol, done)
    except KeyboardInterrupt as exc:   # Ctrl-C, or SIGTERM/SIGHUP as orchestrate.errors.SignalReceived
        t = data[(done.n - 1) % cap, 0] if done.n else 0.0
        word = getattr(exc, "word", "interrupted")
        raise SimulationInterrupted(f"{word} at t = {t:.6g} s; {done.n} rows kept",
                                    finish(f"{word} at t = {t:.6g} s"), getattr(exc, "signum", Interrupted.signum)) from None
    except Exception as exc:  # FMI error status, PlantError, NaN/Inf, solver failure, a bug
        msg = first_line(exc)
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


def _run_sampled_me(plant, controller, lay, data, h, n_steps, integrator, rtol, atol, done):
    x = plant.states()
    xc = np.array(controller.initial_state(), dtype=float)
    y = np.empty(lay.n_out)
    u = np.zeros(len(plant.input_roles))
    k1, k2, k3, k4 = (np.empty(plant.nx) for _ in range(4))
    xt = np.empty(plant.nx)
    f = plant.state_derivatives          # inputs are held over the step: written once per step
    for i in range(n_steps + 1):
        t = i * h
        plant.outputs_at(t, x, u, out=y)
        u = _record(y, controller, lay, data, i, t, xc)
        done.row_done(i, t)
        if i == n_steps:
            return
        meas = y[lay.meas_idx]
        plant.set_inputs(u)
        if integrator == "rk4":
            f(t, x, k1)
            np.multiply(k1, 0.5 * h, out=xt); xt += x; f(t + 0.5 * h, xt, k2)
            np.multiply(k2, 0.5 * h, out=xt); xt += x; f(t + 0.5 * h, xt, k3)
            np.multiply(k3, h, out=xt); xt += x; f(t + h, xt, k4)
            k2 += k3; k2 *= 2.0; k1 += k2; k1 += k4; k1 *= h / 6.0
            x += k1
        else:
            x = _dop853_step(lambda tt, xx: f(tt, xx), t, x, h, rtol, atol)
        if plant.needs_completed_step:
            plant.completed_step(t + h, x)
        xc = controller.advance(t, h, meas, xc)
        if not math.isfinite(sum(x.tolist())):
            raise NonFiniteError(f"non-finite plant state at t = {t + h:.6g} s")


def _dop853_step(fun, t, x, h, rtol, atol):
    from scipy.integrate import DOP853   # scipy.integrate costs ~0.3 s to import: only runs that use it pay

    solver = DOP853(fun, t, x, t + h, rtol=rtol, atol=atol)
    while solver.status == "running":
        solver.step()
    if solver.status != "finished":
        raise SolverError(f"ODE solver failed at t = {solver.t:.6g} s: {solver.status}")
    return solver.y


def _run_sampled_cs(plant, controller, lay, data, h, n_steps, integrator, rtol, atol, done):
    # The loop body of _record, inlined with names bound once: on a Co-Simulation FMU a step
    # of the plant costs only 3-4 us, so every Python operation here shows in the overhead.
    xc = np.array(controller.initial_state(), dtype=float)
    out_sl, sig_sl = slice(1, 1 + lay.n_out), slice(1 + lay.n_out, None)
    meas_idx, cmd, names = lay.meas_idx, lay.cmd_perm, lay.names
    outputs, do_step = plant.outputs, plant.do_step
    signals, advance = controller.signals, controller.advance
    isfinite, row_done, cap = math.isfinite, done.row_done, len(data)
    for i in range(n_steps + 1):
        t = i * h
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


def _run_continuous(plant, controller, lay, data, h, n_steps, integrator, rtol, atol, done):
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

    record(0, 0.0, np.concatenate([x0, xc0]))
    done.row_done(0, 0.0)
    from scipy.integrate import DOP853

    solver = DOP853(rhs, 0.0, np.concatenate([x0, xc0]), n_steps * h, rtol=rtol, atol=atol)
    i = 1
    while i <= n_steps:
        msg = solver.step()
        if solver.status == "failed":
            raise SolverError(f"ODE solver failed at t = {solver.t:.6g} s: {msg}")
        if not np.all(np.isfinite(solver.y)):
            raise NonFiniteError(f"non-finite state at t = {solver.t:.6g} s")
        dense = solver.dense_output()
        while i <= n_steps and i * h <= solver.t * (1 + 1e-14):
            t = i * h
            record(i, t, solver.y if t == solver.t else dense(t))
            done.row_done(i, t)
            i += 1
