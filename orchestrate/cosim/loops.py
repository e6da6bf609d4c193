"""The master's Python loops: one communication step after another, the record filled row by row.

    run_sampled_me(plant, controller, lay, data, grid, integ, done)

:func:`~orchestrate.cosim.master.simulate` checks the arguments, chooses the loop and maps the
failures; the loops here do the stepping. Each takes the plant (initialized), the controller block
(the protocol of :mod:`orchestrate.controllers.block`), the record's :class:`~orchestrate.cosim.record.Layout`,
its buffer ``data`` (row ``i`` in ``data[i % len(data)]``), the communication points (:class:`Grid`)
and the :class:`~orchestrate.cosim.record.RecordRows` ``done`` told of each complete row. They raise
what the plant, the controller or the solver raise (the rows before the failure complete), and
:class:`~orchestrate.plant.errors.PlantTerminated` after writing the row at the FMU's termination.

* :func:`run_sampled_me` -- sampled mode, Model Exchange: the commands held over each step, the plant
  advanced by an integrator of :mod:`orchestrate.cosim.integrators` (RK4 on a plant without events
  through the one step function :func:`~orchestrate.cosim.integrators.fixed.rk4_step`);
* :func:`run_sampled_cs` -- sampled mode, Co-Simulation: ``doStep``;
* :func:`run_open_loop` -- a block that measures nothing (inputs from a table);
* :func:`run_continuous` -- the controller inside the ODE, the joint state by DOP853.
"""

from __future__ import annotations

import math

import numpy as np

from orchestrate.cosim.integrators import NoProgressError, SolverError
from orchestrate.cosim.integrators import base as integrators_base
from orchestrate.cosim.integrators.fixed import make_stages, rk4_step
from orchestrate.cosim.record import Layout, NonFiniteError, check_row
from orchestrate.plant.errors import PlantTerminated
from orchestrate.plant.events import EVENT_TOLERANCE, crossed

__all__ = ["Grid", "record_row", "terminated_row", "run_sampled_me", "run_sampled_cs", "run_open_loop",
           "run_continuous", "continuous_event", "no_progress"]


class Grid:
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

def no_progress(solver, target: float) -> NoProgressError:
    return NoProgressError(f"no progress: the ODE solver took {integrators_base.MAX_SOLVER_STEPS} steps (the last "
                           f"{solver.step_size:.3g} s) "
                           f"without reaching t = {target:.6g} s from t = {solver.t:.6g} s")

def record_row(plant_out: np.ndarray, controller, lay: Layout, data: np.ndarray, i: int, t: float,
            xc: np.ndarray) -> np.ndarray:
    """Fill row ``i``: time, plant outputs, controller signals; return the controller's commands."""
    row = data[i % len(data)]
    row[0] = t
    row[1:1 + lay.n_out] = plant_out
    sig = row[1 + lay.n_out:]
    controller.signals(t, plant_out[lay.meas_idx], xc, out=sig)
    if not math.isfinite(sum(row.tolist())):   # cheapest whole-row test (0.25 µs); names the column below
        check_row(row, lay.names, t)
    return sig[lay.cmd_perm]                     # the commands are the first signals


def terminated_row(plant, controller, lay: Layout, data: np.ndarray, i: int, t_end: float, done,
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
        check_row(row, lay.names, t_end)
    done.row_done(i, t_end)

def run_sampled_me(plant, controller, lay, data, grid: Grid, integ, done):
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
        u = record_row(y, controller, lay, data, i, t, xc)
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
            terminated_row(plant, controller, lay, data, i + 1, exc.time, done, t, xc, meas.copy())
            raise
        xc = controller.advance(t, h, meas, xc)
        if not math.isfinite(sum(x.tolist())):
            raise NonFiniteError(f"non-finite plant state at t = {t + h:.6g} s")


def run_open_loop(plant, controller, lay, data, grid: Grid, integ, done):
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
            terminated_row(plant, controller, lay, data, i, exc.time, done)
            raise
        if not math.isfinite(sum(row.tolist())):
            check_row(row, lay.names, t)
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
            terminated_row(plant, controller, lay, data, i + 1, exc.time, done, t)
            raise
        if me and not math.isfinite(sum(x.tolist())):
            raise NonFiniteError(f"non-finite plant state at t = {t + h:.6g} s")


def run_sampled_cs(plant, controller, lay, data, grid: Grid, integ, done):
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
            check_row(row, names, t)
        row_done(i, t)
        if i == n_steps:
            return
        hi = h if (uniform or i < n_steps - 1) else grid.last_h
        try:
            do_step(t, hi, sig[cmd])
        except PlantTerminated as exc:
            terminated_row(plant, controller, lay, data, i + 1, exc.time, done, t, xc, meas.copy())
            raise
        xc = advance(t, hi, meas, xc)

def run_continuous(plant, controller, lay, data, grid: Grid, rtol, atol, done):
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
        record_row(y, controller, lay, data, i, t, s[nx:])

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
            if taken == integrators_base.MAX_SOLVER_STEPS:
                raise no_progress(solver, grid.time(i))
            msg = solver.step()
            taken += 1
            if solver.status == "failed":
                raise SolverError(f"ODE solver failed at t = {solver.t:.6g} s: {msg}")
            if not np.all(np.isfinite(solver.y)):
                raise NonFiniteError(f"non-finite state at t = {solver.t:.6g} s")
            dense = solver.dense_output()
            t_stop, s_stop, event = solver.t, solver.y, False
            if events:
                t_stop, s_stop, event, z0 = continuous_event(plant, solver, dense, z0, indicators, bound < t_end)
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


def continuous_event(plant, solver, dense, z0, indicators, time_event_at_bound: bool):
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
