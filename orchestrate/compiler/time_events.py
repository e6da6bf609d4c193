"""Time events (``sample(start, interval)``) of a lowered model: the next instant as a CasADi function.

:mod:`.event_lowering` turns each ``sample(start, interval)`` into a hidden counter ``n_j`` of the
instants passed and the next instant ``T_j = start + pre(n_j) interval``, and gates every sample by
a hidden switch ``__wmr_on`` that the FMU sets to 1 once its initialization is done. This module
takes the solved ``T_j`` and builds what the FMU needs at run time (:class:`~.ode.Events`):

* ``next_time(t, x, u, p, d) = min_j T_j``, the ``nextEventTime`` of ``fmi3UpdateDiscreteStates``
  (``fmi2NewDiscreteStates``) and the time at which the Co-Simulation integrator stops
  (``c/wmr_dopri5.h``); it is evaluated by the same generated code as the condition
  ``time >= T_j``, so an importer that sets the time to ``nextEventTime`` fires the sample exactly;
* the index of ``__wmr_on`` in the held vector ``d``.

The start and the interval must be parameter expressions (Modelica 3.5, 3.7.5): a ``T_j`` that
depends on the time, the states or the inputs is refused, as is an interval that is not positive
at the default parameters.
"""

from __future__ import annotations

from typing import Callable

import casadi as ca

from orchestrate.compiler.event_lowering import Lowered

__all__ = ["next_time_function"]


def next_time_function(lowered: Lowered, solution: dict, args: list, n_modes: int, strip: Callable[[str], str],
                       fail: Callable, defaults: list) -> tuple[ca.Function | None, int | None]:
    """``(next_time, index of __wmr_on in d)`` of a lowered model, ``(None, None)`` without ``sample()``.

    Parameters
    ----------
    lowered : what :func:`~.event_lowering.lower_events` added.
    solution : the solved algebraics (``{plain name: SX}``).
    args : the symbols ``(t, x, u, p, d)`` of the model's functions.
    n_modes : number of modes at the head of ``d``.
    strip : flat name -> plain name (without the wrapper prefix).
    fail : raises the front end's one-line error.
    defaults : ``[x0, u0, p0]``, at which the intervals are checked to be positive.

    Returns
    -------
    next_time : ``min_j T_j`` as a function of ``(t, x, u, p, d)``, or None.
    enable : index of ``__wmr_on`` in ``d``, or None.
    """
    if not lowered.samples:
        return None, None
    t, x, u = args[0], args[1], args[2]
    instants = []
    for s in lowered.samples:
        e = solution[strip(s.time)]
        if ca.depends_on(e, ca.vertcat(t, x, u)):
            fail(f"unsupported construct: '{s.text}' whose start or interval depends on the time, the states or "
                 f"the inputs (they must be parameter expressions)")
        instants.append(e)
    nxt = instants[0]
    for e in instants[1:]:
        nxt = ca.fmin(nxt, e)
    function = ca.Function("next_time", args, [nxt], ["t", "x", "u", "p", "d"], ["t_next"])
    for s, instant in zip(lowered.samples, instants):   # the interval: T_j after one instant minus before
        count = lowered.discrete.index(s.count)
        probe = ca.Function("probe", args, [instant])
        d0 = [0.0] * (n_modes + len(lowered.discrete))
        d1 = list(d0)
        d1[n_modes + count] = 1.0
        first, second = (float(probe(0.0, *defaults, d)) for d in (d0, d1))
        if not second > first:
            fail(f"unsupported construct: '{s.text}' with an interval that is not positive "
                 f"({second - first!r} at the default parameters)")
    return function, n_modes + lowered.discrete.index(lowered.enable)
