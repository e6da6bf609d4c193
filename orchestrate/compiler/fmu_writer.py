"""Explicit ODE -> FMI 3.0 Model Exchange FMU, through CasADi's ``DaeBuilder`` export.

:func:`write_me_fmu` turns an :class:`~orchestrate.compiler.ode.ExplicitODE`
``xdot = f(t, x, u, p), y = g(t, x, u, p)`` into an FMI 3.0 Model Exchange FMU:
CasADi 3.8.2 ``DaeBuilder.export_fmu`` generates the C code of the model, its
forward/adjoint derivatives and an FMI 3 wrapper; this module then works around
the defects of that export (each one checked by ``tests/compiler/test_fmu_writer_me.py``):

* ``eq()`` (the only way to give DaeBuilder an equation) adds helper variables
  ``__assign__der(x)__`` whose names break the ``structured`` naming convention:
  they are local, never computed and never referenced, so they are dropped from
  ``modelDescription.xml`` (their memory slots stay in the C code, unused).
* Variables carry ``unit`` but there is no ``<UnitDefinitions>``: added, with the
  SI base-unit exponents where the unit string can be parsed.
* Outputs with ``initial="exact"`` (states exposed as outputs) are listed as
  ``<InitialUnknown>``: the list is rebuilt by the FMI 3.0 rules.
* The ``dependencies`` lists name only states and inputs: the time (the closed loop's
  ``delta_d(t)`` depended on "nothing") and the parameters (InitialUnknowns, and by the
  FMI 3.0.2 rules Outputs and derivatives too) are missing. They are rewritten from the
  Jacobian sparsity of CasADi's serialized model (:mod:`.dependencies`), after checking
  that CasADi's lists are ours restricted to the states and inputs.
* ``fmi3SetTime`` and ``fmi3EnterInitializationMode`` change the time without
  invalidating the cached evaluation: a time-dependent right-hand side was read
  stale; ``fmi3Reset`` left the time uninitialised.  Patched in the generated C.
* The forward/adjoint derivative evaluations pass a null time (read as 0):
  directional derivatives of a time-dependent model were those at ``t = 0``.
  Patched to pass the current time. The forward derivative also dropped a seed on the
  time (vr 0, checked): d(delta_d)/d(time) read 0; patched to pass it. The adjoint
  (``fmi3GetAdjointDerivative``) still returns no sensitivity for the time.
* ``fmi3CompletedIntegratorStep`` left ``enterEventMode``/``terminateSimulation``
  unwritten (garbage for the caller); ``fmi3GetEventIndicators`` returned
  ``fmi3Fatal`` for a model without event indicators.  Patched.
* ``compile_fmu`` compiles without optimisation: the shared library is compiled
  here with gcc and ``optimise`` (default ``-O2``).
* There is no ``<DefaultExperiment>``: one is added with the model's ``experiment`` annotation
  (:class:`~orchestrate.compiler.ode.Experiment`: ``startTime``, ``stopTime``, ``stepSize`` = its
  ``Interval``, only those given) and the ``tolerance`` of the annotation, else
  :data:`DEFAULT_TOLERANCE` (the importer's integrator reads it; the CS wrappers take it as their own
  default).
* The variables have no ``nominal``, and ``fmi3GetNominalsOfContinuousStates`` returns 1 for every
  state: the Modelica ``nominal`` of each variable that declares one is written on its ``<Float64>``
  (a positive finite number, checked), and the function is replaced by ``c/wmr_nominals.h``, which
  returns the states' nominals (so an importer's integrator controls a state to ``rtol * nominal``).

Events (an ExplicitODE with :class:`~orchestrate.compiler.ode.Events`): CasADi 3.8.2's own zero
crossings are one-directional (positive to negative, for its ``when`` transitions) and it has no
discrete states (``fmi3UpdateDiscreteStates``: "Discrete variables not yet supported"), so they are
not used. The held vector ``d`` (modes and pre values) is added as hidden tunable parameters after
the model's own, the event indicators as computed outputs shown as local variables listed in
``<EventIndicator>``, ``d_next = update(d)`` as hidden computed outputs, the discrete variables as
outputs ``= d[j]`` shown with ``variability="discrete"`` (local unless declared ``output``).
CasADi's event functions are renamed out of the way (:data:`_EVENT_RENAMES`) and ``c/wmr_events.h``,
after a generated head of ``#define`` lines (:func:`event_head`), defines them: the event iteration
runs in ``fmi3UpdateDiscreteStates`` and at the end of ``fmi3ExitInitializationMode``.
A model without events is written exactly as before.

Only explicit ODEs are accepted: no algebraic variable is ever created (CasADi
would expose one as an FMU *input*).  The time is always an explicit independent
variable named ``time`` (value reference 0).  CasADi's wrapper never computes
local intermediate variables: whatever must be observable has to be an output.
"""

