"""The scenario's closed loop as an SSP 1.0 archive: plant FMU + controller FMU, connected, parameterized.

    path = export_ssp("scenario.toml", "loop.ssp")                  # the scenario's plant, as FMI 2 CS
    path = export_ssp(None, "loop.ssp", plant="My_CS2.fmu", controller="DixonController_CS2.fmu")

    wmr-cosim export-ssp [SCENARIO.toml] [--plant FMU] [--controller FMU] --out LOOP.ssp

What the archive holds (SSP 1.0, the version fmpy's runner and libcosim read; both read FMI 2
Co-Simulation FMUs only, so the default plant is the ``_CS2`` variant of the scenario's project plant):

* ``SystemStructure.ssd``: one system ``loop`` with two components, ``plant`` and ``controller``
  (``resources/<fmu name>``); their connectors (type ``Real``, with the unit the FMU declares, else
  the SI unit of the role it serves); five connections, the measured pose to the controller's inputs
  (``plant.x -> controller.x``, ``y``, ``theta``) and the commands to the plant
  (``controller.v -> plant.v``, ``omega``); ``<Units>`` with each unit's SI base exponents; the
  default experiment (``startTime`` 0, ``stopTime`` the scenario's) with the communication step in the
  Open Simulation Platform's annotation ``<osp:FixedStepAlgorithm baseStepSize>`` (SSP 1.0 has no
  step attribute; libcosim reads this one, and :func:`read_default_experiment` reads it back).
* ``resources/controller.ssv``: the setpoint ``x_d, y_d, theta_d``, the gains ``k, alpha0, alpha1,
  delta_min``, ``phase0`` (``"aligned"`` resolved, as ``run`` does) and ``sample_period`` = the
  scenario's step (the controller samples once per communication step, as the master's sampled mode).
* ``resources/plant.ssv``: the initial pose as the start values of the plant's pose outputs, and the
  scenario's ``start_values``.

Refused with one line (:class:`SspExportError`, exit code 2 in the CLI): a missing or unreadable
FMU, an FMU without Co-Simulation, a plant that is not kinematic (the controller commands ``v``,
``omega``), a controller without one of the inputs, outputs or parameters above, a connection whose
two ends declare different units (no engine here converts units), a scenario with sensors or
another controller type, an output name not ending in ``.ssp`` or naming something that exists.
Before anything is written the ``.ssd`` and both ``.ssv`` are validated against the SSP 1.0
schemas fmpy ships (``fmpy/ssp/schema``). The archive is written under a temporary name in the
target folder (``O_CREAT | O_EXCL``) and linked to its name, which fails if the name was taken
meanwhile: no file the project did not write is ever replaced.
"""

from __future__ import annotations

import math
import os
import re
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from orchestrate.errors import first_line, WmrCosimError
from orchestrate.plant.interface import default_interface, fmu_unit, load_interface, PlantInterface
from orchestrate.plant.safety import check_fmu_archive, FMUSafetyError
from orchestrate.scenario.closed_loop import scenario_gains
from orchestrate.scenario.project import ensure_project_fmu
from orchestrate.scenario.schema import check_sensors
from orchestrate.scenario.scenario import default_scenario, load_scenario, PROJECT_FMU_DIR, Scenario
# one connector type for the archive written and the archive read; one parse of its SystemStructure.ssd
from orchestrate.ssp.read import Connector, SspError, ssd_root
from orchestrate.units import ROLE_UNIT

__all__ = ["SspExportError", "Connector", "Component", "Connection", "Loop", "NS", "PLANT", "CONTROLLER",
           "CONTROLLER_FMU", "CONTROLLER_PARAMETERS", "CONTROLLER_OUTPUTS", "POSE", "COMMANDS",
           "loop_of_scenario", "ssd_document", "ssv_document", "validate_documents", "write_ssp", "export_ssp",
           "read_default_experiment", "schema_dir", "as_scenario"]

