"""Building an integrator for a plant: :func:`make_integrator` (see :mod:`orchestrate.cosim.integrators`)."""

from __future__ import annotations

from typing import Callable

import numpy as np

from orchestrate.cosim.integrators import FIXED_STEP, resolve_tolerance, solver_name
from orchestrate.cosim.integrators import base
from orchestrate.cosim.integrators.base import IndicatorsAtEnd, NoProgressError, SolverError
from orchestrate.cosim.integrators.fixed import euler_step, make_stages, rk4_step
from orchestrate.plant.events import input_event, step_with_events

__all__ = ["make_integrator", "dop853_solve", "rk4_step"]


def dop853_solve(fun: Callable, t: float, x: np.ndarray, h: float, rtol: float, atol) -> np.ndarray:
    """``x(t + h)`` of ``x' = fun(t, x)`` by scipy's DOP853 (at most :data:`MAX_SOLVER_STEPS` steps)."""
    from scipy.integrate import DOP853   # scipy.integrate costs ~0.3 s to import: only runs that use it pay

    solver = DOP853(fun, t, x, t + h, rtol=rtol, atol=atol)
    limit = base.MAX_SOLVER_STEPS
    for _ in range(limit):
        if solver.status != "running":
            break
        solver.step()
    else:
        if solver.status == "running":
            raise NoProgressError(f"no progress: the ODE solver took {limit} steps (the last "
                                  f"{solver.step_size:.3g} s) without reaching t = {t + h:.6g} s from "
                                  f"t = {solver.t:.6g} s")
    if solver.status != "finished":
        raise SolverError(f"ODE solver failed at t = {solver.t:.6g} s: {solver.status}")
    return solver.y


class _StepIntegrator:
    """A one-shot ``substep(t, x, dt) -> x(t + dt)`` (RK4, Euler or a DOP853 solve) over a communication
    step; events located by :func:`~orchestrate.plant.events.step_with_events` (bisection on the
    sub-step length). Without events the step is the one substep call (the pinned arithmetic)."""

    def __init__(self, name: str, plant, substep: Callable, error_controlled: bool, rtol: float | None):
        self.name, self.plant, self.substep = name, plant, substep
        self.error_controlled, self.rtol = error_controlled, rtol
        # known after initialization (a time event announced then counts); an FMU without events
        # then never gets one: its events would come only from indicators, discrete inputs or steps
        self.events = bool(getattr(plant, "has_events", False))
        self._end = IndicatorsAtEnd(plant)

    def inputs_written(self, t: float, x: np.ndarray) -> np.ndarray:
        """The states at ``t`` after the event the inputs just written cause, if they cause one (a relation
        of the inputs changed sign): call it before reading outputs that must show the new inputs."""
        if not self.events:
            return x
        x = self._end.consumed(t, input_event(self.plant, t, x, self._end.before(t)))
        return x

    def advance(self, t: float, h: float, x: np.ndarray) -> np.ndarray:
        if not self.events:
            return self.substep(t, x, h)
        x = input_event(self.plant, t, x, self._end.before(t))
        x = step_with_events(self.plant, t, h, x, self.substep)
        self._end.record(t + h, x)
        return x

    def describe(self) -> dict:
        return {"solver": self.name, "error_controlled": self.error_controlled,
                "relative_tolerance": self.rtol if self.error_controlled else None}


def _fixed(name: str, plant) -> _StepIntegrator:
    f = plant.state_derivatives
    stages = make_stages(plant.nx)
    method = rk4_step if name == "rk4" else euler_step

    def substep(t, x, dt):
        return method(f, t, x, dt, stages) if plant.nx else x
    return _StepIntegrator(name, plant, substep, False, None)


def _dop853(plant, rtol: float, atol) -> _StepIntegrator:
    f = plant.state_derivatives

    def substep(t, x, dt):
        return dop853_solve(lambda tt, xx: f(tt, xx), t, x, dt, rtol, atol) if plant.nx else x
    return _StepIntegrator("dop853", plant, substep, True, rtol)


class _CVode:
    """:class:`~orchestrate.cosim.integrators.cvode.CVodeIntegrator` with its ``describe``."""

    name, error_controlled = "cvode", True

    def __init__(self, plant, rtol: float, atol):
        from orchestrate.cosim.integrators.cvode import CVodeIntegrator

        self.rtol = rtol
        self.impl = CVodeIntegrator(plant, rtol, atol, max_steps=base.MAX_SOLVER_STEPS)
        self.advance = self.impl.advance

    def inputs_written(self, t: float, x: np.ndarray) -> np.ndarray:
        return self.impl.inputs_written(t, x)

    def describe(self) -> dict:
        return {"solver": "cvode", "error_controlled": True, "relative_tolerance": self.rtol,
                "solver_statistics": self.impl.statistics()}

    def free(self) -> None:
        self.impl.free()


def make_integrator(solver: str, plant, rtol: float | None = None, atol: float | None = None):
    """The integrator ``solver`` over an initialized Model Exchange ``plant``.

    Parameters
    ----------
    solver : one of :data:`SOLVERS` (case-insensitive).
    plant : an initialized :class:`~orchestrate.plant.adapter.Plant` (Model Exchange).
    rtol : relative tolerance of the error-controlled solvers; None: the FMU's default experiment's,
        else :data:`DEFAULT_RTOL`. Ignored by the fixed-step ones.
    atol : absolute tolerance of every state; None: ``rtol`` times each state's nominal value.

    Returns
    -------
    Integrator
        With ``advance(t, h, x)``, ``name``, ``error_controlled`` and ``describe()``.
    """
    name = solver_name(solver)
    if name in FIXED_STEP:
        return _fixed(name, plant)
    tol = resolve_tolerance(plant.model_description, rtol)
    if name == "dop853":
        scale = atol if atol is not None else tol * (plant.state_nominals() if plant.nx else np.ones(0))
        return _dop853(plant, tol, scale)
    return _CVode(plant, tol, atol)
