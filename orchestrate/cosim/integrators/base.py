"""What every integrator shares: the interface the master asks for, the solver errors and the step limit."""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

from orchestrate.errors import WmrCosimError

if TYPE_CHECKING:
    import numpy as np

__all__ = ["Integrator", "SolverError", "NoProgressError", "MAX_SOLVER_STEPS", "IndicatorsAtEnd"]

#: Most internal steps an error-controlled solver may take to reach one stop time before the run is
#: ended as making no progress (a smooth closed loop takes 1-50; a stiff or exploding one far more).
MAX_SOLVER_STEPS = 5000


class SolverError(WmrCosimError, ArithmeticError):
    """The ODE solver of a Model Exchange plant failed (inside a run: reported as a run failure)."""


class NoProgressError(SolverError):
    """The ODE solver took :data:`MAX_SOLVER_STEPS` steps without reaching the next stop time."""


class Integrator(Protocol):
    """What the master asks of an integrator: advance the plant over a step with its inputs held."""

    name: str
    error_controlled: bool

    def advance(self, t: float, h: float, x: np.ndarray) -> np.ndarray:
        """The plant's states at ``t + h`` from ``x`` at ``t``, through its events.

        Parameters
        ----------
        t : float
            Start of the step [s].
        h : float
            Step [s].
        x : ndarray
            The plant's states at ``t``.

        Returns
        -------
        ndarray
            The states at ``t + h``.
        """
        ...

    def inputs_written(self, t: float, x: np.ndarray) -> np.ndarray:
        """The states at ``t`` after the event the inputs just written cause (else ``x``).

        Parameters
        ----------
        t : float
            The time the inputs were written [s].
        x : ndarray
            The plant's states at ``t``.

        Returns
        -------
        ndarray
            The states after that event, or ``x``.
        """
        ...

    def describe(self) -> dict:
        """``solver``, ``error_controlled``, ``relative_tolerance`` (and statistics) for the run's metadata.

        Returns
        -------
        dict
            JSON-ready entries for ``summary.json``.
        """
        ...


class IndicatorsAtEnd:
    """The event indicators where the last step ended, under the inputs it was taken with: compared at
    the next step's start with those under the new inputs (:func:`~orchestrate.plant.events.input_event`)."""

    __slots__ = ("plant", "t", "z")

    def __init__(self, plant):
        self.plant = plant
        self.t, self.z = (plant.time, plant.event_indicators(plant.time, plant.states())) if plant.nz else (None, None)

    def before(self, t: float) -> np.ndarray | None:
        """The indicators of the step that ended at ``t`` (None if the last one ended elsewhere)."""
        if self.z is None or self.t is None or abs(t - self.t) > 1e-12 * max(1.0, abs(t)):
            return None
        return self.z

    def record(self, t: float, x: np.ndarray) -> None:
        """The indicators at ``(t, x)`` under the inputs now written."""
        if self.plant.nz:
            self.t, self.z = t, self.plant.event_indicators(t, x)

    def consumed(self, t: float, x: np.ndarray) -> np.ndarray:
        """The inputs written at ``t`` were checked (and their event handled): the indicators under them
        become the reference of the next check; returns ``x``."""
        self.record(t, x)
        return x
