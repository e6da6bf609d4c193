"""What every integrator shares: the interface the master asks for, the solver errors and the step limit."""

from __future__ import annotations

from typing import Protocol

import numpy as np

from orchestrate.errors import WmrCosimError

__all__ = ["Integrator", "SolverError", "NoProgressError", "MAX_SOLVER_STEPS"]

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
        """The plant's states at ``t + h`` from ``x`` at ``t``, through its events."""
        ...

    def describe(self) -> dict:
        """``solver``, ``error_controlled``, ``relative_tolerance`` (and statistics) for the run's metadata."""
        ...