#: The SSP 1.0 namespaces, with the prefixes libcosim's reader expects literally (it matches
#: ``ssd:``, ``ssc:``, ``ssv:``, ``osp:`` element names, not namespaces).
NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
}
OSP_ANNOTATION = "com.opensimulationplatform"
PLANT, CONTROLLER = "plant", "controller"
#: The project's controller FMU (``WMR.Control.DixonController``, FMI 2 Co-Simulation).
CONTROLLER_FMU = "DixonController_CS2.fmu"
POSE: tuple[str, ...] = ("x", "y", "theta")
COMMANDS: tuple[str, ...] = ("v", "omega")
CONTROLLER_PARAMETERS: tuple[str, ...] = ("x_d", "y_d", "theta_d", "k", "alpha0", "alpha1", "delta_min",
                                          "phase0", "sample_period")
CONTROLLER_OUTPUTS: tuple[str, ...] = ("v", "omega", "w", "z1", "z2", "zd1", "zd2", "delta_d", "V")
#: SI base-unit exponents of the roles' units, for a connector whose FMU declares no unit.
_ROLE_DIMENSION: dict[str, dict[str, int]] = {
    "m": {"m": 1}, "rad": {"rad": 1}, "m/s": {"m": 1, "s": -1}, "rad/s": {"rad": 1, "s": -1},
}
_BASE = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
_PROJECT_VARIANT = re.compile(r"^(?P<model>\w+)_(?:ME3|ME2|CS3|CS2)\.fmu$")
_FMU_MIME = "application/x-fmu-sharedlibrary"


class SspExportError(WmrCosimError, ValueError):
    """The closed loop cannot be exported as asked (one line naming the cause)."""


@dataclass(frozen=True)
class Component:
    """One FMU of the loop with its connectors and its parameter values ``{name: (value, unit)}``."""

    name: str
    fmu: Path
    connectors: tuple[Connector, ...]
    parameters: dict[str, tuple[float, str | None]]

    @property
    def source(self) -> str:
        """Where the SSD finds the FMU inside the archive."""
        return f"resources/{self.fmu.name}"

    @property
    def ssv(self) -> str:
        """Where the SSD finds the component's parameter values inside the archive."""
        return f"resources/{self.name}.ssv"

    def connector(self, name: str) -> Connector:
        for c in self.connectors:
            if c.name == name:
                return c
        raise SspExportError(f"component '{self.name}' has no connector '{name}'")


@dataclass(frozen=True)
class Connection:
    """``start_element.start_connector -> end_element.end_connector``."""

    start_element: str
    start_connector: str
    end_element: str
    end_connector: str


@dataclass(frozen=True)
class Loop:
    """Everything the archive says: components, connections, units, the default experiment."""

    name: str
    components: tuple[Component, ...]
    connections: tuple[Connection, ...]
    units: dict[str, dict[str, float]]
    start_time: float
    stop_time: float
    step: float
    description: str = ""
    meta: dict[str, Any] = field(default_factory=dict)


# -- the FMUs -----------------------------------------------------------------------------------

def _model_description(path: Path, what: str):
    """fmpy's model description of ``path`` (one line on any failure), the archive checked first
    (:func:`~orchestrate.plant.safety.check_fmu_archive`); Co-Simulation required."""
    if not path.is_file():
        raise SspExportError(f"{what} FMU not found: {path}")
    from fmpy import read_model_description
    try:        # the archive checked as every FMU the project opens, before fmpy reads any of it
        check_fmu_archive(path, require_binary=False)       # export reads the FMU, runs nothing
    except FMUSafetyError as exc:
        raise SspExportError(f"cannot read the {what} FMU: {first_line(exc)}") from None
    try:
        md = read_model_description(str(path), validate=False)
    except Exception as exc:  # fmpy raises plain exceptions on a bad archive or XML
        raise SspExportError(f"cannot read the {what} FMU {path}: {first_line(exc)}") from None
    if md.coSimulation is None:
        raise SspExportError(f"the {what} FMU {path.name} has no Co-Simulation interface: the SSP's engines "
                             f"step each FMU with doStep (give its _CS2 variant)")
    return md


def _variables(md) -> dict[str, Any]:
    return {v.name: v for v in md.modelVariables}


