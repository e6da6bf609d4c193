"""An SSP system as the master's plant and controller: several Co-Simulation FMUs stepped together.

    system = open_system("LOOP.ssp")       # SspSystem: .plant (SystemPlant), .controller (FmuController or None)
    simulate(system.plant, system.controller, stop_time=20, step=1e-2)

The project's master (:func:`orchestrate.cosim.master.simulate`) drives one plant and one controller
block. An SSP system is cut into those two:

* the **controller** is the component whose FMU reads the pose and writes the velocity commands
  (input connectors ``x, y, theta`` and output connectors ``v, omega``: ``WMR.Control.DixonController``
  and any FMU with its interface); :class:`FmuController` is a controller block over it;
* every other component belongs to the **plant**, :class:`SystemPlant`, a Co-Simulation plant with the
  adapter's methods over the components' :class:`~orchestrate.plant.adapter.Plant` objects.

Roles of the system plant: its inputs are the plant connectors the controller's outputs feed (named
by the controller's connector: ``v``, ``omega``) or, without a controller, the system's input
connectors; its outputs are the plant connectors that feed the controller (named by the controller's
connector), the system's output connectors, and every other component output named like one of the
plant roles of :mod:`orchestrate.plant.interface` (``v``, ``omega``, ``w_R``, ``i_R``, ...), so that
the record has the columns of one plant.

Coupling (what :meth:`SystemPlant.do_step` holds): every connection between two plant components
carries the value its start connector had at the start of the communication step, held over the
step; all components are then stepped from ``t`` to ``t + h`` (Jacobi). The coupling variables thus
lag by up to one step, an error of order ``h`` against the same equations in one FMU (docs/ssp.md).
Connections are checked before any FMU is instantiated: each end a variable of its FMU with the
causality its connector declares, both ends of the same unit.
"""

from __future__ import annotations

import math
import shutil
import tempfile
import weakref
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
from fmpy import read_model_description

from orchestrate.plant.adapter import Plant, PlantError
from orchestrate.plant.interface import OPTIONAL_OUTPUTS, PLANT_KINDS, PlantInterface, RoleMap, fmu_unit
from orchestrate.plant.safety import FMUSafetyError, check_fmu_archive
from orchestrate.ssp.read import Component, Connection, SspError, SystemDescription, read_ssp
from orchestrate.units import UNITS, to_si_factor

__all__ = ["SystemPlant", "FmuController", "SspSystem", "open_system", "CONTROLLER_INPUTS", "CONTROLLER_COMMANDS",
           "same_unit"]

#: The connectors that make a component the system's controller (the DixonController's interface).
CONTROLLER_INPUTS = ("x", "y", "theta")
CONTROLLER_COMMANDS = ("v", "omega")
#: The controller FMU's parameters reported as the run's setpoint (summary.json, the error columns).
SETPOINT_PARAMETERS = ("x_d", "y_d", "theta_d")
#: Causalities each connector kind may map to.
_CAUSALITIES = {"input": ("input",), "output": ("output",), "parameter": ("parameter",),
                "calculatedParameter": ("calculatedParameter",), "inout": ("input", "output")}


def same_unit(a: str | None, b: str | None) -> bool:
    """Whether two unit strings name the same unit: equal, or (both in the units table) the same SI
    unit and factor (``N.m`` and ``N*m``); an empty or missing unit matches only itself.

    Parameters
    ----------
    a, b : the units of the two ends of a connection (None: none declared).

    Returns
    -------
    bool
    """
    a, b = a or "", b or ""
    if a == b:
        return True
    if a in UNITS and b in UNITS:
        return UNITS[a][0] == UNITS[b][0] and math.isclose(to_si_factor(a), to_si_factor(b), rel_tol=1e-15)
    return False


def _si_scale(unit: str | None) -> float:
    """Factor to SI of a unit the table knows (1 for none or an unknown one: the value is taken as it is)."""
    return to_si_factor(unit) if unit and unit in UNITS else 1.0