from __future__ import annotations

import contextlib
import math
import re
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from orchestrate.compiler.casadi_patches import PATCH_MARKER, patch_wrapper
from orchestrate.compiler.dependencies import ORACLE, DependencyError, check_listed, model_dependencies, set_fmi3_dependencies
from orchestrate.compiler.fmi_units import unit_definition
from orchestrate.compiler.fmu_defaults import DEFAULT_TOLERANCE, checked_tolerance, declared_nominals, default_experiment, state_nominals
from orchestrate.compiler.fmu_package import (
    PLATFORM_FMI2,
    PLATFORM_FMI3,
    STRUCTURED_NAME,
    FMUBuildError,
    atomic_write_fmu,
    build_error,
    compile_shared_library,
    fmi_headers_dir,
    validate_fmu,
)
from orchestrate.compiler.ode import ExplicitODE, Variable, nominal_problem

__all__ = [
    "FMUBuildError",
    "write_me_fmu",
    "fmi_headers_dir",
    "compile_shared_library",
    "atomic_write_fmu",
    "validate_fmu",
    "STRUCTURED_NAME",
    "unit_definition",
    "PLATFORM_FMI3",
    "PLATFORM_FMI2",
    "PATCH_MARKER",
    "DEFAULT_TOLERANCE",
]


_GENERATION_TOOL = f"wmr-cosim fmu_writer (CasADi {ca.__version__} DaeBuilder)"

#: The hidden output of a model with time events: the next instant (``Events.next_time``).
NEXT_TIME = "__wmr_tnext"
#: Name stem of the event indicator variables (local, listed as ``<EventIndicator>``), numbered from 0.
EVENT_INDICATOR = "__wmr_z"
_NEXT = "__wmr_n"   # hidden outputs: d_next = update(t, x, u, p, d)



# --------------------------------------------------------------------------------------
# Checks of the ExplicitODE
# --------------------------------------------------------------------------------------

_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*$")
_C_IDENTIFIER = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


@dataclass(frozen=True)
class _Layout:
    """Which outputs are states and which are computed."""

    state_outputs: tuple[int, ...]  # indices into ode.outputs that are states
    computed_outputs: tuple[int, ...]  # indices into ode.outputs computed by g


def _check_ode(ode: ExplicitODE) -> _Layout:
    name = ode.name
    if not isinstance(ode.rhs, ca.Function):
        raise build_error(name, "rhs is not a casadi.Function")
    if not _C_IDENTIFIER.match(ode.model_identifier):
        raise build_error(name, f"model name {name!r} does not give a C identifier")
    f = ode.rhs
    n_in = 5 if ode.events is not None else 4
    if f.n_in() != n_in or f.n_out() != 2:
        raise build_error(name, f"rhs must map (t, x, u, p{', d' if ode.events else ''}) -> (xdot, y), has {f.n_in()} "
                                f"inputs and {f.n_out()} outputs")
    expected_in = (1, len(ode.states), len(ode.inputs), len(ode.parameters))
    if ode.events is not None:
        expected_in += (len(ode.events.discrete),)
        _check_events(ode, expected_in)
    for i, n in enumerate(expected_in):
        if f.numel_in(i) != n or (n and f.size2_in(i) != 1):
            raise build_error(name, f"rhs input {f.name_in(i)!r} has shape {f.size_in(i)}, expected ({n}, 1)")
    expected_out = (len(ode.states), len(ode.outputs))
    for i, n in enumerate(expected_out):
        if f.numel_out(i) != n or (n and f.size2_out(i) != 1):
            raise build_error(name, f"rhs output {f.name_out(i)!r} has shape {f.size_out(i)}, expected ({n}, 1)")
    if not ode.states and ode.events is None:
        raise build_error(name, "the model has no state")

    declared = [*ode.states, *ode.inputs, *ode.parameters, *(ode.events.observed if ode.events else [])]
    names = [v.name for v in declared]
    for var in [*declared, *ode.outputs]:
        if not _NAME.match(var.name):
            raise build_error(name, f"variable name {var.name!r} is not a structured FMI name")
        if var.name == "time" or var.name.startswith("der(") or var.name.startswith("__"):
            raise build_error(name, f"variable name {var.name!r} is reserved")
        if not math.isfinite(var.start):
            raise build_error(name, f"start value of {var.name!r} is not finite")
        problem = nominal_problem(var.nominal)
        if problem:
            raise build_error(name, f"{var.name!r}: {problem}")
    experiment_problems = ode.experiment.problems() if ode.experiment is not None else []
    if experiment_problems:
        raise build_error(name, f"malformed experiment: {experiment_problems[0]}")
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise build_error(name, f"duplicate variable names {duplicates}")
    state_names = [v.name for v in ode.states]
    out_names = [v.name for v in ode.outputs]
    if len(set(out_names)) != len(out_names):
        raise build_error(name, "duplicate output names")
    state_outputs, computed = [], []
    for i, out in enumerate(ode.outputs):
        if out.name in state_names:
            state_outputs.append(i)
        elif out.name in names:
            raise build_error(name, f"output {out.name!r} has the name of an input or parameter")
        else:
            computed.append(i)
    _check_state_outputs(ode, state_outputs)
    return _Layout(tuple(state_outputs), tuple(computed))