def _default_plant(sc: Scenario) -> Path:
    """The scenario's plant; a project FMU as its FMI 2 Co-Simulation variant (what both engines read)."""
    path = sc.plant_path()
    m = _PROJECT_VARIANT.match(path.name)
    if m is not None and path.resolve().parent == PROJECT_FMU_DIR.resolve():
        path = path.with_name(f"{m['model']}_CS2.fmu")
    return ensure_project_fmu(path)


def _plant_interface(sc: Scenario, md, explicit_plant: bool) -> PlantInterface:
    names = set(_variables(md))
    inputs = {v.name for v in md.modelVariables if v.causality == "input"}
    iface_path = None if explicit_plant else sc.interface_path()
    try:
        iface = load_interface(iface_path) if iface_path is not None else default_interface(names, inputs)
    except WmrCosimError as exc:
        raise SspExportError(f"plant: {first_line(exc)}") from None
    if iface.kind != "kinematic":
        raise SspExportError(f"the controller FMU commands v and omega, but the plant is a {iface.kind} plant "
                             f"(inputs {', '.join(iface.input_roles)}); give a kinematic plant")
    return iface


def _unit_definitions(md) -> dict[str, dict[str, float]]:
    out = {}
    for u in getattr(md, "unitDefinitions", None) or ():
        base = getattr(u, "baseUnit", None)
        if base is None:
            continue
        dims: dict[str, float] = {k: int(getattr(base, k)) for k in _BASE if getattr(base, k)}
        if float(base.factor) != 1.0:
            dims["factor"] = float(base.factor)
        if float(base.offset) != 0.0:
            dims["offset"] = float(base.offset)
        out[u.name] = dims
    return out


def _connector(var, kind: str, role: str | None) -> Connector:
    unit = fmu_unit(var)
    if unit is None and role is not None:
        unit = ROLE_UNIT.get(role) or None
    return Connector(var.name, kind, unit)


def _require(variables: dict[str, Any], name: str, causality: str, what: str, path: Path):
    var = variables.get(name)
    if var is None:
        raise SspExportError(f"the {what} FMU {path.name} has no variable '{name}' (needed as {causality})")
    if var.causality != causality:
        raise SspExportError(f"the {what} FMU {path.name}: '{name}' is {var.causality}, needed as {causality}")
    if var.type != "Real":
        raise SspExportError(f"the {what} FMU {path.name}: '{name}' is {var.type}, needed as Real")
    return var


def _finite(value: Any, what: str) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise SspExportError(f"{what} must be a number, got {value!r}") from None
    if not math.isfinite(x):
        raise SspExportError(f"{what} must be finite, got {value!r}")
    return x


def as_scenario(scenario: Scenario | str | Path | None) -> Scenario:
    """The scenario: a :class:`Scenario` (validated), a TOML path, or None for the shipped default.

    Parameters
    ----------
    scenario : Scenario, str, Path or None
        What the caller gave.

    Returns
    -------
    Scenario
        The validated scenario.
    """
    if scenario is None:
        return default_scenario()
    if isinstance(scenario, Scenario):
        scenario.validate()
        return scenario
    return load_scenario(scenario)


