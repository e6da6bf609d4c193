"""Plant interface descriptions: which FMU variable plays which role, in which unit.

A controller needs *roles* (pose ``x, y, theta``; velocities ``v, omega``; inputs
such as ``v, omega`` or ``tau_R, tau_L``), not an FMU's variable names. A small TOML
file maps roles to names so that an FMU exported by another tool, with other names
and units, can be used unchanged::

    # fmus/MyRobot.toml
    plant = "kinematic"            # kinematic | rigid_body | motor_driven
    [inputs]
    v = "cmd.v"                    # role = FMU variable name
    omega = { name = "cmd.w", unit = "deg/s" }
    [outputs]
    x = "chassis.x"
    y = "chassis.y"
    theta = { name = "chassis.phi", unit = "deg" }

All values exchanged with controllers are SI (m, rad, s, N·m, V, A); a role whose
FMU variable is in another unit is converted by the factor in :data:`UNIT_SCALE` (the units
table of :mod:`orchestrate.units`).
Without an interface file the roles are the project's own variable names. Before a run the
adapter checks the file against the FMU (:func:`check_interface`): causalities, units convertible
to the roles' SI units, and a unit left out taken from the FMU's declaration.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

from orchestrate.errors import WmrCosimError
from orchestrate.plant.variables import VariableNameError, VariableNames, element_names
from orchestrate.textfile import read_text_file
from orchestrate.units import ROLE_UNIT, UNIT_SCALE, UNITS, to_si_factor

__all__ = [
    "InterfaceError",
    "PARAMETER_NAMES",
    "duplicate_roles",
    "RoleMap",
    "PlantInterface",
    "PLANT_KINDS",
    "OPTIONAL_OUTPUTS",
    "FRICTION_OUTPUTS",
    "ROLE_UNIT",
    "UNIT_SCALE",
    "load_interface",
    "default_interface",
    "check_interface",
    "fmu_unit",
]


class InterfaceError(WmrCosimError, ValueError):
    """A plant interface description is malformed or does not match the FMU."""


#: Roles each plant kind provides. ``inputs`` are written, ``outputs`` read.
PLANT_KINDS: dict[str, dict[str, tuple[str, ...]]] = {
    "kinematic": {"inputs": ("v", "omega"), "outputs": ("x", "y", "theta")},
    "rigid_body": {"inputs": ("tau_R", "tau_L"), "outputs": ("x", "y", "theta", "v", "omega")},
    "motor_driven": {
        "inputs": ("V_R", "V_L"),
        "outputs": ("x", "y", "theta", "v", "omega", "i_R", "i_L"),
    },
}

#: Optional outputs recorded when the FMU has them: velocities, wheel speeds, currents, and the friction
#: plant's applied (amplifier-limited) voltages, friction torques and stuck flags (1 while stuck, else 0).
FRICTION_OUTPUTS: tuple[str, ...] = ("V_R_applied", "V_L_applied", "tau_f_R", "tau_f_L", "stuck_R", "stuck_L")
OPTIONAL_OUTPUTS: tuple[str, ...] = ("v", "omega", "w_R", "w_L", "i_R", "i_L") + FRICTION_OUTPUTS

# ROLE_UNIT (SI unit of each role) and UNIT_SCALE (value_SI = UNIT_SCALE[unit] * value_in_unit)
# are the one units table of orchestrate.units, re-exported here.


@dataclass(frozen=True)
class RoleMap:
    """One role mapped to an FMU variable: ``value_SI = scale * value_FMU``."""

    role: str
    name: str
    unit: str | None = None
    #: Factor to SI when ``unit`` is not in the units table but the FMU defines it (``<BaseUnit factor>``).
    factor: float | None = None

    @property
    def scale(self) -> float:
        if self.factor is not None:
            return self.factor
        if self.unit is None:
            return 1.0
        return to_si_factor(self.unit)


@dataclass(frozen=True)
class PlantInterface:
    """Which FMU variables play the controller-facing roles of one plant."""

    kind: str
    inputs: tuple[RoleMap, ...]
    outputs: tuple[RoleMap, ...]
    source: str = "default"
    parameters: Mapping[str, str] = field(default_factory=dict)

    @property
    def input_roles(self) -> tuple[str, ...]:
        return tuple(r.role for r in self.inputs)

    @property
    def output_roles(self) -> tuple[str, ...]:
        return tuple(r.role for r in self.outputs)


#: The names ``[parameters]`` may map to FMU variables: ``V_max``, the amplifier's voltage limit [V]
#: that the motors plot marks.
PARAMETER_NAMES = ("V_max",)


def duplicate_roles(maps) -> str | None:
    """The one-line problem when two roles map to one variable (by ``canonical`` name, so an alias is
    the same variable), else None. ``maps`` yields ``(role, canonical variable name)``."""
    seen: dict[str, str] = {}
    for role, name in maps:
        if name in seen:
            return (f"roles '{seen[name]}' and '{role}' both map to variable '{name}': each role needs a "
                    f"variable of its own")
        seen[name] = role
    return None


def _role_map(role: str, value: object, where: str) -> RoleMap:
    if isinstance(value, str):
        return RoleMap(role, value)
    if isinstance(value, dict) and isinstance(value.get("name"), str):
        extra = sorted(set(value) - {"name", "unit"})
        if extra:
            raise InterfaceError(f"{where}: role '{role}' has unknown key(s) {', '.join(extra)} (known: name, unit)")
        unit = value.get("unit")
        if unit is not None and unit not in UNITS:
            raise InterfaceError(
                f"{where}: role '{role}' has unknown unit '{unit}' (known: {', '.join(sorted(u for u in UNITS if u))})"
            )
        return RoleMap(role, value["name"], unit)
    raise InterfaceError(f"{where}: role '{role}' must be a variable name or {{ name = ..., unit = ... }}")


def interface_from_dict(data: Mapping[str, object], where: str = "interface") -> PlantInterface:
    """Build a :class:`PlantInterface` from the parsed TOML table ``data``."""
    kind = data.get("plant")
    if kind not in PLANT_KINDS:
        raise InterfaceError(f"{where}: 'plant' must be one of {', '.join(PLANT_KINDS)}, got {kind!r}")
    unknown = set(data) - {"plant", "inputs", "outputs", "parameters"}
    if unknown:
        raise InterfaceError(f"{where}: unknown key(s) {', '.join(sorted(unknown))}")
    roles = PLANT_KINDS[kind]
    tables: dict[str, tuple[RoleMap, ...]] = {}
    for section in ("inputs", "outputs"):
        table = data.get(section, {})
        if not isinstance(table, dict):
            raise InterfaceError(f"{where}: [{section}] must be a table")
        allowed = set(roles[section]) | (set(OPTIONAL_OUTPUTS) if section == "outputs" else set())
        extra = set(table) - allowed
        if extra:
            raise InterfaceError(f"{where}: [{section}] has unknown role(s) {', '.join(sorted(extra))} for a {kind} plant")
        maps = [_role_map(role, table[role], where) if role in table else RoleMap(role, role) for role in roles[section]]
        if section == "outputs":
            maps += [_role_map(role, table[role], where) for role in OPTIONAL_OUTPUTS if role in table and role not in roles[section]]
        tables[section] = tuple(maps)
    params = data.get("parameters", {})
    if not isinstance(params, dict) or not all(isinstance(v, str) for v in params.values()):
        raise InterfaceError(f"{where}: [parameters] must map names to FMU variable names")
    extra = sorted(set(params) - set(PARAMETER_NAMES))
    if extra:
        raise InterfaceError(f"{where}: [parameters] has unknown name(s) {', '.join(extra)} "
                             f"(known: {', '.join(PARAMETER_NAMES)})")
    return PlantInterface(kind, tables["inputs"], tables["outputs"], where, dict(params))


def load_interface(path: str | Path) -> PlantInterface:
    """Read an interface TOML file (see the module docstring for the format)."""
    path = Path(path)
    text = read_text_file(path, "interface", InterfaceError)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InterfaceError(f"{path}: malformed TOML: {exc}") from None
    return interface_from_dict(data, str(path))


def default_interface(variable_names: set[str], input_names: set[str] | None = None) -> PlantInterface:
    """Guess the plant kind from the project's own variable names.

    The kind is the one whose input roles all exist as variables -- as input variables when
    ``input_names`` (the FMU's ``causality="input"`` variables) is given, even if empty: a
    closed-loop FMU without inputs is no plant; optional outputs (velocities, wheel speeds,
    currents, the friction plant's applied voltages, friction torques and stuck flags) are added when
    present and not inputs.
    """
    for kind, roles in PLANT_KINDS.items():
        inputs_ok = set(roles["inputs"]) <= (variable_names if input_names is None else input_names)
        if inputs_ok and set(roles["outputs"]) <= variable_names:
            outputs = [RoleMap(r, r) for r in roles["outputs"]]
            outputs += [RoleMap(r, r) for r in OPTIONAL_OUTPUTS if r in variable_names and r not in input_names and r not in roles["outputs"]]
            return PlantInterface(kind, tuple(RoleMap(r, r) for r in roles["inputs"]), tuple(outputs))
    if input_names is not None and not input_names:
        # the hint only for what looks like the project's closed loop (a pose among its variables)
        hint = (" (a closed-loop model? `--engine compiled` runs the project's KinematicClosedLoop)"
                if {"x", "y", "theta"} <= variable_names else "")
        raise InterfaceError(f"the FMU has no input variables, so no controller can drive it{hint}; "
                             f"`wmr-cosim simulate` runs it open loop")
    wanted = "; ".join(f"{k}: {', '.join(r['inputs'] + r['outputs'])}" for k, r in PLANT_KINDS.items())
    raise InterfaceError(
        f"FMU variables match no plant kind (need one of: {wanted}); write an interface file (see fmus/README.md)"
    )


#: SI base-unit exponents (FMI ``<BaseUnit>`` attributes) of the roles' SI units.
_SI_DIMENSION: dict[str, dict[str, int]] = {
    "m": {"m": 1}, "rad": {"rad": 1}, "m/s": {"m": 1, "s": -1}, "rad/s": {"rad": 1, "s": -1},
    "N.m": {"kg": 1, "m": 2, "s": -2}, "V": {"kg": 1, "m": 2, "s": -3, "A": -1}, "A": {"A": 1},
}
_BASE = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


def fmu_unit(var) -> str | None:
    """The unit an FMU declares for a variable (its own, else its declared type's), None if none."""
    unit = getattr(var, "unit", None)
    if unit is None and getattr(var, "declaredType", None) is not None:
        unit = getattr(var.declaredType, "unit", None)
    return unit or None


def unit_to_si(unit: str, model_description=None) -> tuple[str, float] | None:
    """``(SI unit, factor)`` of ``unit`` from the units table, else from the FMU's ``<UnitDefinitions>``
    (a ``<BaseUnit>`` with the dimension of one of the roles' SI units and no offset); None if unknown."""
    if unit in UNITS:
        return UNITS[unit]
    for u in getattr(model_description, "unitDefinitions", None) or ():
        base = getattr(u, "baseUnit", None)
        if u.name != unit or base is None or base.offset:
            continue
        dims = {k: getattr(base, k) for k in _BASE if getattr(base, k)}
        for si, want in _SI_DIMENSION.items():
            if dims == want:
                return si, float(base.factor)
    return None


def _role_problem(role: str, section: str, name: str, var, state_names: set[str]) -> str | None:
    """Why ``var`` cannot play ``role`` by causality, or None."""
    what = "a state" if name in state_names else f"{'an' if var.causality[0] in 'aeiou' else 'a'} {var.causality}"
    if section == "inputs" and var.causality != "input":
        return f"it is {what} variable, not an input (commands are written to inputs)"
    if section == "outputs" and var.causality != "output" and name not in state_names:
        return f"it is {what} variable, neither an output nor a state"
    return None


def check_interface(interface: PlantInterface, model_description, kind: str = "ME") -> PlantInterface:
    """Check ``interface`` against the FMU's ``model_description`` (fmpy) and fill in units.

    Every role must map to a variable of the right causality (input roles to ``causality="input"``,
    output roles to outputs or continuous states), and its unit must convert to the role's SI unit
    (:data:`ROLE_UNIT`). A unit left out of the file is taken from the FMU's declaration; a unit in
    the file that disagrees with the FMU's declaration is an error.

    Returns the interface with every unit filled in; raises :class:`InterfaceError` with one line
    naming the role, the variable and the problem.
    """
    variables = VariableNames(model_description)      # names, FMI 3 alias names, array elements name[i,j]
    state_names = {n for d in model_description.derivatives if getattr(d.variable, "derivative", None) is not None
                   for n in element_names(d.variable.derivative)}
    where = interface.source
    checked: dict[str, list[RoleMap]] = {"inputs": [], "outputs": []}
    for name, target in interface.parameters.items():
        try:
            found = variables.get(target)
        except VariableNameError as exc:
            raise InterfaceError(f"{where}: [parameters] {name}: {exc}") from None
        if found is None:
            raise InterfaceError(f"{where}: [parameters] {name} = '{target}': the FMU lacks variable '{target}'")
    for section, maps in (("inputs", interface.inputs), ("outputs", interface.outputs)):
        for m in maps:
            try:
                var = variables.get(m.name)
            except VariableNameError as exc:
                raise InterfaceError(f"{where}: {section[:-1]} role '{m.role}': {exc}") from None
            if var is None:
                raise InterfaceError(f"{where}: the FMU lacks variable '{m.name}' needed for {section[:-1]} role '{m.role}'")
            label = f"{where}: {section[:-1]} role '{m.role}' -> variable '{m.name}'"
            if problem := _role_problem(m.role, section, variables.canonical(m.name), var, state_names):
                raise InterfaceError(f"{label}: {problem}")
            declared = fmu_unit(var)
            unit = m.unit if m.unit is not None else declared
            factor = None
            if unit is not None:
                conv = unit_to_si(unit, model_description)
                if conv is None:
                    raise InterfaceError(f"{label}: unit '{unit}' is not convertible (known: "
                                         f"{', '.join(u for u in UNITS if u)}); give the unit in the interface file")
                if m.unit is not None and declared is not None and declared != m.unit:
                    dconv = unit_to_si(declared, model_description)
                    if dconv is None or dconv != conv:
                        raise InterfaceError(f"{label}: the file says unit '{m.unit}' but the FMU declares '{declared}'")
                want = ROLE_UNIT.get(m.role)
                if want is not None and conv[0] != want:
                    raise InterfaceError(f"{label}: unit '{unit}' does not convert to {want}, the unit of '{m.role}'")
                if unit not in UNITS:
                    factor = conv[1]
            if factor is not None and not (math.isfinite(factor) and factor > 0):
                raise InterfaceError(f"{label}: the FMU's unit '{unit}' has <BaseUnit factor=\"{factor:g}\">, "
                                     f"which converts to no value (a factor must be finite and > 0)")
            checked[section].append(RoleMap(m.role, m.name, unit, factor))
    if problem := duplicate_roles((m.role, variables.canonical(m.name))
                                  for m in checked["inputs"] + checked["outputs"]):
        raise InterfaceError(f"{where}: {problem}")
    return PlantInterface(interface.kind, tuple(checked["inputs"]), tuple(checked["outputs"]), interface.source,
                          interface.parameters)