def _check_events(ode: ExplicitODE, expected_in: tuple[int, ...]) -> None:
    ev = ode.events
    for f, n_out in ((ev.indicators, len(ev.relations)), (ev.update, len(ev.discrete))):
        if f.n_in() != 5 or f.n_out() != 1 or f.numel_out(0) != n_out:
            raise build_error(ode.name, f"events function {f.name()} must map (t, x, u, p, d) to {n_out} values")
        if tuple(f.numel_in(i) for i in range(5)) != expected_in:
            raise build_error(ode.name, f"events function {f.name()} has inputs of sizes "
                                        f"{[f.numel_in(i) for i in range(5)]}, expected {list(expected_in)}")
    if not 0 <= ev.n_modes <= len(ev.discrete):
        raise build_error(ode.name, f"{ev.n_modes} modes among {len(ev.discrete)} held values")
    for v in ev.observed:
        if not 0 <= v.index < len(ev.discrete):
            raise build_error(ode.name, f"discrete variable {v.name!r} has no held value")


def _held(ode: ExplicitODE) -> tuple:
    """The extra ``d`` argument of a model with events (its start values), else nothing."""
    return () if ode.events is None else (np.array([v.start for v in ode.events.discrete], dtype=float),)


def _check_state_outputs(ode: ExplicitODE, state_outputs: list[int]) -> None:
    """An output named like a state must *be* that state: checked at two points."""
    if not state_outputs:
        return
    rng = np.random.default_rng(0)
    index = {v.name: i for i, v in enumerate(ode.states)}
    starts = [np.array([v.start for v in vs], dtype=float) for vs in (ode.states, ode.inputs, ode.parameters)]
    for k in range(2):
        x, u, p = (s + k * rng.uniform(-1.0, 1.0, s.shape) for s in starts)
        try:
            _, y = ode.rhs(0.5 * k, x, u, p, *_held(ode))
        except RuntimeError as exc:
            raise build_error(ode.name, f"rhs cannot be evaluated: {str(exc).splitlines()[0]}") from exc
        y = np.asarray(y, dtype=float).ravel()
        for i in state_outputs:
            j = index[ode.outputs[i].name]
            if not abs(y[i] - x[j]) <= 1e-12 * (1.0 + abs(x[j])):
                raise build_error(ode.name, f"output {ode.outputs[i].name!r} has a state's name but is not that state")


# --------------------------------------------------------------------------------------
# DaeBuilder model
# --------------------------------------------------------------------------------------


def _opts(var: Variable, **extra) -> dict:
    opts = dict(extra)
    if var.unit:
        opts["unit"] = var.unit
    if var.description:
        opts["description"] = var.description
    return opts