def loop_of_scenario(scenario: Scenario | str | Path | None, *, plant: str | Path | None = None,
                     controller: str | Path | None = None) -> Loop:
    """The closed loop of ``scenario`` as the archive will describe it (no file written).

    Parameters
    ----------
    scenario : Scenario, str, Path or None
        The scenario (a TOML path, or None for the shipped default scenario).
    plant : str or Path, optional
        The plant FMU (FMI 2 Co-Simulation for the engines); default the scenario's plant, a project
        FMU taken as its ``_CS2`` variant. The scenario's interface file applies to the scenario's
        plant only; another plant is read by its variable names (the project's roles).
    controller : str or Path, optional
        The controller FMU; default the project's ``fmus/DixonController_CS2.fmu`` (built on first use).

    Returns
    -------
    Loop
        Components, connections, units and the default experiment.

    Raises
    ------
    SspExportError
        See the module docstring.
    """
    sc = as_scenario(scenario)
    if check_sensors(sc.sensors).active:
        raise SspExportError("the controller FMU reads the true pose: remove the scenario's [sensors] table")
    gains = scenario_gains(sc)           # ToolchainError (one line) for another controller type
    plant_path = Path(plant) if plant is not None else _default_plant(sc)
    ctrl_path = Path(controller) if controller is not None else ensure_project_fmu(PROJECT_FMU_DIR / CONTROLLER_FMU)
    if controller is None and not ctrl_path.is_file():
        raise SspExportError(f"controller FMU not found: {ctrl_path} (WMR.Control.DixonController, built by "
                             f"`wmr-cosim build`; or give --controller FMU)")
    if plant_path.name == ctrl_path.name:
        raise SspExportError(f"plant and controller FMUs have the same file name {plant_path.name}")
    pmd = _model_description(plant_path, "plant")
    cmd = _model_description(ctrl_path, "controller")
    pvars, cvars = _variables(pmd), _variables(cmd)
    iface = _plant_interface(sc, pmd, plant is not None)
    role_names = {r.role: r.name for r in iface.inputs + iface.outputs}
    for r in iface.inputs + iface.outputs:
        if r.role in POSE + COMMANDS and r.scale != 1.0:
            raise SspExportError(f"plant role {r.role} is {r.name} in {r.unit}, not SI: the SSP engines "
                                 f"convert no units")

    plant_conns, ctrl_conns = _loop_connectors(pvars, cvars, role_names, plant_path, ctrl_path)
    ctrl_params = _controller_parameters(sc, gains, cvars)
    plant_params = _plant_parameters(sc, pvars, role_names, plant_path)
    components = (Component(PLANT, plant_path, plant_conns, plant_params),
                  Component(CONTROLLER, ctrl_path, ctrl_conns, ctrl_params))
    connections = tuple(Connection(PLANT, role_names[r], CONTROLLER, r) for r in POSE) + \
        tuple(Connection(CONTROLLER, r, PLANT, role_names[r]) for r in COMMANDS)
    _check_connection_units(components, connections)
    units = _unit_table(components, _unit_definitions(pmd) | _unit_definitions(cmd))
    return Loop("loop", components, connections, units, 0.0, _finite(sc.stop_time, "stop_time"),
                _finite(sc.step, "step"),
                description=f"{plant_path.name} regulated by {ctrl_path.name} (Dixon, Jiang & Dawson 2000)",
                meta={"initial": list(sc.initial), "setpoint": list(sc.setpoint)})


def _loop_connectors(pvars: dict[str, Any], cvars: dict[str, Any], role_names: dict[str, str], plant_path: Path,
                     ctrl_path: Path) -> tuple[tuple[Connector, ...], tuple[Connector, ...]]:
    """The plant's connectors (commands in, pose out) and the controller's (pose in, commands and the
    auxiliary outputs it has out), each variable checked (causality, Real); the controller's parameters
    checked too.

    Parameters
    ----------
    pvars, cvars : the plant's and the controller's FMU variables by name.
    role_names : the plant's variable of each role.
    plant_path, ctrl_path : the FMUs (named in a refusal).

    Returns
    -------
    tuple
        ``(plant connectors, controller connectors)``.
    """
    plant_conns = [_connector(_require(pvars, role_names[r], "input", "plant", plant_path), "input", r)
                   for r in COMMANDS]
    plant_conns += [_connector(_require(pvars, role_names[r], "output", "plant", plant_path), "output", r)
                    for r in POSE]
    ctrl_conns = [_connector(_require(cvars, r, "input", "controller", ctrl_path), "input", r) for r in POSE]
    ctrl_conns += [_connector(_require(cvars, r, "output", "controller", ctrl_path), "output",
                              r if r in COMMANDS else None)
                   for r in CONTROLLER_OUTPUTS if r in COMMANDS or r in cvars]
    for r in CONTROLLER_PARAMETERS:
        _require(cvars, r, "parameter", "controller", ctrl_path)
    return tuple(plant_conns), tuple(ctrl_conns)