def _known(m: RoleMap) -> RoleMap:
    """``m`` with its unit kept only when the units table knows it (else scale 1, the value as it is)."""
    return m if m.unit in UNITS else RoleMap(m.role, m.name)


class _Unit:
    """One component: its SSD description and the adapter's Plant over its FMU (raw FMU units)."""

    def __init__(self, comp: Component, fmu: Path, ssp: Path):
        self.comp = comp
        self.name = comp.name
        try:                    # the archive checked before fmpy reads or extracts anything of it
            check_fmu_archive(fmu, interface_type="CS")
        except FMUSafetyError as exc:
            raise SspError(f"{ssp}: component '{comp.name}': {comp.source}: {exc}") from None
        try:
            md = read_model_description(str(fmu), validate=False)
        except Exception as exc:  # noqa: BLE001 -- fmpy raises bare Exceptions for broken archives
            raise SspError(f"{ssp}: component '{comp.name}': {comp.source} is not a readable FMU: "
                           f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}") from None
        if md.coSimulation is None:
            raise SspError(f"{ssp}: component '{comp.name}': {comp.source} has no Co-Simulation interface "
                           f"(an SSP system steps Co-Simulation FMUs)")
        self.variables = {v.name: v for v in md.modelVariables}
        self.units: dict[str, str | None] = {}
        for c in comp.connectors:
            var = self.variables.get(c.name)
            if var is None:
                raise SspError(f"{ssp}: connector '{comp.name}.{c.name}' is an unknown variable: {comp.source} has "
                               f"no variable '{c.name}'")
            if var.causality not in _CAUSALITIES[c.kind]:
                raise SspError(f"{ssp}: connector '{comp.name}.{c.name}' is declared {c.kind} but the FMU's "
                               f"variable is {var.causality}")
            declared = fmu_unit(var)
            if c.unit is not None and declared is not None and not same_unit(c.unit, declared):
                raise SspError(f"{ssp}: connector '{comp.name}.{c.name}' has unit {c.unit} but the FMU declares "
                               f"{declared}")
            self.units[c.name] = c.unit if c.unit is not None else declared
        for name in comp.parameters:
            if name not in self.variables:
                raise SspError(f"{ssp}: parameter '{comp.name}.{name}' is an unknown variable: {comp.source} has "
                               f"no variable '{name}'")
        self.inputs = tuple(c.name for c in comp.connectors if c.kind in ("input", "inout"))
        self.outputs = tuple(c.name for c in comp.connectors if c.kind in ("output", "inout"))
        iface = PlantInterface("component", tuple(RoleMap(n, n) for n in self.inputs),
                               tuple(RoleMap(n, n) for n in self.outputs), source=f"{ssp.name}:{comp.name}")
        try:
            self.plant = Plant(fmu, iface, interface_type="CS")
        except PlantError as exc:
            raise SspError(f"{ssp}: component '{comp.name}': {exc}") from None
        self.u = np.zeros(len(self.inputs))
        self.y = np.zeros(len(self.outputs))

    def start_value(self, name: str) -> float:
        """A variable's value at the start: the SSP's binding, else the FMU's start value."""
        if name in self.comp.parameters:
            return float(self.comp.parameters[name])
        return self.plant.start_value(name)


@dataclass(frozen=True)
class _Link:
    """Where one input of a component gets its value: the ``index``-th output of ``source``."""

    unit: int
    input: int
    source: int
    output: int


