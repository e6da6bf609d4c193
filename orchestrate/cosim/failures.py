"""The one-line message of a failed run, naming the likely cause when the failure looks like divergence.

    msg = failure_message(exc, gains, step, t, open_loop=False, solver="rk4")

:func:`~orchestrate.cosim.master.simulate` words every failure of a run with it (then adds the
block's own ``failure_note``), and :func:`~orchestrate.scenario.run.run_scenario` a record found
non-finite after the run; in closed loop the likely cause is the controller's gains and the step (and,
with a fixed-step solver, the plant's stiffness), open loop the solver and the step. Re-exported by
:mod:`orchestrate.cosim.master`.
"""

from __future__ import annotations

from dataclasses import asdict, is_dataclass
from typing import Any, Mapping

from fmpy.fmi1 import FMICallException

from orchestrate.checks import is_number
from orchestrate.cosim.integrators import FIXED_STEP
from orchestrate.errors import first_line

__all__ = ["failure_message"]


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