def _controller_parameters(sc: Scenario, gains, cvars: dict[str, Any]) -> dict[str, tuple[float, str | None]]:
    """The controller FMU's ``.ssv`` values: setpoint, gains, ``sample_period`` = the scenario's step.

    Parameters
    ----------
    sc : the scenario.
    gains : its Dixon gains (:func:`~orchestrate.scenario.closed_loop.scenario_gains`).
    cvars : the controller FMU's variables by name.

    Returns
    -------
    dict
        ``{name: (value, unit)}`` of :data:`CONTROLLER_PARAMETERS`.
    """
    values = {"x_d": sc.setpoint[0], "y_d": sc.setpoint[1], "theta_d": sc.setpoint[2], "k": gains.k,
              "alpha0": gains.alpha0, "alpha1": gains.alpha1, "delta_min": gains.delta_min,
              "phase0": gains.phase0, "sample_period": sc.step}
    return {n: (_finite(values[n], f"controller parameter {n}"), fmu_unit(cvars[n])) for n in CONTROLLER_PARAMETERS}


def _plant_parameters(sc: Scenario, pvars: dict[str, Any], role_names: dict[str, str],
                      plant_path: Path) -> dict[str, tuple[float, str | None]]:
    """The plant FMU's ``.ssv`` values: the initial pose as its pose outputs' start values, then the
    scenario's ``start_values``.

    Parameters
    ----------
    sc : the scenario.
    pvars : the plant FMU's variables by name.
    role_names : the plant's variable of each role.
    plant_path : the plant FMU (named in a refusal).

    Returns
    -------
    dict
        ``{name: (value, unit)}``.
    """
    out = {}
    for role, value in zip(POSE, sc.initial):
        var = pvars[role_names[role]]
        if var.initial not in (None, "exact", "approx") and var.causality == "output":
            raise SspExportError(f"the plant's {var.name} has initial={var.initial}: its start value (the initial "
                                 f"pose) cannot be set")
        out[var.name] = (_finite(value, f"initial {role}"), fmu_unit(var) or ROLE_UNIT[role])
    for name, value in sc.start_values.items():
        if name not in pvars:
            raise SspExportError(f"scenario start_values: the plant FMU {plant_path.name} has no variable '{name}'")
        out[name] = (_finite(value, f"start value {name}"), fmu_unit(pvars[name]))
    return out


def _check_connection_units(components: tuple[Component, Component], connections: tuple[Connection, ...]) -> None:
    """SspExportError for a connection whose two ends declare different units (no engine converts).

    Parameters
    ----------
    components : ``(plant, controller)``.
    connections : the loop's connections.
    """
    for c in connections:
        a = components[0 if c.start_element == PLANT else 1].connector(c.start_connector)
        b = components[0 if c.end_element == PLANT else 1].connector(c.end_connector)
        if a.unit != b.unit:
            raise SspExportError(f"mismatched units: {c.start_element}.{a.name} is [{a.unit}], "
                                 f"{c.end_element}.{b.name} is [{b.unit}] (the SSP engines convert no units)")


def _unit_table(components: tuple[Component, ...], defined: dict[str, dict[str, float]]) -> dict[str, dict[str, float]]:
    """The ``<ssd:Units>`` of the units the loop uses: each from the FMUs' ``<UnitDefinitions>``, else
    a role's SI unit; sorted by name.

    Parameters
    ----------
    components : the loop's components (their connectors' and parameters' units).
    defined : the FMUs' unit definitions (:func:`_unit_definitions`).

    Returns
    -------
    dict
        ``{unit: {base: exponent, ...}}``.
    """
    used = {c.unit for comp in components for c in comp.connectors if c.unit} | \
        {u for comp in components for _, u in comp.parameters.values() if u}
    units = dict(defined)
    for u in sorted(used - set(units)):
        if u not in _ROLE_DIMENSION:
            raise SspExportError(f"unit '{u}' is declared by no FMU's <UnitDefinitions>: its SI dimension is unknown")
        units[u] = dict(_ROLE_DIMENSION[u])
    return {u: units[u] for u in sorted(used)}


# -- the documents --------------------------------------------------------------------------------

def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def _num(x: float) -> str:
    return repr(float(x))


def _real(parent, prefix: str, unit: str | None, **attrs: str):
    from lxml import etree
    el = etree.SubElement(parent, _q(prefix, "Real"), **attrs)
    if unit:
        el.set("unit", unit)
    return el