class SystemPlant:
    """The plant components of an SSP system as one Co-Simulation plant (the adapter's methods the
    master uses: ``initialize``, ``outputs``, ``do_step``, ``set_inputs``, ``close``, ...)."""

    kind = "CS"
    nx = 0
    has_discrete_inputs = False

    def __init__(self, path: Path, units: Sequence[_Unit], inputs: Sequence[tuple[str, str, str]],
                 outputs: Sequence[tuple[str, str, str]], links: Sequence[_Link], kind: str,
                 owned: Sequence[Any] = ()):
        self.path = path
        self._units = list(units)
        index = {u.name: k for k, u in enumerate(self._units)}
        # (role, component, connector) of each input and output role; values exchanged in SI
        self._in = [(index[c], self._units[index[c]].inputs.index(n)) for _, c, n in inputs]
        self._out = [(index[c], self._units[index[c]].outputs.index(n)) for _, c, n in outputs]
        in_maps = tuple(RoleMap(r, f"{c}.{n}", self._units[index[c]].units.get(n)) for r, c, n in inputs)
        out_maps = tuple(RoleMap(r, f"{c}.{n}", self._units[index[c]].units.get(n)) for r, c, n in outputs)
        # the master divides a pose start value by the role's scale: FMU units
        self.interface = PlantInterface(kind, tuple(_known(m) for m in in_maps), tuple(_known(m) for m in out_maps),
                                        source=str(path))
        self._in_scale = np.array([m.scale for m in self.interface.inputs])
        self._out_scale = np.array([m.scale for m in self.interface.outputs])
        self.input_roles = self.interface.input_roles
        self.output_roles = self.interface.output_roles
        self._links = list(links)
        versions = sorted({u.plant.fmi_version for u in self._units})
        self.fmi_version = versions[0] if len(versions) == 1 else "+".join(versions)
        self._owned = list(owned)          # the controller's FMU: closed with the plant (the master closes this)
        self.time = 0.0

    # -- what the master asks before the run --------------------------------------
    def native_blocker(self) -> str | None:
        """Why the native loop cannot run this plant: always (it steps one FMU)."""
        return "an SSP system of several FMUs runs on the Python loop (the native loop steps one FMU)"

    def _split(self, name: str) -> tuple[_Unit, str]:
        comp, _, var = name.partition(".")
        for u in self._units:
            if u.name == comp and var:
                return u, var
        raise SspError(f"{self.path.name}: '{name}' names no variable of the system's plant components "
                       f"(component.variable, components {', '.join(u.name for u in self._units)})")

    def find(self, name: str):
        """``(variable, element)`` of ``component.variable``, None if the component lacks it."""
        u, var = self._split(name)
        return u.plant.find(var)

    def variable(self, name: str):
        """The fmpy variable ``component.variable``."""
        u, var = self._split(name)
        return u.plant.variable(var)

    def start_value(self, name: str) -> float:
        """``component.variable``, or a bare name every plant component that declares it agrees on
        (a model-based controller reads ``m``, ``r``, ``R_a``, ... so)."""
        if "." in name:
            u, var = self._split(name)
            return u.start_value(var)
        found = {u.name: u.start_value(name) for u in self._units if name in u.variables}
        if not found:
            raise PlantError(f"{self.path.name}: no plant component has a variable '{name}'")
        if len(set(found.values())) > 1:
            raise PlantError(f"{self.path.name}: parameter '{name}' differs between the components "
                             + ", ".join(f"{k} ({v:g})" for k, v in found.items()) + ": bind one value")
        return next(iter(found.values()))

    # -- the run ------------------------------------------------------------------
    def initialize(self, start_values: Mapping[str, float] | None = None, start_time: float = 0.0,
                   tolerance: float | None = None) -> None:
        """Initialize every component: its SSP parameter values, then ``start_values`` (by
        ``component.variable``, FMU units) over them; read the outputs at the start."""
        per: dict[str, dict[str, float]] = {u.name: dict(u.comp.parameters) for u in self._units}
        for name, value in (start_values or {}).items():
            u, var = self._split(name)
            per[u.name][var] = value
        for u in self._units:
            u.plant.initialize(per[u.name], start_time=start_time, tolerance=tolerance)
        for u in self._units:
            u.plant.outputs(out=u.y)
        self.time = start_time

    def set_inputs(self, u: np.ndarray) -> None:
        """Hold the system's inputs ``u`` (role order, SI) for the next step."""
        for value, scale, (k, i) in zip(u, self._in_scale, self._in):
            self._units[k].u[i] = value / scale

    def outputs(self, out: np.ndarray | None = None) -> np.ndarray:
        """The output roles (SI) at the current communication point."""
        out = np.empty(len(self._out)) if out is None else out
        for j, ((k, i), scale) in enumerate(zip(self._out, self._out_scale)):
            out[j] = self._units[k].y[i] * scale
        return out

    def do_step(self, t: float, h: float, u: np.ndarray) -> None:
        """Advance every component from ``t`` to ``t + h``: the system's inputs ``u`` and each
        connection's value at ``t`` held over the step (Jacobi), then the outputs at ``t + h`` read."""
        self.set_inputs(u)
        for link in self._links:
            self._units[link.unit].u[link.input] = self._units[link.source].y[link.output]
        for unit in self._units:
            unit.plant.do_step(t, h, unit.u)
        for unit in self._units:
            unit.plant.outputs(out=unit.y)
        self.time = t + h

    def close(self) -> None:
        """End every component's instance (and the controller's); safe to call twice."""
        for p in [u.plant for u in self._units] + self._owned:
            p.close()


