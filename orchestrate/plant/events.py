"""One communication step of a Model Exchange FMU with its events: state, time and step events.

    x = step_with_events(plant, t, h, x, substep)      # substep(t, x, dt) -> x(t + dt), inputs held

The integrator (the master's RK4 step or a DOP853 solve) is ``substep``; this module decides where
to stop it. Over ``[t, t + h]``:

* **time events** -- the step is cut at the FMU's ``nextEventTime`` (announced after initialization
  and after every event iteration) and the FMU enters event mode there;
* **state events** -- after each (sub)step the event indicators are compared with those at its
  start; a sign change (``z > 0`` to ``z <= 0`` or back, FMI 3.0 section 3.1.1) is located by
  bisection on the substep length to :data:`EVENT_TOLERANCE` (the event time is the end of the
  last bracket, after the crossing: the indicator has changed sign there);
* **step events** -- ``completedIntegratorStep`` asks for event mode (or to terminate);

then event mode, the event iteration until the FMU needs no further discrete-state update
(:meth:`~orchestrate.plant.adapter.Plant.handle_event`), continuous-time mode and, when the FMU
says so, the new continuous states. A step without events is the one ``substep(t, x, h)`` call
the master makes anyway, so results without events do not change. ``terminateSimulation`` raises
:class:`~orchestrate.plant.errors.PlantTerminated`.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from orchestrate.plant.errors import PlantError

__all__ = ["EVENT_TOLERANCE", "MAX_EVENTS_PER_STEP", "step_with_events", "crossed", "input_event"]

#: Width [s] of the bracket a state event is located in (bisection on the substep length).
EVENT_TOLERANCE = 1e-10
#: Bound on the events within one communication step (a chattering or Zeno model stops here).
MAX_EVENTS_PER_STEP = 1000


def crossed(z0: np.ndarray, z1: np.ndarray) -> bool:
    """Whether some event indicator changed sign (``z > 0`` on one side, ``z <= 0`` on the other)."""
    return bool(np.any((z0 > 0) != (z1 > 0)))


def input_event(plant, t: float, x: np.ndarray, z_before: np.ndarray | None) -> np.ndarray:
    """The event at a communication point that the inputs just written cause: a relation of the inputs
    (an amplifier's ``V > V_max``) changes sign when a held input jumps, not between two points.

    Parameters
    ----------
    plant : an initialized Model Exchange :class:`~orchestrate.plant.adapter.Plant`, the new inputs written.
    t : the communication point [s].
    x : the states at ``t``.
    z_before : the event indicators at ``(t, x)`` under the inputs before (None: nothing to compare).

    Returns
    -------
    numpy.ndarray
        The states after event mode and the event iteration at ``t`` if some indicator changed sign
        with the inputs (FMI 3.0 section 3.1.1), else ``x`` itself.
    """
    if z_before is None or not plant.nz:
        return x
    if crossed(z_before, plant.event_indicators(t, x)):
        return plant.handle_event(t, x)
    return x


def _locate(plant, t: float, x: np.ndarray, z0: np.ndarray, dt: float,
            substep: Callable) -> tuple[float, np.ndarray]:
    """Bisection on the substep length: the shortest ``dt`` (to EVENT_TOLERANCE) after which some
    indicator has changed sign, and the states there."""
    lo, hi, x_hi = 0.0, dt, None
    while hi - lo > EVENT_TOLERANCE:
        mid = 0.5 * (lo + hi)
        x_mid = substep(t, x, mid)
        if crossed(z0, plant.event_indicators(t + mid, x_mid)):
            hi, x_hi = mid, x_mid
        else:
            lo = mid
    return hi, (substep(t, x, hi) if x_hi is None else x_hi)


def step_with_events(plant, t: float, h: float, x: np.ndarray, substep: Callable) -> np.ndarray:
    """Advance a Model Exchange ``plant`` from ``t`` to ``t + h`` through its events.

    Parameters
    ----------
    plant : an initialized :class:`~orchestrate.plant.adapter.Plant` (Model Exchange), inputs already
        written for the step.
    t, h : start [s] and length [s] of the communication step.
    x : continuous states at ``t`` (FMU units).
    substep : ``substep(t, x, dt) -> x(t + dt)`` with the inputs held.

    Returns
    -------
    The continuous states at ``t + h``.
    """
    t_start, t_end = t, t + h
    eps = 1e-12 * max(1.0, abs(t_end))
    z0 = plant.event_indicators(t, x) if plant.nz else None
    for _ in range(MAX_EVENTS_PER_STEP):
        time_event = plant.next_event_time <= t_end + eps
        t_next = min(t_end, plant.next_event_time) if time_event else t_end
        t_next = max(t_next, t)
        # an uncut step is the very substep(t, x, h) of a loop without events (same rounding)
        dt = h if t_next == t_end and t == t_start else t_next - t
        x_new = substep(t, x, dt) if t_next > t else x
        state_event = False
        if plant.nz:
            z1 = plant.event_indicators(t_next, x_new)
            if crossed(z0, z1):
                dt, x_new = _locate(plant, t, x, z0, t_next - t, substep)
                t_next, state_event, time_event = t + dt, True, False
        step_event = plant.needs_completed_step and plant.completed_step(t_next, x_new)
        t, x = t_next, x_new
        if state_event or time_event or step_event:
            x = plant.handle_event(t, x)
            if plant.nz:
                z0 = plant.event_indicators(t, x)
        elif plant.nz:
            z0 = z1
        if t >= t_end - eps:
            return x
    raise PlantError(f"{plant.path.name}: more than {MAX_EVENTS_PER_STEP} events between t = {t_end - h:.6g} s "
                     f"and {t_end:.6g} s (a chattering model?)")
