"""Events: the :class:`~orchestrate.compiler.ode.Events` of a lowered model (indicators with
hysteresis, the update of the modes and discrete values, start values by the event iteration)."""

from __future__ import annotations

import math

import casadi as ca

from ..event_lowering import Lowered
from ..time_events import next_time_function
from ..ode import DiscreteVariable, Events, Variable
from .dae import Dae, column
from .text import strip_top

_RELATION = {">": lambda z: z > 0, ">=": lambda z: z >= 0, "<": lambda z: z < 0, "<=": lambda z: z <= 0}
#: Passes of the event iteration at the start values: the C layer's WMR_EV_MAX_ITER (c/wmr_events.h),
#: so a model the front end accepts is one whose FMU's iteration converges too (a test checks both agree).
MAX_EVENT_ITERATIONS = 100
#: Hysteresis of a relation with an event indicator, relative to 1 + |lhs| + |rhs|: far above the
#: rounding of ``lhs - rhs`` (1e-16 relative), so a switched mode's indicator is on its own side, and
#: small against any tolerance of interest. An importer's overshoot past the root does not matter: it
#: is in the direction of the crossing (the switched indicator is then further on its side).
HYSTERESIS = 1e-10


def _mode_update(op: str, z: ca.SX, scale: ca.SX, m: ca.SX) -> tuple[ca.SX, ca.SX]:
    """(event indicator, next mode) of a relation ``lhs op rhs`` with ``z = lhs - rhs`` and mode ``m``.

    With ``s = z`` for ``>``/``>=`` and ``s = -z`` for ``<``/``<=`` the relation is true for
    ``s > 0``; the indicator is ``r = s + eps`` while the mode is true and ``s - eps`` while it is
    false (``eps = HYSTERESIS * (1 + |lhs| + |rhs|)``), and at an event the mode becomes
    ``r > 0`` (true before) or ``r >= 0`` (false before). So an importer that stops exactly on
    ``r = 0`` still switches the mode, the switched mode's indicator is ``2 eps`` away from zero
    on its own side (no toggling in the event iteration), and the relation switches within
    ``eps`` of its exact threshold (``>`` and ``>=`` differ only there).
    """
    s = z if op in (">", ">=") else -z
    eps = HYSTERESIS * (1 + scale)
    r = s + (2 * m - 1) * eps
    return r, ca.if_else(m, r > 0, r >= 0)


def take_held(dae: Dae, lowered: Lowered) -> list[ca.SX]:
    """Remove the held event symbols (modes, then pre values) from the algebraic unknowns."""
    names = [strip_top(m.name) for m in lowered.modes] + [strip_top(lowered.pre[n]) for n in lowered.discrete]
    index = {n: i for i, n in enumerate(dae.algebraics)}
    syms = [dae.alg_syms[index[n]] for n in names]
    keep = [i for i, n in enumerate(dae.algebraics) if n not in set(names)]
    dae.algebraics = [dae.algebraics[i] for i in keep]
    dae.alg_syms = [dae.alg_syms[i] for i in keep]
    return syms


def build_events(dae: Dae, solution: dict[str, ca.SX], lowered: Lowered, flat_class, args: list[ca.SX],
            defaults: list[list[float]], var, outputs: set[str], fail) -> Events:
    """The :class:`Events` of a lowered model: indicators, the update of ``d`` and its start values.

    The indicators are the relations' ``lhs - rhs`` that depend on the time, states or inputs
    (the others change only at events, where the update re-evaluates them). The start values
    of ``d`` are the fixed point of the event iteration at the defaults (``pre(v) = v.start``
    first), the values the FMU starts from.
    """
    t, x, u = args[0], args[1], args[2]
    continuous_args = ca.vertcat(t, x, u)
    z = [solution[strip_top(m.indicator)] for m in lowered.modes]
    continuous = [k for k, zk in enumerate(z) if ca.depends_on(zk, continuous_args)
                  and lowered.modes[k].name not in lowered.time_modes]  # time events: no indicator
    d = args[4]
    next_values = []
    for k, (m, zk) in enumerate(zip(lowered.modes, z)):
        if k in continuous:   # hysteresis: see _mode_update
            z[k], nxt = _mode_update(m.op, zk, solution[strip_top(m.scale)], d[k])
        else:                 # a relation of discrete values only: exact
            nxt = _RELATION[m.op](zk)
        next_values.append(ca.SX(nxt))
    types = [flat_class.symbols[n].type.name for n in lowered.discrete]
    for n, kind in zip(lowered.discrete, types):
        e = solution[strip_top(n)]
        next_values.append(e != 0 if kind == "Boolean" else e)
    indicators = ca.Function("indicators", args, [column([z[k] for k in continuous])],
                             ["t", "x", "u", "p", "d"], ["z"])
    update = ca.Function("update", args, [column(next_values)], ["t", "x", "u", "p", "d"], ["d_next"])

    n_modes = len(lowered.modes)
    d0 = [0.0] * n_modes + [float(var(strip_top(n), strip_top(n)).start) for n in lowered.discrete]
    events = Events(discrete=[], n_modes=n_modes, indicators=indicators, update=update,
                    relations=[lowered.modes[k].text for k in continuous])
    d = events.iterate(0.0, *defaults, d0, MAX_EVENT_ITERATIONS)
    if d is None:
        fail(f"the event iteration at the start values finds no fixed point in {MAX_EVENT_ITERATIONS} passes")
    if not all(math.isfinite(v) for v in d):
        fail("the event iteration at the start values gives a non-finite discrete value")
    held = [Variable(name=strip_top(m.name), description=f"mode of '{m.text}'", start=d[k])
            for k, m in enumerate(lowered.modes)]
    held += [Variable(name=strip_top(lowered.pre[n]), description=f"pre({strip_top(n)})", start=d[n_modes + j])
             for j, n in enumerate(lowered.discrete)]
    observed = []
    for j, (n, kind) in enumerate(zip(lowered.discrete, types)):
        if n in lowered.hidden_conditions:
            continue
        v = var(strip_top(n), strip_top(n))
        observed.append(DiscreteVariable(name=v.name, unit=v.unit, description=v.description,
                                         start=d[n_modes + j], index=n_modes + j, type=kind,
                                         output=v.name in outputs))
    events.discrete, events.observed = held, observed
    events.next_time, events.enable = next_time_function(lowered, solution, args, n_modes, strip_top, fail, defaults)
    return events