class FmuController:
    """A controller block (the master's protocol) over a Co-Simulation controller FMU.

    The FMU holds its own state (``n_states`` is 0). ``signals`` at ``t`` writes the measured pose and
    reads the outputs: the commands ``v, omega`` first, then every other output connector (``w``, ``z1``,
    ...). Which values those are depends on the FMU:

    * **sampled** (its commands are ``discrete`` outputs, ``WMR.Control.DixonController``): the values it
      holds over ``[t, t + h)`` exist only once its sample at ``t`` has been taken, inside ``doStep``. So
      ``signals`` steps the controller over ``[t, t + step]`` first (the controller before the plant: a
      Gauss-Seidel order, causal because a sample at ``t`` reads only the pose at ``t``) and ``advance``
      has nothing left to do. The commands held over each step are then the law at the step's start, the
      zero-order hold of the master's own sampled loop.
    * **continuous** outputs (a law evaluated at its inputs): ``signals`` reads them after writing the
      pose, and ``advance`` is the ``doStep`` over the communication step with the pose held.

    Parameters
    ----------
    unit : the controller component.
    measured, commands : its input connectors fed by the plant, its output connectors feeding the plant.
    start_time : when the run starts [s] (the FMU is initialized then, in :meth:`initial_state`).
    """

    n_states = 0

    def __init__(self, unit: _Unit, measured: Sequence[str], commands: Sequence[str], start_time: float = 0.0):
        self._unit = unit
        #: The controller's component name in the SSP.
        self.component = unit.name
        self.measured_roles = tuple(measured)
        self.command_names = tuple(commands)
        others = tuple(n for n in unit.outputs if n not in self.command_names)
        self.signal_names = self.command_names + others
        self._in_idx = [unit.inputs.index(n) for n in self.measured_roles]
        self._out_idx = np.array([unit.outputs.index(n) for n in self.signal_names], dtype=int)
        self._in_scale = np.array([_si_scale(unit.units.get(n)) for n in self.measured_roles])
        self._out_scale = np.array([_si_scale(unit.units.get(n)) for n in self.signal_names])
        self.start_time = start_time
        self.tolerance: float | None = None
        #: The communication step [s] a sampled controller is stepped over in :meth:`signals`.
        self.step: float | None = None
        #: The commands are discrete outputs: the controller is stepped before the plant.
        #: Parameter values that replace the SSP's (``k``, ``x_d``, ...; the command line's flags).
        self.overrides: dict[str, float] = {}
        self.sampled = all(getattr(unit.variables[n], "variability", None) == "discrete" for n in self.command_names)
        self._stepped_at: float | None = None

    def describe(self) -> dict[str, Any]:
        """The FMU, its bound parameters as gains, its setpoint parameters (summary.json)."""
        u = self._unit
        info: dict[str, Any] = {"controller": f"FMU {Path(u.comp.source).name} (component '{u.name}')"}
        values = dict(u.comp.parameters) | self.overrides
        try:
            info["setpoint"] = [float(values[n]) if n in values else float(u.start_value(n))
                                for n in SETPOINT_PARAMETERS]
        except (PlantError, SspError):
            info.pop("setpoint", None)
        gains = {k: float(v) for k, v in values.items() if k not in SETPOINT_PARAMETERS}
        if gains:
            info["gains"] = gains
            if "delta_min" in gains:
                info["delta_min"] = gains["delta_min"]
        return info

    def set_parameters(self, values: Mapping[str, float]) -> None:
        """Replace the SSP's values of the controller FMU's parameters (SspError for a name it lacks).

        Parameters
        ----------
        values : by the FMU's variable name, e.g. ``{"k": 1.0, "x_d": 0.5}``.
        """
        u = self._unit
        for name in values:
            var = u.variables.get(name)
            if var is None or var.causality != "parameter":
                raise SspError(f"the controller FMU {Path(u.comp.source).name} has no parameter '{name}'")
        self.overrides |= {k: float(v) for k, v in values.items()}

    def initial_state(self) -> np.ndarray:
        """Initialize the FMU (its SSP parameters) at :attr:`start_time`; no state for the master."""
        self._unit.plant.initialize(dict(self._unit.comp.parameters) | self.overrides, start_time=self.start_time,
                                    tolerance=self.tolerance)
        self._stepped_at = None
        return np.zeros(0)

    def _hold(self, measured: np.ndarray) -> None:
        """The measured pose (SI) into the component's input buffer, FMU units (written by the next
        ``set_inputs`` or ``do_step``, which writes it itself)."""
        u = self._unit
        for k, value, scale in zip(self._in_idx, measured, self._in_scale):
            u.u[k] = value / scale

    def signals(self, t: float, measured: np.ndarray, xc: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        self._hold(measured)
        if self.sampled and self._stepped_at != t:
            if self.step is None:
                raise SspError("a sampled controller FMU needs the communication step (FmuController.step)")
            self._unit.plant.do_step(t, self.step, self._unit.u)     # its sample at t: the commands over [t, t + h)
            self._stepped_at = t
        else:
            self._unit.plant.set_inputs(self._unit.u)
        y = self._unit.plant.outputs(out=self._unit.y)
        out = np.empty(len(self.signal_names)) if out is None else out     # no new array per step
        np.take(y, self._out_idx, out=out)
        out *= self._out_scale
        return out

    def derivative(self, t: float, measured: np.ndarray, xc: np.ndarray) -> np.ndarray:
        raise SspError("a controller FMU advances by doStep: run the SSP in sampled mode")

    def advance(self, t: float, h: float, measured: np.ndarray, xc: np.ndarray) -> np.ndarray:
        if self.sampled:
            return xc                   # stepped in signals at t already
        self._hold(measured)
        self._unit.plant.do_step(t, h, self._unit.u)
        return xc


class SspSystem:
    """An opened SSP: the plant (always) and the controller FMU's block (None without one); the folder
    the FMUs were copied into is removed by :meth:`close` (or when the object is collected)."""

    def __init__(self, description: SystemDescription, plant: SystemPlant, controller: FmuController | None,
                 folder: Path):
        self.description, self.plant, self.controller, self.folder = description, plant, controller, folder
        self._remove = weakref.finalize(self, shutil.rmtree, str(folder), True)

    def close(self) -> None:
        """Close every FMU instance and remove the folder the FMUs were copied into."""
        self.plant.close()
        self._remove()


def _extract(ssd: SystemDescription) -> Path:
    """The FMUs the system names, copied out of the archive into a new private folder (its entries
    were checked by :func:`~orchestrate.ssp.read.read_ssp`; nothing else is extracted)."""
    folder = Path(tempfile.mkdtemp(prefix="wmr-ssp-"))
    with zipfile.ZipFile(ssd.path) as zf:
        for k, comp in enumerate(ssd.components):
            target = folder / f"{k}_{Path(comp.source).name}"
            with zf.open(comp.source) as src, open(target, "xb") as dst:   # a new file in our own folder
                shutil.copyfileobj(src, dst)
    return folder


def _is_controller(comp: Component) -> bool:
    kinds = {c.name: c.kind for c in comp.connectors}
    return all(kinds.get(n) == "input" for n in CONTROLLER_INPUTS) and \
        all(kinds.get(n) == "output" for n in CONTROLLER_COMMANDS)


def _plant_kind(input_roles: Sequence[str], output_roles: Sequence[str]) -> str:
    for kind, roles in PLANT_KINDS.items():
        if set(roles["inputs"]) == set(input_roles) and set(roles["outputs"]) <= set(output_roles):
            return kind
    return "ssp"


def open_system(path: str | Path, *, controller: bool = True) -> SspSystem:
    """Read an SSP, check its connections against its FMUs, and open them (see the module docstring).

    Parameters
    ----------
    path : the ``.ssp`` file.
    controller : look for a controller component (``run``); False: every component is plant
        (``simulate``, open loop).

    Returns
    -------
    SspSystem

    Raises
    ------
    SspError
        One line naming the cause: what :func:`~orchestrate.ssp.read.read_ssp` refuses, a connector that
        is not a variable of its FMU (or has another causality or unit), a connection between ends of
        different units, from an input or into an output, an input fed twice, two controllers.
    """
    ssd = read_ssp(path)
    ssp = ssd.path
    folder = _extract(ssd)
    units: list[_Unit] = []
    try:
        units = [_Unit(c, folder / f"{k}_{Path(c.source).name}", ssp) for k, c in enumerate(ssd.components)]
        return _assemble(ssd, units, folder, controller)
    except BaseException:
        for u in units:
            u.plant.close()
        shutil.rmtree(folder, ignore_errors=True)
        raise


def _unit_of(ssd: SystemDescription, units: Mapping[str, _Unit], element: str | None, connector: str) -> str | None:
    if element is None:
        return next(c.unit for c in ssd.connectors if c.name == connector)
    return units[element].units.get(connector)


def _check_connection(ssd: SystemDescription, units: Mapping[str, _Unit], conn: Connection) -> None:
    ssp = ssd.path
    start_kind = (next(c.kind for c in ssd.connectors if c.name == conn.start_connector) if conn.start_element is None
                  else units[conn.start_element].comp.connector(conn.start_connector).kind)
    end_kind = (next(c.kind for c in ssd.connectors if c.name == conn.end_connector) if conn.end_element is None
                else units[conn.end_element].comp.connector(conn.end_connector).kind)
    # a component's output (or the system's input) starts a connection; a component's input (or the
    # system's output) ends it
    ok_start = ("input" if conn.start_element is None else "output", "inout")
    ok_end = ("output" if conn.end_element is None else "input", "inout")
    if start_kind not in ok_start or end_kind not in ok_end:
        raise SspError(f"{ssp}: connection {conn.start} -> {conn.end} goes from a {start_kind} to a {end_kind} "
                       f"connector (it must go from an output to an input)")
    a, b = _unit_of(ssd, units, conn.start_element, conn.start_connector), \
        _unit_of(ssd, units, conn.end_element, conn.end_connector)
    if not same_unit(a, b):
        raise SspError(f"{ssp}: connection {conn.start} -> {conn.end} joins mismatched units "
                       f"{a or '(none)'} and {b or '(none)'}")


def _assemble(ssd: SystemDescription, units: list[_Unit], folder: Path, want_controller: bool) -> SspSystem:
    ssp = ssd.path
    by_name = {u.name: u for u in units}
    fed: dict[str, str] = {}
    for conn in ssd.connections:
        _check_connection(ssd, by_name, conn)
        if conn.end in fed:
            raise SspError(f"{ssp}: input {conn.end} is fed twice ({fed[conn.end]} and {conn.start})")
        fed[conn.end] = conn.start
    ctrl = [u for u in units if want_controller and _is_controller(u.comp)]
    if len(ctrl) > 1:
        raise SspError(f"{ssp}: components {', '.join(u.name for u in ctrl)} all look like the controller "
                       f"(inputs x, y, theta and outputs v, omega): one controller FMU per system")
    cu = ctrl[0] if ctrl else None
    plant_units = [u for u in units if u is not cu]
    if not plant_units:
        raise SspError(f"{ssp}: the system has a controller but no plant component")
    index = {u.name: k for k, u in enumerate(plant_units)}
    inputs: list[tuple[str, str, str]] = []       # (role, component, connector)
    outputs: list[tuple[str, str, str]] = []
    measured: list[str] = []
    commands: list[str] = []
    links: list[_Link] = []
    for conn in ssd.connections:
        s, e = conn.start_element, conn.end_element
        if cu is not None and s == cu.name and e == cu.name:
            raise SspError(f"{ssp}: connection {conn.start} -> {conn.end} feeds the controller back to itself")
        if cu is not None and e == cu.name:
            if s is None:
                raise SspError(f"{ssp}: controller input {conn.end} is fed by the system's input "
                               f"{conn.start_connector}: connect it to a plant output")
            outputs.append((conn.end_connector, s, conn.start_connector))
            measured.append(conn.end_connector)
        elif cu is not None and s == cu.name:
            if e is None:
                continue                   # a controller output shown at the system: it is recorded anyway
            inputs.append((conn.start_connector, e, conn.end_connector))
            commands.append(conn.start_connector)
        elif s is None:
            inputs.append((conn.start_connector, e, conn.end_connector))
        elif e is None:
            outputs.append((conn.end_connector, s, conn.start_connector))
        else:
            k = index[e]
            links.append(_Link(k, plant_units[k].inputs.index(conn.end_connector), index[s],
                               plant_units[index[s]].outputs.index(conn.start_connector)))
    if cu is not None:
        missing = [n for n in cu.inputs if f"{cu.name}.{n}" not in fed]
        if missing:
            raise SspError(f"{ssp}: controller input(s) {', '.join(f'{cu.name}.{n}' for n in missing)} are not "
                           f"connected to the plant")
    roles = [r for r, _, _ in outputs]
    twice = sorted({r for r in roles if roles.count(r) > 1})
    if twice:
        raise SspError(f"{ssp}: two plant outputs would be recorded as '{twice[0]}'")
    known = PLANT_KINDS["motor_driven"]["outputs"] + PLANT_KINDS["rigid_body"]["outputs"] + OPTIONAL_OUTPUTS
    for role in dict.fromkeys(known):        # the one-plant columns the components provide
        if role in roles:
            continue
        having = [u for u in plant_units if role in u.outputs]
        if len(having) == 1:
            outputs.append((role, having[0].name, role))
            roles.append(role)
    order = {r: k for k, r in enumerate(dict.fromkeys(CONTROLLER_INPUTS + known))}
    outputs.sort(key=lambda o: order.get(o[0], len(order)))
    in_roles = [r for r, _, _ in inputs]
    kind = _plant_kind(in_roles, [r for r, _, _ in outputs])
    plant = SystemPlant(ssp, plant_units, inputs, outputs, links, kind, owned=[cu.plant] if cu else [])
    block = FmuController(cu, measured, commands) if cu is not None else None
    if cu is not None and set(commands) != set(CONTROLLER_COMMANDS):
        raise SspError(f"{ssp}: controller outputs {', '.join(CONTROLLER_COMMANDS)} must each feed a plant input "
                       f"(connected: {', '.join(commands) or 'none'})")
    return SspSystem(ssd, plant, block, folder)