def _build_dae(ode: ExplicitODE, layout: _Layout) -> ca.DaeBuilder:
    dae = ca.DaeBuilder(ode.model_identifier)
    t = dae.add("time", "independent")
    output_states = {ode.outputs[i].name for i in layout.state_outputs}
    x = [
        dae.add(v.name, "output" if v.name in output_states else "local",
                _opts(v, start=float(v.start), initial="exact"))
        for v in ode.states
    ]
    u = [dae.add(v.name, "input", _opts(v, start=float(v.start))) for v in ode.inputs]
    # "tunable": DaeBuilder substitutes the values of "fixed" parameters into the generated
    # code, which would make start values set before initialisation ineffective.
    p = [dae.add(v.name, "parameter", "tunable", _opts(v, start=float(v.start))) for v in ode.parameters]
    y = {i: dae.add(ode.outputs[i].name, "output", _opts(ode.outputs[i])) for i in layout.computed_outputs}

    args = [t, ca.vertcat(*x), ca.vertcat(*u), ca.vertcat(*p)]
    events = ode.events
    if events is not None:  # the held d: hidden tunable parameters after the model's own
        d = [dae.add(v.name, "parameter", "tunable", {"start": float(v.start)}) for v in events.discrete]
        args.append(ca.vertcat(*d))
    if ode.rhs.is_a("MXFunction"):
        xdot, yexpr = ode.rhs.call(args, True, False)  # inline the MX graph
    else:
        xdot, yexpr = ode.rhs(*args)  # SX function: embedded call
    for i, xi in enumerate(x):
        dae.eq(dae.der(xi), xdot[i])
    for i, yi in y.items():
        dae.eq(yi, yexpr[i])
    if events is not None:  # shown discrete variables, event indicators, d_next: outputs CasADi computes
        d_next = events.update(*args)
        # a shown discrete variable is its update: the held value between events (d is the update's
        # fixed point there, bit for bit), and its listed dependencies are what it depends on at an
        # event (a sampled output on the inputs and parameters); before the event iteration the
        # modes are held, so nothing shows a new value early
        for v in events.observed:
            dae.eq(dae.add(v.name, "output", _opts(v)), d_next[v.index])
        z = events.indicators(*args)
        for k, text in enumerate(events.relations):
            dae.eq(dae.add(f"{EVENT_INDICATOR}{k}", "output", {"description": f"event indicator of '{text}'"}), z[k])
        for j, v in enumerate(events.discrete):
            dae.eq(dae.add(f"{_NEXT}{j}", "output", {"description": f"update of {v.name}"}), d_next[j])
        if events.next_time is not None:  # time events: the next instant (c/wmr_events.h)
            dae.eq(dae.add(NEXT_TIME, "output", {"description": "next instant of a time event"}),
                   events.next_time(*args))
    if dae.nz() or dae.nq():
        raise build_error(ode.name, f"DaeBuilder made algebraic/quadrature variables {dae.z() + dae.q()}")
    return dae


# --------------------------------------------------------------------------------------
# modelDescription.xml
# --------------------------------------------------------------------------------------

_BEFORE_UNITS = ("TypeDefinitions", "LogCategories", "DefaultExperiment", "ModelVariables")


def _default_initial(causality: str, variability: str) -> str | None:
    if causality in ("parameter",) or variability == "constant":
        return "exact"
    if causality == "calculatedParameter":
        return "calculated"
    if causality in ("output", "local"):
        return "calculated"
    return None


def _per_second(unit: str) -> str:
    """The unit of a time derivative: ``m`` -> ``m/s``, ``m/s`` -> ``m/s2``, ``rad/s`` -> ``rad/s2``."""
    if unit.endswith("/s"):
        return unit + "2"
    if unit.endswith("/s2"):
        return unit[:-1] + "3"
    return unit + "/s"


