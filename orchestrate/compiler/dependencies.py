"""``<ModelStructure>`` dependencies from CasADi's serialized model, by the FMI 3.0 and 2.0 rules.

CasADi 3.8.2's ``DaeBuilder.export_fmu`` writes ``dependencies`` that list only the states
and inputs an unknown depends on: the time is never listed (the closed loop's
``delta_d(t)`` "depends on nothing") and neither are the parameters (InitialUnknowns).
An importer that trusts the lists (caching, sparse Jacobians, selective re-evaluation)
computes wrong results. The ME FMU carries CasADi's serialized model
(:data:`ORACLE`, the DaeBuilder oracle ``(t, x, u, p, w, ...) -> (ode, wdef, y, ...)``):
:func:`model_dependencies` reads the structural Jacobian sparsity of every state
derivative and output with respect to the time, states, inputs and parameters from it
(through the dependent variables ``w``), and the ``*_knowns`` functions select, per FMI
version and interface, which of them a ``dependencies`` list may name:

=========================  ==========================================  =========================
unknowns                   FMI 3.0 (ME3, CS3)                          FMI 2.0 (ME2, CS2)
=========================  ==========================================  =========================
Output, state derivative   time, continuous states (ME only), inputs,  time, continuous states
                           parameters                                  (ME only), inputs
InitialUnknown             time, inputs, ``initial="exact"`` variables (the same)
=========================  ==========================================  =========================

FMI 3.0: the knowns of Outputs and ContinuousStateDerivatives are those of Table 24 of
the FMI 3.0.2 standard (section 2.4.8, attribute ``dependencies``): inputs, continuous
(and discrete) states, parameters and the independent variable, which "should be
treated as any other variable"; an unknown that depends on it is listed with it. (Early
3.0 drafts excluded the parameters; 3.0.2 lists them, and a parameter left out means a
partial derivative that is identically zero, which CasADi's
``fmi3GetDirectionalDerivative`` -- it does take parameter seeds -- would contradict.)
For Co-Simulation without directional derivatives the continuous states are not listed
(they are neither exposed as ContinuousStateDerivatives nor settable in Step Mode), so
an output's list is its direct feedthrough at a communication point.
FMI 2.0 (section 2.2.8): inputs, continuous states (``<Derivatives>``) and the
independent variable; parameters are not knowns at run time. InitialUnknowns (both):
inputs, ``initial="exact"`` variables (parameters, states' start values) and the time.

``dependenciesKind`` is never written (CasADi writes none): without it an importer
must assume "no particular structure", which is always true.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

from orchestrate.errors import WmrCosimError

__all__ = [
    "ORACLE",
    "model_dependencies",
    "me_fmu_dependencies",
    "oracle_dependencies",
    "c_value_references",
    "fmi3_runtime_knowns",
    "fmi2_runtime_knowns",
    "initial_knowns",
    "set_fmi3_dependencies",
    "add_fmi2_unknown",
    "check_listed",
    "DependencyError",
]

#: CasADi's serialized model inside the ME FMU (the DaeBuilder oracle).
ORACLE = "extra/org.casadi.fmi-ls-serialization/oracle.casadi"

_VR_ARRAY = re.compile(r"fmi3ValueReference (\w+)_vr\[\w+\] = \{([^}]*)\};")

#: The ModelStructure elements of FMI 3 whose dependencies are run-time ones.
_RUNTIME_TAGS = ("Output", "ContinuousStateDerivative")


class DependencyError(WmrCosimError, ValueError):
    """A ``dependencies`` list in a modelDescription disagrees with CasADi's model."""


def c_value_references(wrap_text: str) -> dict[str, list[int]]:
    """``{"x": [...], "u": [...], "p": [...], "xdot": [...], "y": [...]}`` from the CasADi wrapper's arrays."""
    return {name: [int(v) for v in body.replace(",", " ").split()] for name, body in _VR_ARRAY.findall(wrap_text)}