def ssd_document(loop: Loop) -> bytes:
    """``SystemStructure.ssd`` of ``loop`` (SSP 1.0), UTF-8 bytes.

    Parameters
    ----------
    loop : Loop
        What to describe.

    Returns
    -------
    bytes
        The XML document.
    """
    from lxml import etree
    root = etree.Element(_q("ssd", "SystemStructureDescription"), nsmap=NS, version="1.0", name=loop.name)
    system = etree.SubElement(root, _q("ssd", "System"), name=loop.name, description=loop.description)
    elements = etree.SubElement(system, _q("ssd", "Elements"))
    for comp in loop.components:
        el = etree.SubElement(elements, _q("ssd", "Component"), name=comp.name, type=_FMU_MIME, source=comp.source)
        conns = etree.SubElement(el, _q("ssd", "Connectors"))
        for c in comp.connectors:
            _real(etree.SubElement(conns, _q("ssd", "Connector"), name=c.name, kind=c.kind), "ssc", c.unit)
        bindings = etree.SubElement(el, _q("ssd", "ParameterBindings"))
        etree.SubElement(bindings, _q("ssd", "ParameterBinding"), source=comp.ssv)
    connections = etree.SubElement(system, _q("ssd", "Connections"))
    for c in loop.connections:
        etree.SubElement(connections, _q("ssd", "Connection"), startElement=c.start_element,
                         startConnector=c.start_connector, endElement=c.end_element, endConnector=c.end_connector)
    if loop.units:
        units = etree.SubElement(root, _q("ssd", "Units"))
        for name, dims in loop.units.items():
            u = etree.SubElement(units, _q("ssc", "Unit"), name=name)
            etree.SubElement(u, _q("ssc", "BaseUnit"), **{k: (str(int(v)) if k in _BASE else _num(v))
                                                           for k, v in dims.items()})
    exp = etree.SubElement(root, _q("ssd", "DefaultExperiment"), startTime=_num(loop.start_time),
                           stopTime=_num(loop.stop_time))
    ann = etree.SubElement(etree.SubElement(exp, _q("ssd", "Annotations")), _q("ssc", "Annotation"),
                           type=OSP_ANNOTATION)
    etree.SubElement(etree.SubElement(ann, _q("osp", "Algorithm")), _q("osp", "FixedStepAlgorithm"),
                     baseStepSize=_num(loop.step))
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def ssv_document(component: Component) -> bytes:
    """``resources/<component>.ssv``: the component's parameter values (SSP 1.0), UTF-8 bytes.

    Parameters
    ----------
    component : Component
        Whose values.

    Returns
    -------
    bytes
        The XML document.
    """
    from lxml import etree
    root = etree.Element(_q("ssv", "ParameterSet"), nsmap={"ssv": NS["ssv"], "ssc": NS["ssc"]}, version="1.0",
                         name=component.name)
    params = etree.SubElement(root, _q("ssv", "Parameters"))
    for name, (value, unit) in component.parameters.items():
        _real(etree.SubElement(params, _q("ssv", "Parameter"), name=name), "ssv", unit, value=_num(value))
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def schema_dir() -> Path:
    """The SSP 1.0 XML schemas that fmpy ships (``fmpy/ssp/schema``)."""
    import fmpy.ssp
    return Path(fmpy.ssp.__file__).resolve().parent / "schema"


def validate_documents(ssd: bytes, ssvs: dict[str, bytes]) -> None:
    """Check ``ssd`` against ``SystemStructureDescription.xsd`` and each ``.ssv`` against
    ``SystemStructureParameterValues.xsd`` (fmpy's copies of the SSP 1.0 schemas).

    Parameters
    ----------
    ssd : bytes
        The system structure description.
    ssvs : dict of str to bytes
        The parameter value files by their name in the archive.

    Raises
    ------
    SspExportError
        A document is not valid (the first schema error, with its line).
    """
    from lxml import etree
    docs = [("SystemStructure.ssd", ssd, "SystemStructureDescription.xsd")]
    docs += [(name, data, "SystemStructureParameterValues.xsd") for name, data in ssvs.items()]
    for name, data, xsd in docs:
        schema = etree.XMLSchema(etree.parse(str(schema_dir() / xsd)))
        tree = etree.fromstring(data)
        if not schema.validate(tree):
            err = schema.error_log.last_error
            raise SspExportError(f"{name} is not valid SSP 1.0 ({xsd}), line {err.line}: {err.message}")