def _initial_unknowns(ode: ExplicitODE, variables: ET.Element, structure: ET.Element) -> None:
    """Replace ``structure``'s ``<InitialUnknown>`` by the FMI 3.0 list (section 2.4.8), then append the
    ``<EventIndicator>`` elements of a model with events (they come last in the schema's order).

    Parameters
    ----------
    ode : ExplicitODE
        The model (its events, if any).
    variables : Element
        ``<ModelVariables>``.
    structure : Element
        ``<ModelStructure>``, changed in place: CasADi's dependencies are kept where it listed the unknown.
    """
    by_vr = {int(v.get("valueReference")): v for v in variables}

    def initial_of(v: ET.Element) -> str | None:
        return v.get("initial") or _default_initial(v.get("causality", "local"), v.get("variability", "continuous"))

    expected: list[int] = []
    for v in variables:
        if v.get("causality") == "output" and initial_of(v) in ("approx", "calculated"):
            expected.append(int(v.get("valueReference")))
        elif v.get("causality") == "calculatedParameter":
            expected.append(int(v.get("valueReference")))
    for der in structure.findall("ContinuousStateDerivative"):
        der_vr = int(der.get("valueReference"))
        state = by_vr[int(by_vr[der_vr].get("derivative"))]
        for v in (state, by_vr[der_vr]):
            vr = int(v.get("valueReference"))
            if initial_of(v) in ("approx", "calculated") and vr not in expected:
                expected.append(vr)
    existing = {int(e.get("valueReference")): e for e in structure.findall("InitialUnknown")}
    for element in existing.values():
        structure.remove(element)
    for vr in expected:  # keep CasADi's dependencies where it listed the unknown (checked later, step 5.)
        structure.append(existing.get(vr, ET.Element("InitialUnknown", {"valueReference": str(vr)})))
    if ode.events is not None:   # <EventIndicator> come last (FMI 3.0 schema order)
        for k in range(len(ode.events.relations)):
            var = next(v for v in variables if v.get("name") == f"{EVENT_INDICATOR}{k}")
            structure.append(ET.Element("EventIndicator", {"valueReference": var.get("valueReference")}))


def _patch_model_description(path: Path, ode: ExplicitODE, *, oracle: Path | None, wrap_text: str,
                             tolerance: float | None = None) -> None:
    """Rewrite CasADi's ``modelDescription.xml`` at ``path`` into the FMU's: the model's name, descriptions,
    units, experiment and nominals, its events' variables, and the FMI 3.0 ModelStructure (steps 0-5)."""
    tree = ET.parse(path)
    root = tree.getroot()
    root.set("modelName", ode.name)
    root.set("generationTool", _GENERATION_TOOL)
    if ode.description:
        root.set("description", ode.description)

    variables = root.find("ModelVariables")
    structure = root.find("ModelStructure")
    if variables is None or structure is None:
        raise build_error(ode.name, "CasADi's modelDescription.xml has no ModelVariables/ModelStructure")
    _restore_descriptions(ode, variables)                           # 0.
    _drop_helper_variables(ode, variables, structure)               # 1.
    if ode.events is not None:                                      # 1b.
        _event_variables(ode, variables, structure)
    _describe_derivatives(variables, structure)                     # 2.
    _insert_unit_definitions(root, variables)                       # 3.
    _suggest_experiment(ode, root, variables, tolerance)            # 3b.
    _initial_unknowns(ode, variables, structure)                    # 4.
    _complete_dependencies(ode, root, variables, oracle, wrap_text)  # 5.

    ET.indent(tree, space="    ")
    tree.write(path, encoding="UTF-8", xml_declaration=True)


def _restore_descriptions(ode: ExplicitODE, variables: ET.Element) -> None:
    """0. Descriptions as the model has them: reading CasADi's file normalised a tab or newline in an
    attribute to a space (XML 1.0 section 3.3.3); ElementTree writes them back as ``&#09;`` / ``&#10;``.
    The independent variable must be at value reference 0."""
    described = {v.name: v.description for v in (*ode.states, *ode.inputs, *ode.outputs, *ode.parameters)
                 if v.description}
    for var in variables:
        if var.get("name") in described:
            var.set("description", described[var.get("name")])
    time_vrs = [v.get("valueReference") for v in variables if v.get("causality") == "independent"]
    if time_vrs != ["0"]:   # the wrapper patch passes the time's seed as d[var_offset[0]]
        raise build_error(ode.name, f"expected the independent variable at value reference 0, found {time_vrs}")


def _drop_helper_variables(ode: ExplicitODE, variables: ET.Element, structure: ET.Element) -> None:
    """1. Drop eq()'s never-computed helper variables (illegal structured names)."""
    referenced = {int(e.get("valueReference")) for e in structure}
    for var in list(variables):
        if var.get("name", "").startswith("__assign__"):
            if int(var.get("valueReference")) in referenced:
                raise build_error(ode.name, f"helper variable {var.get('name')} is referenced by ModelStructure")
            variables.remove(var)


