"""The integrators that advance a Model Exchange plant over one communication step, inputs held.

    from orchestrate.cosim.integrators.factory import make_integrator
    integ = make_integrator("cvode", plant, rtol=1e-8)
    x = integ.advance(t, h, x)             # x(t + h) through the plant's events

Every integrator has the same small interface: ``advance(t, h, x) -> x(t + h)`` with the plant's
inputs already written, its state, time and step events handled on the way (event mode and the
event iteration at each, :meth:`~orchestrate.plant.adapter.Plant.handle_event`), ``name``,
``error_controlled`` and ``describe()``. The master's sampled loop, the open-loop ``simulate`` and
the studies all advance a plant through one of these.

========  ===============  ==========================================================================
solver    error control    events
========  ===============  ==========================================================================
cvode     yes (rtol)       BDF (SUNDIALS CVode, the libraries fmpy ships), Newton with a dense direct
                           linear solver: for stiff plants. Roots of the event indicators located by
                           CVode; restarted after every event and every change of the inputs
                           (:mod:`.cvode`).
dop853    yes (rtol)       scipy's DOP853, an explicit 8th-order method, solved afresh over each
                           communication step; state events located by bisection on re-solved
                           sub-steps to ``EVENT_TOLERANCE`` (:mod:`orchestrate.plant.events`).
rk4       **no**: fixed    one classical RK4 step per communication step (the pinned records and the
          step h           native C loop); events as for dop853. Exact for the kinematic plant's
                           records, wrong or unstable for a stiff plant at a large step.
euler     **no**: fixed    one explicit Euler step per communication step; events as for dop853.
          step h
========  ===============  ==========================================================================

The relative tolerance of ``cvode`` and ``dop853`` defaults to the FMU's ``DefaultExperiment``
``tolerance``, else :data:`DEFAULT_RTOL` (fmpy's default); the absolute tolerance of each state is
the relative one times the state's nominal value (fmpy's rule).

This package's root holds the names and the tolerance rule only (no NumPy, no fmpy: the command
line's parsers import it); :func:`~orchestrate.cosim.integrators.factory.make_integrator` builds one.
"""

from __future__ import annotations

import math
from orchestrate.checks import check_number
from orchestrate.cosim.integrators.base import MAX_SOLVER_STEPS, Integrator, NoProgressError, SolverError

__all__ = ["Integrator", "SOLVERS", "FIXED_STEP", "DEFAULT_SOLVER", "DEFAULT_RTOL", "MAX_SOLVER_STEPS",
           "SolverError", "NoProgressError", "solver_name", "default_tolerance", "resolve_tolerance"]

SOLVERS = ("cvode", "rk4", "dop853", "euler")
#: The solvers that take one fixed step per communication step and do not control their error.
FIXED_STEP = ("rk4", "euler")
DEFAULT_SOLVER = "cvode"
#: fmpy's relative tolerance when the FMU's default experiment gives none.
DEFAULT_RTOL = 1e-5
_ALIASES = {"cvode": "cvode", "rk4": "rk4", "dop853": "dop853", "euler": "euler"}


def solver_name(name: str) -> str:
    """The canonical solver name for ``name`` (case-insensitive: fmpy's ``"CVode"`` and ``"Euler"`` too).

    Parameters
    ----------
    name : str
        A solver name as a user writes it.

    Returns
    -------
    str
        One of :data:`SOLVERS`.

    Raises
    ------
    SolverError
        ``name`` is not one of :data:`SOLVERS`.
    """
    key = str(name).strip().lower()
    if key not in _ALIASES:
        raise SolverError(f"solver must be one of {', '.join(SOLVERS)}, got {name!r}")
    return _ALIASES[key]


def default_tolerance(model_description) -> float | None:
    """The ``tolerance`` of the FMU's ``DefaultExperiment``, or None when it gives none (or a useless one).

    Parameters
    ----------
    model_description : fmpy.model_description.ModelDescription
        The FMU's model description (``defaultExperiment`` is read; anything without it gives None).

    Returns
    -------
    float or None
        The tolerance, when it is a finite number in (0, 1).
    """
    ex = getattr(model_description, "defaultExperiment", None)
    tol = getattr(ex, "tolerance", None) if ex is not None else None
    try:
        tol = float(tol) if tol is not None else None
    except (TypeError, ValueError):
        return None
    return tol if tol is not None and math.isfinite(tol) and 0 < tol < 1 else None


def resolve_tolerance(model_description, rtol: float | None) -> float:
    """``rtol`` if given, else the FMU's default-experiment tolerance, else :data:`DEFAULT_RTOL`.

    Parameters
    ----------
    model_description : fmpy.model_description.ModelDescription
        The FMU's model description.
    rtol : float or None
        The tolerance the user asked for, or None.

    Returns
    -------
    float
        The relative tolerance to integrate with.

    Raises
    ------
    SolverError
        ``rtol`` is given and is not a number in (0, 1).
    """
    if rtol is None:
        return default_tolerance(model_description) or DEFAULT_RTOL
    return check_number(rtol, "the relative tolerance", low=0, high=1, low_open=True, high_open=True,
                        error=SolverError)