def oracle_dependencies(oracle_path: Path, vrs: dict[str, list[int]], time_vr: int) -> dict[int, set[int]] | None:
    """``{value reference of a derivative or output: value references of the time, states, inputs and
    parameters it depends on}``, structurally, through CasADi's dependent variables ``w``.

    None when the oracle cannot be loaded, has other kinds of variables (dependent
    parameters, algebraic variables, quadratures) or does not match the wrapper's arrays.
    """
    import casadi as ca
    import numpy as np

    try:
        f = ca.Function.load(str(oracle_path))
    except RuntimeError:
        return None
    names_in = [f.name_in(i) for i in range(f.n_in())]
    names_out = [f.name_out(i) for i in range(f.n_out())]
    if not {"t", "x", "u", "p", "w"} <= set(names_in) or not {"ode", "wdef", "y"} <= set(names_out):
        return None
    if any(f.numel_in(n) for n in ("d", "z", "q") if n in names_in):
        return None
    known = {"t": [time_vr], "x": vrs.get("x", []), "u": vrs.get("u", []), "p": vrs.get("p", [])}
    if any(f.numel_in(n) != len(v) for n, v in known.items()):
        return None
    unknown = {"ode": vrs.get("xdot", []), "y": vrs.get("y", [])}
    if any(f.numel_out(n) != len(v) for n, v in unknown.items()):
        return None

    def jac(i: str, o: str) -> np.ndarray:
        if not f.numel_in(i) or not f.numel_out(o):
            return np.zeros((f.numel_out(o), f.numel_in(i)), dtype=bool)
        return np.array(ca.DM(f.sparsity_jac(i, o), 1)) != 0

    # known value references each dependent variable w_k depends on (w may use earlier w's)
    nw = f.numel_in("w")
    w_dep = [set() for _ in range(nw)]
    for name, vr_list in known.items():
        for k, j in zip(*np.nonzero(jac(name, "wdef"))):
            w_dep[k].add(vr_list[j])
    w_on_w = jac("w", "wdef")
    for _ in range(nw):
        changed = False
        for k, j in zip(*np.nonzero(w_on_w)):
            if not w_dep[j] <= w_dep[k]:
                w_dep[k] |= w_dep[j]
                changed = True
        if not changed:
            break
    deps: dict[int, set[int]] = {}
    for out, out_vrs in unknown.items():
        for vr in out_vrs:
            deps[vr] = set()
        for name, vr_list in known.items():
            for i, j in zip(*np.nonzero(jac(name, out))):
                deps[out_vrs[i]].add(vr_list[j])
        for i, k in zip(*np.nonzero(jac("w", out))):
            deps[out_vrs[i]] |= w_dep[k]
    return deps


def model_dependencies(oracle_path: Path, wrap_text: str, root: ET.Element) -> dict[int, set[int]] | None:
    """:func:`oracle_dependencies` of an ME FMU written by fmu_writer: its oracle file, its CasADi
    C wrapper's text and its FMI 3 ``modelDescription.xml`` root (for the time's value reference).
    None when the oracle is missing or unusable (then no ``dependencies`` should be written)."""
    oracle_path = Path(oracle_path)
    vrs = c_value_references(wrap_text)
    time_vrs = [int(v.get("valueReference")) for v in root.find("ModelVariables")
                if v.get("causality") == "independent"]
    if not oracle_path.is_file() or len(time_vrs) != 1 or vrs.get("xdot") is None:
        return None
    return oracle_dependencies(oracle_path, vrs, time_vrs[0])


# --------------------------------------------------------------------------------------
# Knowns by the FMI rules (value references, from an FMI 3 description's variables)
# --------------------------------------------------------------------------------------


def _variables(root: ET.Element) -> dict[int, ET.Element]:
    return {int(v.get("valueReference")): v for v in root.find("ModelVariables")}


def _state_vrs(variables: dict[int, ET.Element]) -> set[int]:
    return {int(v.get("derivative")) for v in variables.values() if v.get("derivative") is not None}


def _with(variables: dict[int, ET.Element], attribute: str, *values: str) -> set[int]:
    return {vr for vr, v in variables.items() if v.get(attribute) in values}


def fmi3_runtime_knowns(root: ET.Element, *, states: bool = True) -> set[int]:
    """Knowns of FMI 3.0 Outputs / ContinuousStateDerivatives: time, continuous states (if ``states``),
    inputs and parameters (``root``: an FMI 3 description, its ``der(x)`` variables still in)."""
    variables = _variables(root)
    known = _with(variables, "causality", "independent", "input", "parameter")
    return known | _state_vrs(variables) if states else known