def _describe_derivatives(variables: ET.Element, structure: ET.Element) -> None:
    """2. Derivatives carry their state's unit per second and say what they are."""
    for der in structure.findall("ContinuousStateDerivative"):
        dvar = next(v for v in variables if v.get("valueReference") == der.get("valueReference"))
        state = next(v for v in variables if v.get("valueReference") == dvar.get("derivative"))
        if state.get("unit") and not dvar.get("unit"):
            dvar.set("unit", _per_second(state.get("unit")))
        if not dvar.get("description"):
            dvar.set("description", f"time derivative of {state.get('name')}")


def _insert_unit_definitions(root: ET.Element, variables: ET.Element) -> None:
    """3. ``<UnitDefinitions>`` of every unit a variable has, in its place in the schema's order."""
    units = sorted({v.get("unit") for v in variables if v.get("unit")})
    if units:
        unit_defs = ET.Element("UnitDefinitions")
        unit_defs.extend(unit_definition(u) for u in units)
        position = next(i for i, child in enumerate(root) if child.tag in _BEFORE_UNITS)
        root.insert(position, unit_defs)


def _suggest_experiment(ode: ExplicitODE, root: ET.Element, variables: ET.Element, tolerance: float | None) -> None:
    """3b. The model's experiment and the suggested tolerance: DefaultExperiment comes right before
    ModelVariables; the nominal values on the variables that declare one."""
    experiment = root.find("DefaultExperiment")
    if experiment is None:
        experiment = ET.Element("DefaultExperiment")
        root.insert(list(root).index(variables), experiment)
    for attribute, value in default_experiment(ode, tolerance).items():
        experiment.set(attribute, value)
    nominal = declared_nominals(ode)
    for var in variables:
        if var.get("name") in nominal and var.tag == "Float64":
            var.set("nominal", repr(nominal[var.get("name")]))


def _complete_dependencies(ode: ExplicitODE, root: ET.Element, variables: ET.Element, oracle: Path | None,
                           wrap_text: str) -> None:
    """5. Complete dependencies (time, parameters) from CasADi's serialized model ``oracle``; without it,
    none ("depends on every known"): CasADi's own lists are incomplete."""
    deps = model_dependencies(oracle, wrap_text, root) if oracle is not None else None
    if deps is not None:
        states_and_inputs = {int(v.get("derivative")) for v in variables if v.get("derivative") is not None}
        states_and_inputs |= {int(v.get("valueReference")) for v in variables if v.get("causality") == "input"}
        try:  # CasADi's lists name the states and inputs only: they must be ours restricted to those
            check_listed(root, deps, dict.fromkeys(("Output", "ContinuousStateDerivative", "InitialUnknown"),
                                                   states_and_inputs), what="CasADi's modelDescription")
        except DependencyError as exc:
            raise build_error(ode.name, str(exc)) from None
    set_fmi3_dependencies(root, deps)


def _event_variables(ode: ExplicitODE, variables: ET.Element, structure: ET.Element) -> None:
    """The variables of a model with events as an importer must see them (FMI 3.0, 2.4.7):
    the held ``d`` and its update are internal (removed), the event indicators are local
    continuous variables, the Modelica discrete variables have ``variability="discrete"`` and are
    local unless the model declares them ``output``."""
    events = ode.events
    hidden = {v.name for v in events.discrete} | {f"{_NEXT}{j}" for j in range(len(events.discrete))}
    hidden.add(NEXT_TIME)
    local = {f"{EVENT_INDICATOR}{k}" for k in range(len(events.relations))}
    local |= {v.name for v in events.observed if not v.output}
    discrete = {v.name for v in events.observed}
    drop: set[str] = set()
    for var in list(variables):
        name = var.get("name")
        if name in hidden:
            variables.remove(var)
            drop.add(var.get("valueReference"))
            continue
        if name in local:
            var.set("causality", "local")
            drop.add(var.get("valueReference"))
        if name in discrete:
            var.set("variability", "discrete")
    for element in list(structure):
        if element.get("valueReference") in drop:
            structure.remove(element)


def _value_references(model_description: Path) -> dict[str, int]:
    """``{name: value reference}`` of the variables of CasADi's ``modelDescription.xml``."""
    return {v.get("name"): int(v.get("valueReference"))
            for v in ET.parse(model_description).getroot().find("ModelVariables")}