def write_ssp(loop: Loop, out: str | Path) -> Path:
    """Write ``loop`` as the archive ``out`` (validated first; never replaces anything).

    Parameters
    ----------
    loop : Loop
        What to write.
    out : str or Path
        The archive, ``*.ssp``; nothing may exist at that name.

    Returns
    -------
    Path
        ``out``.

    Raises
    ------
    SspExportError
        ``out`` does not end in ``.ssp``, exists, or its folder is missing; a document is not valid.
    """
    out = Path(out)
    if out.suffix != ".ssp":
        raise SspExportError(f"the SSP archive's name must end in .ssp (libcosim reads it by that), got {out.name}")
    if os.path.lexists(out):
        raise SspExportError(f"{out} exists: not replaced (remove it or choose another name)")
    if not out.parent.is_dir():
        raise SspExportError(f"folder {out.parent} does not exist")
    ssd = ssd_document(loop)
    ssvs = {c.ssv: ssv_document(c) for c in loop.components}
    validate_documents(ssd, ssvs)
    fd, tmp = tempfile.mkstemp(prefix=f".{out.name}.", suffix=".part", dir=out.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            with zipfile.ZipFile(f, "w", compression=zipfile.ZIP_DEFLATED) as zf:
                zf.writestr("SystemStructure.ssd", ssd)
                for name, data in ssvs.items():
                    zf.writestr(name, data)
                for comp in loop.components:
                    zf.write(comp.fmu, comp.source)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)
        try:
            os.link(tmp, out)              # fails if the name was taken meanwhile: nothing replaced
        except FileExistsError:
            raise SspExportError(f"{out} appeared while writing: not replaced (remove it or choose another name)") \
                from None
    finally:
        Path(tmp).unlink(missing_ok=True)
    return out


def export_ssp(scenario: Scenario | str | Path | None, out: str | Path, *, plant: str | Path | None = None,
               controller: str | Path | None = None) -> Path:
    """Write the scenario's closed loop as the SSP 1.0 archive ``out`` (see the module docstring).

    Parameters
    ----------
    scenario : Scenario, str, Path or None
        The scenario (None: the shipped default).
    out : str or Path
        The archive to create (``*.ssp``, must not exist).
    plant, controller : str or Path, optional
        The FMUs (see :func:`loop_of_scenario`).

    Returns
    -------
    Path
        ``out``.
    """
    return write_ssp(loop_of_scenario(scenario, plant=plant, controller=controller), out)


def read_default_experiment(ssp: str | Path) -> tuple[float, float, float]:
    """``(start_time, stop_time, step)`` of an archive this module wrote (the step from the OSP annotation).

    Parameters
    ----------
    ssp : str or Path
        The archive.

    Returns
    -------
    tuple of float
        Start time, stop time and communication step [s].

    Raises
    ------
    SspExportError
        The archive has no ``SystemStructure.ssd``, no default experiment or no step.
    """
    try:
        root = ssd_root(ssp)        # checked and parsed as the reader parses it (no DTD, bounded)
    except SspError as exc:
        raise SspExportError(f"cannot read {ssp}: {first_line(exc).removeprefix(f'{Path(ssp)}: ')}") from None
    exp = root.find("ssd:DefaultExperiment", NS)
    step = None if exp is None else exp.find(".//osp:FixedStepAlgorithm", NS)
    if exp is None or exp.get("stopTime") is None or step is None or step.get("baseStepSize") is None:
        raise SspExportError(f"{ssp}: no default experiment with stopTime and an osp:FixedStepAlgorithm baseStepSize")
    start = _finite(exp.get("startTime", "0"), "startTime")
    stop, h = _finite(exp.get("stopTime"), "stopTime"), _finite(step.get("baseStepSize"), "baseStepSize")
    if not (h > 0 and stop > start):
        raise SspExportError(f"{ssp}: the default experiment needs stopTime > startTime and a step > 0")
    return start, stop, h