def fmi2_runtime_knowns(root: ET.Element, *, states: bool = True) -> set[int]:
    """Knowns of FMI 2.0 Outputs / Derivatives: time, continuous states (if ``states``) and inputs."""
    variables = _variables(root)
    known = _with(variables, "causality", "independent", "input")
    return known | _state_vrs(variables) if states else known


def initial_knowns(root: ET.Element) -> set[int]:
    """Knowns of InitialUnknowns (FMI 3.0 and 2.0): time, inputs and ``initial="exact"`` variables."""
    variables = _variables(root)
    return _with(variables, "causality", "independent", "input") | _with(variables, "initial", "exact")


def _vr_list(vrs: set[int]) -> str:
    return " ".join(str(vr) for vr in sorted(vrs))


def set_fmi3_dependencies(root: ET.Element, deps: dict[int, set[int]] | None, *, states: bool = True) -> None:
    """Rewrite ``dependencies`` of the FMI 3 ``<ModelStructure>`` of ``root`` from ``deps`` by the FMI 3.0
    rules; ``states=False`` for Co-Simulation (states are not knowns). Drops every
    ``dependenciesKind``. An unknown without an entry in ``deps`` (or every unknown, when
    ``deps`` is None) gets no ``dependencies`` ("depends on all knowns").

    Call it before removing ``der(x)`` variables: the states are found from them.
    """
    runtime, initial = fmi3_runtime_knowns(root, states=states), initial_knowns(root)
    for element in root.find("ModelStructure"):
        element.attrib.pop("dependenciesKind", None)
        vr = int(element.get("valueReference"))
        knowns = runtime if element.tag in _RUNTIME_TAGS else initial if element.tag == "InitialUnknown" else None
        if deps is None or knowns is None or vr not in deps:
            element.attrib.pop("dependencies", None)
        else:
            element.set("dependencies", _vr_list(deps[vr] & knowns))


def add_fmi2_unknown(section: ET.Element, vr: int, index: dict[int, int], deps: dict[int, set[int]] | None,
                     knowns: set[int]) -> ET.Element:
    """Append the FMI 2 ``<Unknown index=...>`` of value reference ``vr`` to ``section`` (``<Outputs>``,
    ``<Derivatives>``, ``<InitialUnknowns>``), with ``dependencies`` (ScalarVariable indices from
    ``index``) of ``deps[vr]`` restricted to ``knowns``, or without when ``deps`` has no entry."""
    element = ET.SubElement(section, "Unknown", {"index": str(index[vr])})
    if deps is not None and vr in deps:
        element.set("dependencies", " ".join(str(i) for i in sorted(index[k] for k in deps[vr] & knowns)))
    return element


def check_listed(root: ET.Element, deps: dict[int, set[int]], knowns: dict[str, set[int]], *, what: str) -> None:
    """Check the ``dependencies`` already in the FMI 3 ``<ModelStructure>`` of ``root``: each listed one
    must be ``deps`` restricted to ``knowns[element tag]``; raise :class:`DependencyError` otherwise.
    Elements without ``dependencies``, of other tags, or not in ``deps`` are not checked."""
    variables = _variables(root)
    for element in root.find("ModelStructure"):
        listed, vr = element.get("dependencies"), int(element.get("valueReference"))
        if listed is None or element.tag not in knowns or vr not in deps:
            continue
        ours = deps[vr] & knowns[element.tag]
        if ours != {int(k) for k in listed.split()}:
            raise DependencyError(f"{element.tag} {variables[vr].get('name')}: dependencies from CasADi's model "
                                  f"{sorted(ours)} differ from {what} {listed!r}")


def me_fmu_dependencies(oracle_path: Path, wrap_text: str, root: ET.Element) -> dict[int, set[int]] | None:
    """:func:`model_dependencies` of an ME FMU written by fmu_writer, checked against the FMI 3 lists of
    its ``modelDescription.xml`` (``root``), which fmu_writer wrote from the same model by the
    FMI 3.0 rules; :class:`DependencyError` if they differ (an ME FMU out of step with its model)."""
    deps = model_dependencies(oracle_path, wrap_text, root)
    if deps is not None:
        runtime = fmi3_runtime_knowns(root)
        check_listed(root, deps, {"Output": runtime, "ContinuousStateDerivative": runtime,
                                  "InitialUnknown": initial_knowns(root)}, what="the ME FMU's modelDescription")
    return deps
