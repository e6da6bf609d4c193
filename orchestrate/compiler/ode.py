"""The explicit ODE handed from the Modelica front end to the FMU writer.

An :class:`ExplicitODE` is the contract between :mod:`orchestrate.compiler.frontend`
(Modelica -> equations solved for ``[der(x); algebraics]``) and
:mod:`orchestrate.compiler.fmu_writer` (explicit ODE -> FMI 3.0 Model Exchange FMU):

    xdot = f(t, x, u, p)        y = g(t, x, u, p)

Every variable carries the unit and description of its Modelica declaration so the
FMU's modelDescription.xml can show them.

A model with events (if-expressions, relations, ``when``, ``pre``: see :class:`Events`)
carries a vector ``d`` of discrete values held constant between events, and then

    xdot = f(t, x, u, p, d)     y = g(t, x, u, p, d)
    z = indicators(t, x, u, p, d)          d_next = update(t, x, u, p, d)

A model without events has ``events is None`` and the four-argument ``rhs`` of before.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca

from orchestrate.checks import is_number


@dataclass(frozen=True)
class Variable:
    """One scalar variable of the model.

    ``name`` is the flattened Modelica name (for example ``"theta"`` or
    ``"motR.i"``); ``unit`` an SI unit string (``""`` if dimensionless);
    ``start`` the start value (initial state, default input, parameter value); ``nominal`` the
    Modelica ``nominal`` attribute (a positive number: the scale an importer's integrator takes the
    absolute tolerance of a state from, ``rtol * nominal``), None when the model gives none.
    """

    name: str
    unit: str = ""
    description: str = ""
    start: float = 0.0
    nominal: float | None = None


def nominal_problem(nominal: object) -> str | None:
    """Why ``nominal`` cannot be a variable's nominal value (FMI 2.0 and 3.0: a number > 0), or None.

    Parameters
    ----------
    nominal : object
        The value (None: not given, accepted).

    Returns
    -------
    str or None
        The cause in a few words, None if the value is acceptable.
    """
    if nominal is None:
        return None
    if not is_number(nominal):
        return f"the nominal value must be a number, not {nominal!r}"
    if not (math.isfinite(nominal) and nominal > 0):
        return f"the nominal value must be a positive finite number, not {nominal!r}"
    return None


@dataclass(frozen=True)
class Experiment:
    """The Modelica ``experiment`` annotation (Modelica 3.6, section 18.4) -> ``<DefaultExperiment>``.

    Every field is optional (None: not given); an FMU carries only the attributes given.

    Attributes
    ----------
    start_time, stop_time : float or None
        ``StartTime`` and ``StopTime`` [s] (``startTime``, ``stopTime``).
    interval : float or None
        ``Interval`` [s], the output interval (``stepSize``).
    tolerance : float or None
        ``Tolerance``, the relative tolerance of the integrator (``tolerance``).
    """

    start_time: float | None = None
    stop_time: float | None = None
    interval: float | None = None
    tolerance: float | None = None

    def problems(self) -> list[str]:
        """What makes this experiment malformed (empty: nothing): a value that is not a finite number,
        ``Interval <= 0``, ``Tolerance <= 0``, ``StopTime < StartTime``.

        Returns
        -------
        list of str
            One cause per problem, in words.
        """
        found = []
        for label, value in (("StartTime", self.start_time), ("StopTime", self.stop_time),
                             ("Interval", self.interval), ("Tolerance", self.tolerance)):
            if value is not None and not (is_number(value) and math.isfinite(value)):
                found.append(f"experiment {label}={value!r} is not a finite number")
        if found:
            return found
        for label, value in (("Interval", self.interval), ("Tolerance", self.tolerance)):
            if value is not None and not value > 0:
                found.append(f"experiment {label}={value!r} must be positive")
        start = 0.0 if self.start_time is None else self.start_time
        if self.stop_time is not None and self.stop_time < start:
            found.append(f"experiment StopTime={self.stop_time!r} is before StartTime={start!r}")
        return found


@dataclass(frozen=True)
class DiscreteVariable(Variable):
    """A Modelica discrete variable (``Boolean``, ``Integer`` or ``discrete Real``) shown by the FMU.

    ``index`` is its position in the held vector ``d`` of :class:`Events` (its value between
    events is ``d[index]``); ``type`` is ``"Boolean"``, ``"Integer"`` or ``"Real"``; ``output``
    says whether it is a top-level ``output`` of the model (else it is a local variable).
    """

    index: int = 0
    type: str = "Real"
    output: bool = False


@dataclass
class Events:
    """State events and discrete states of a model (Modelica 3.5, sections 8.5 and 8.6).

    ``discrete`` is the held vector ``d = [modes; pre values]``: one Boolean mode (0 or 1) per
    relation that is not inside ``noEvent`` (``m_k`` replaces ``lhs > rhs`` between events), then
    the value at the last event of every discrete variable. Their ``start`` values are a fixed
    point of ``update`` at the default parameters, inputs and initial states.

    ``indicators`` maps ``(t, x, u, p, d)`` to the event indicators ``z`` (``lhs - rhs`` of the
    relations whose value can change continuously; ``relations[k]`` is the Modelica text of
    indicator ``k``). ``update`` maps ``(t, x, u, p, d)`` to ``d_next``: every mode re-evaluated from
    its relation and every discrete variable from its equation with ``pre(v) = d``. The event
    iteration (:meth:`iterate`; at run time ``wmr_ev_iterate`` in ``c/wmr_events.h``) settles the
    modes first, the pre values held, then sets ``pre(v) := v`` and repeats until nothing changes.
    ``observed`` are the discrete variables the FMU shows (their values are entries of ``d``).
    ``next_time`` (time events, ``sample()``: :mod:`.time_events`) maps ``(t, x, u, p, d)`` to the next
    instant of a time event; ``enable`` is the index in ``d`` of the switch that the FMU sets to 1
    after its initialization (no time event fires before). Both are None without time events.
    """

    discrete: list[Variable]
    n_modes: int
    indicators: ca.Function
    update: ca.Function
    relations: list[str]
    observed: list[DiscreteVariable] = field(default_factory=list)
    next_time: ca.Function | None = None
    enable: int | None = None

    def iterate(self, t: float, x, u, p, d, max_passes: int = 100) -> list[float] | None:
        """The event iteration from ``d`` at ``(t, x, u, p)``: the fixed point, or None after
        ``max_passes`` passes. A pass takes ``d_next = update(d)``; if a mode changed, only the
        modes are replaced (pre values held: they are the values before the event), else the
        pre values are (``pre(v) := v``); no change ends the iteration."""
        d = [float(v) for v in d]
        m = self.n_modes
        for _ in range(max_passes):
            nxt = [float(v) for v in ca.vertsplit(self.update(t, x, u, p, d))]
            if nxt[:m] != d[:m]:
                d = nxt[:m] + d[m:]
            elif nxt[m:] != d[m:]:
                d = d[:m] + nxt[m:]
            else:
                return d
        return None


@dataclass
class ExplicitODE:
    """An explicit ODE ``xdot = f(t, x, u, p)``, outputs ``y = g(t, x, u, p)``.

    ``rhs`` is a :class:`casadi.Function` with inputs ``(t, x, u, p)`` and outputs
    ``(xdot, y)``, all dense column vectors ordered as ``states``, ``inputs``,
    ``parameters`` and ``outputs``. An output whose name equals a state's name is
    that state itself exposed with causality ``output`` (its ``y`` entry is the state).
    ``time_dependent`` says whether ``rhs`` depends explicitly on ``t``.
    With ``events`` (:class:`Events`), ``rhs`` has a fifth input ``d``, the held discrete vector.
    ``experiment`` is the model's ``experiment`` annotation (:class:`Experiment`), None without one.
    """

    name: str
    description: str
    states: list[Variable]
    inputs: list[Variable]
    outputs: list[Variable]
    parameters: list[Variable]
    rhs: ca.Function
    time_dependent: bool = False
    source_files: list[str] = field(default_factory=list)
    events: Events | None = None
    experiment: Experiment | None = None

    @property
    def model_identifier(self) -> str:
        """A C identifier for the FMU: ``WMR.Plants.Kinematic`` -> ``WMR_Plants_Kinematic``."""
        return self.name.replace(".", "_")