def event_head(ode: ExplicitODE, vr: dict[str, int]) -> list[str]:
    """The generated ``#define`` lines ``c/wmr_events.h`` reads: counts and value references (``vr``:
    ``{name: value reference}`` in CasADi's description)."""
    events = ode.events

    def vrs(names: list[str]) -> str:
        return "{" + ", ".join(str(vr[n]) for n in names) + "}" if names else "{0}"

    return ["/* wmr-cosim fmu_writer: events of the model (generated) */", "#define WMR_FMU_BUILD 1",
            "#define WMR_EVENTS 1",
            f"#define WMR_EV_NZ {len(events.relations)}", f"#define WMR_EV_ND {len(events.discrete)}",
            f"#define WMR_EV_NM {events.n_modes}",
            f"#define WMR_EV_Z_VR {vrs([f'{EVENT_INDICATOR}{k}' for k in range(len(events.relations))])}",
            f"#define WMR_EV_D_VR {vrs([v.name for v in events.discrete])}",
            f"#define WMR_EV_NEXT_VR {vrs([f'{_NEXT}{j}' for j in range(len(events.discrete))])}",
            *([] if events.next_time is None else [
                "#define WMR_EV_NT 1", f"#define WMR_EV_TNEXT_VR {vr[NEXT_TIME]}",
                f"#define WMR_EV_ON_VR {vr[events.discrete[events.enable].name]}"])]


def write_me_fmu(ode: ExplicitODE, out_path: Path, *, optimise: str = "-O2", object_cache: Path | None = None,
                 tolerance: float | None = None) -> Path:
    """Write ``ode`` as an FMI 3.0 Model Exchange FMU at ``out_path`` and return ``out_path``.

    The FMU carries every variable's unit and description, the model's description,
    directional (and adjoint) derivatives, and its sources (``sources/``, patched C
    as compiled; :func:`orchestrate.compiler.cosim_wrap.wrap_cosim` builds on them).
    ``optimise`` holds the gcc optimisation flags (e.g. ``"-O0"``, ``"-O2"``); ``object_cache`` a
    folder of compiled objects to reuse (:func:`compile_shared_library`); ``tolerance``
    is the ``<DefaultExperiment>`` tolerance (a positive number; default: the model's experiment
    ``Tolerance``, else :data:`DEFAULT_TOLERANCE`).
    The FMU is built in a temporary directory, validated with fmpy, and moved to
    ``out_path`` atomically. Raises :class:`FMUBuildError` on failure.
    """
    if not isinstance(ode, ExplicitODE):
        raise FMUBuildError(f"write_me_fmu expects an ExplicitODE, got {type(ode).__name__}")
    tolerance = None if tolerance is None else checked_tolerance(tolerance, ode.name)
    layout = _check_ode(ode)
    ident = ode.model_identifier
    with tempfile.TemporaryDirectory(prefix=f"wmr-me-{ident}-") as tmp_dir:
        tmp = Path(tmp_dir)
        dae = _build_dae(ode, layout)
        try:
            with contextlib.chdir(tmp):
                exported = dae.export_fmu({"no_warning": True})
        except RuntimeError as exc:
            raise build_error(ode.name, f"CasADi export_fmu failed: {str(exc).splitlines()[0]}") from exc
        files = {archive: tmp / local for local, archive in exported.items()}
        wrap_c, model_c = tmp / f"{ident}_wrap.c", tmp / f"{ident}.c"
        if not wrap_c.is_file() or not model_c.is_file():
            raise build_error(ode.name, f"CasADi export_fmu produced no {wrap_c.name}/{model_c.name}")
        vr = _value_references(tmp / "modelDescription.xml")
        head = event_head(ode, vr) if ode.events is not None else None
        patch_wrapper(wrap_c, ode.name, head, state_nominals(ode, vr))
        oracle = files.get(ORACLE)
        _patch_model_description(tmp / "modelDescription.xml", ode, oracle=oracle, wrap_text=wrap_c.read_text(),
                                 tolerance=tolerance)
        library = compile_shared_library([model_c, wrap_c], tmp / f"{ident}.so", optimise=optimise,
                                         include_dirs=[fmi_headers_dir(), tmp], model=ode.name,
                                         object_cache=object_cache, hidden=True)
        files[f"binaries/{PLATFORM_FMI3}/{ident}.so"] = library
        return atomic_write_fmu(files, out_path, model=ode.name)
