"""The scenario's closed loop as the SSP archive will describe it (:func:`loop_of_scenario`; no file
written): the plant and controller FMUs read and checked, their connectors with units, the five
connections, the ``.ssv`` values, the unit table and the default experiment. The archive itself is
written by :mod:`orchestrate.ssp.export` (what it holds and what is refused: that module's docstring).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from orchestrate.errors import first_line, WmrCosimError
from orchestrate.plant.interface import default_interface, fmu_unit, load_interface, PlantInterface
from orchestrate.plant.safety import check_fmu_archive, FMUSafetyError
from orchestrate.scenario.closed_loop import scenario_gains
from orchestrate.scenario.project import ensure_project_fmu
from orchestrate.scenario.schema import check_sensors
from orchestrate.scenario.scenario import as_scenario, PROJECT_FMU_DIR, Scenario
# one connector type for the archive written and the archive read
from orchestrate.ssp.read import Connector
from orchestrate.units import ROLE_UNIT

__all__ = ["SspExportError", "Connector", "Component", "Connection", "Loop", "NS", "OSP_ANNOTATION", "PLANT",
           "CONTROLLER", "CONTROLLER_FMU", "CONTROLLER_PARAMETERS", "CONTROLLER_OUTPUTS", "POSE", "COMMANDS",
           "BASE_UNITS", "finite", "as_scenario", "loop_of_scenario"]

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
#: The SI base units (and ``rad``) of a ``<ssc:BaseUnit>``, in the schema's order.
BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
_PROJECT_VARIANT = re.compile(r"^(?P<model>\w+)_(?:ME3|ME2|CS3|CS2)\.fmu$")


class SspExportError(WmrCosimError, ValueError):
    """The closed loop cannot be exported as asked (one line naming the cause)."""


@dataclass(frozen=True)
class Component:
    """One FMU of the loop with its connectors and its parameter values ``{name: (value, unit)}``;
    ``model_description`` is fmpy's reading of the FMU that :func:`loop_of_scenario` made (None: read
    on first use, :meth:`read_model_description`)."""

    name: str
    fmu: Path
    connectors: tuple[Connector, ...]
    parameters: dict[str, tuple[float, str | None]]
    model_description: Any = field(default=None, compare=False, repr=False)

    def read_model_description(self):
        """The FMU's model description: the one the loop was made from, else the file read as
        :func:`loop_of_scenario` reads it (archive checked first, one line on a failure).

        Returns
        -------
        fmpy.model_description.ModelDescription
            Its variables, FMI version and interfaces.
        """
        if self.model_description is not None:
            return self.model_description
        return _read_fmu(self.fmu, self.name)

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
    """fmpy's model description of ``path`` (:func:`_read_fmu`); Co-Simulation required."""
    md = _read_fmu(path, what)
    if md.coSimulation is None:
        raise SspExportError(f"the {what} FMU {path.name} has no Co-Simulation interface: the SSP's engines "
                             f"step each FMU with doStep (give its _CS2 variant)")
    return md


def _read_fmu(path: Path, what: str):
    """fmpy's model description of ``path`` (one line on any failure), the archive checked first
    (:func:`~orchestrate.plant.safety.check_fmu_archive`)."""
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
        dims: dict[str, float] = {k: int(getattr(base, k)) for k in BASE_UNITS if getattr(base, k)}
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


def finite(value: Any, what: str) -> float:
    """``value`` as a finite float, else :class:`SspExportError` naming ``what`` (one line).

    Parameters
    ----------
    value : Any
        A number or its text.
    what : str
        What it is (named in the refusal).

    Returns
    -------
    float
        The value.
    """
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise SspExportError(f"{what} must be a number, got {value!r}") from None
    if not math.isfinite(x):
        raise SspExportError(f"{what} must be finite, got {value!r}")
    return x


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
    # a role both an input and an output (a plant that outputs the v, omega it is commanded): the input
    # is what the controller's commands feed, the output is not connected
    role_names = {r.role: r.name for r in iface.outputs} | {r.role: r.name for r in iface.inputs}
    for r in iface.inputs + iface.outputs:
        if r.role in POSE + COMMANDS and r.scale != 1.0:
            raise SspExportError(f"plant role {r.role} is {r.name} in {r.unit}, not SI: the SSP engines "
                                 f"convert no units")

    plant_conns, ctrl_conns = _loop_connectors(pvars, cvars, role_names, plant_path, ctrl_path)
    ctrl_params = _controller_parameters(sc, gains, cvars)
    plant_params = _plant_parameters(sc, pvars, role_names, plant_path)
    components = (Component(PLANT, plant_path, plant_conns, plant_params, pmd),      # read once, passed on
                  Component(CONTROLLER, ctrl_path, ctrl_conns, ctrl_params, cmd))
    connections = tuple(Connection(PLANT, role_names[r], CONTROLLER, r) for r in POSE) + \
        tuple(Connection(CONTROLLER, r, PLANT, role_names[r]) for r in COMMANDS)
    _check_connection_units(components, connections)
    units = _unit_table(components, _unit_definitions(pmd) | _unit_definitions(cmd))
    return Loop("loop", components, connections, units, 0.0, finite(sc.stop_time, "stop_time"),
                finite(sc.step, "step"),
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
    return {n: (finite(values[n], f"controller parameter {n}"), fmu_unit(cvars[n])) for n in CONTROLLER_PARAMETERS}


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
        out[var.name] = (finite(value, f"initial {role}"), fmu_unit(var) or ROLE_UNIT[role])
    for name, value in sc.start_values.items():
        if name not in pvars:
            raise SspExportError(f"scenario start_values: the plant FMU {plant_path.name} has no variable '{name}'")
        out[name] = (finite(value, f"start value {name}"), fmu_unit(pvars[name]))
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
