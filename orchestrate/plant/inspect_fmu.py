"""Inspect a plant FMU: its variables, which plant kinds it can serve, and how to map it.

    report = inspect_fmu("fmus/OtherRobot.fmu")            # or interface="OtherRobot.toml"
    print(format_report(report))                            # variables, kinds, suggested TOML

    wmr-cosim inspect FMU [--interface TOML] [--json]

For each plant kind of :data:`orchestrate.plant.interface.PLANT_KINDS` the report says whether
every role (inputs written, outputs read) is an FMU variable under the given interface
(default: ``<fmu stem>.toml`` beside the FMU if it exists, else role = variable name,
as :class:`orchestrate.plant.adapter.Plant` does). For a role without a variable it suggests
candidates by name: case-insensitive, on the last path component (``chassis.x`` ->
``x``), through synonyms (``phi``/``psi``/``yaw``/``heading`` for ``theta``,
``w``/``yawrate`` for ``omega``, ``vel``/``speed`` for ``v``, ``torqueRight``/``tauR``/
``tau[1]`` for ``tau_R``, ...), ignoring command/reference affixes (``v_cmd``) and
preferring a variable of the right causality (inputs for input roles) and a unit of
the right dimension. It then proposes an interface TOML snippet (format: see
:mod:`orchestrate.plant.interface`) for the best-covered kind, to check and paste.

FMI 3 aliases are listed (and matched) under their own names, marked with the variable they name;
an FMI 3 array is one row of the table, its elements ``name[i,j]`` (1-based, row-major) the
candidates and the names an interface file maps (:mod:`orchestrate.plant.variables`).
"""

from __future__ import annotations

import re
import zipfile
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Sequence

import tomli_w

from orchestrate.errors import WmrCosimError, first_line
from orchestrate.plant.interface import (duplicate_roles, load_interface, OPTIONAL_OUTPUTS, PLANT_KINDS, PlantInterface,
                                         ROLE_UNIT, unit_to_si)
from orchestrate.plant.safety import check_fmu_archive, check_no_dtd, FMUSafetyError
from orchestrate.plant.variables import indexed_names, shape
from orchestrate.units import UNITS

__all__ = [
    "VariableInfo",
    "Suggestion",
    "KindMatch",
    "InspectReport",
    "InspectError",
    "inspect_fmu",
    "suggest_roles",
    "format_report",
    "ROLE_SYNONYMS",
    "MIN_SCORE",
]


class InspectError(WmrCosimError, ValueError):
    """The file cannot be inspected (missing, not an FMU, unreadable modelDescription.xml)."""


#: Other tools' names for each role, compared case-insensitively with ``_`` removed.
#: Indexed names (``tau[1]``) match the indexed last path component.
ROLE_SYNONYMS: dict[str, tuple[str, ...]] = {
    "x": ("x", "xc", "x_c", "pos_x", "position_x", "px", "xpos", "x_pos", "r_0[1]", "r[1]", "pos[1]", "position[1]", "q[1]"),
    "y": ("y", "yc", "y_c", "pos_y", "position_y", "py", "ypos", "y_pos", "r_0[2]", "r[2]", "pos[2]", "position[2]", "q[2]"),
    "theta": ("theta", "phi", "psi", "yaw", "heading", "th", "angle", "orientation", "theta_c", "q[3]"),
    "v": ("v", "vel", "velocity", "speed", "v_l", "vx", "v_x", "v_lin", "linear_velocity", "forward_velocity", "u_v"),
    "omega": ("omega", "w", "yawrate", "yaw_rate", "wz", "w_z", "omega_z", "angular_velocity", "thetadot",
              "theta_dot", "phidot", "psidot", "r"),
    "tau_R": ("tau_r", "tauright", "tau_right", "torque_r", "torqueright", "torque_right", "t_r", "m_r",
              "tau[1]", "torque[1]", "tau_wheel[1]"),
    "tau_L": ("tau_l", "tauleft", "tau_left", "torque_l", "torqueleft", "torque_left", "t_l", "m_l",
              "tau[2]", "torque[2]", "tau_wheel[2]"),
    "V_R": ("v_r", "voltage_r", "voltageright", "voltage_right", "u_r", "ua_r", "va_r", "v_a_r", "vright",
            "v_right", "voltage[1]", "v_a[1]"),
    "V_L": ("v_l", "voltage_l", "voltageleft", "voltage_left", "u_l", "ua_l", "va_l", "v_a_l", "vleft",
            "v_left", "voltage[2]", "v_a[2]"),
    "i_R": ("i_r", "current_r", "currentright", "current_right", "ia_r", "i_a_r", "iright", "i_right", "i[1]",
            "current[1]"),
    "i_L": ("i_l", "current_l", "currentleft", "current_left", "ia_l", "i_a_l", "ileft", "i_left", "i[2]",
            "current[2]"),
    "w_R": ("w_r", "omega_r", "omegaright", "omega_right", "wheelspeed_r", "w_right", "phidot_r", "w_wheel[1]",
            "omega_wheel[1]", "w[1]", "omega[1]"),
    "w_L": ("w_l", "omega_l", "omegaleft", "omega_left", "wheelspeed_l", "w_left", "phidot_l", "w_wheel[2]",
            "omega_wheel[2]", "w[2]", "omega[2]"),
    "V_R_applied": ("v_r_applied", "v_applied_r", "v_applied_right", "voltage_applied_r", "applied_voltage_r",
                    "v_r_sat", "v_sat_r", "v_r_limited", "v_applied[1]"),
    "V_L_applied": ("v_l_applied", "v_applied_l", "v_applied_left", "voltage_applied_l", "applied_voltage_l",
                    "v_l_sat", "v_sat_l", "v_l_limited", "v_applied[2]"),
    "tau_f_R": ("tau_f_r", "tau_fric_r", "tau_friction_r", "friction_torque_r", "frictiontorque_right",
                "tau_f[1]", "tau_fric[1]"),
    "tau_f_L": ("tau_f_l", "tau_fric_l", "tau_friction_l", "friction_torque_l", "frictiontorque_left",
                "tau_f[2]", "tau_fric[2]"),
    "stuck_R": ("stuck_r", "stuck_right", "sticking_r", "locked_r", "stuck[1]", "locked[1]"),
    "stuck_L": ("stuck_l", "stuck_left", "sticking_l", "locked_l", "stuck[2]", "locked[2]"),
}

#: Candidates scoring below this are not suggested.
MIN_SCORE = 40

#: Command/reference affixes stripped before a second, weaker synonym match.
_AFFIXES = re.compile(r"^(cmd_|ref_|set_|des_|in_|out_)|(_cmd|cmd|_ref|_set|_sp|_des|_in|_out|_meas|_act)$")

#: Unit suffixes of variable names (``x_mm``, ``heading_deg``, ``v_mps``) removed before a name match.
_UNIT_SUFFIX = re.compile(r"(?i)[_.]?(mm|cm|m|deg|degrees|rad|mps|m_s|mm_s|degps|deg_s|rad_s|rpm|nm|v|a)$")

#: SI unit each unit of :data:`orchestrate.units.UNITS` converts to (the dimension check).
_SI_OF: dict[str, str] = {unit: si for unit, (si, _) in UNITS.items() if unit}


@dataclass(frozen=True)
class VariableInfo:
    """One scalar (or array) variable of the FMU as modelDescription.xml declares it."""

    name: str
    causality: str
    variability: str
    type: str
    unit: str | None
    description: str
    start: str | None
    display_unit: str | None = None
    #: SI unit the declared unit converts to (units table or the FMU's <BaseUnit>), None if unknown.
    si_unit: str | None = None
    #: The variable an FMI 3 ``<Alias>`` names (None: no alias).
    alias_of: str | None = None
    #: The shape of an FMI 3 array (None: a scalar).
    dimensions: tuple[int, ...] | None = None


@dataclass(frozen=True)
class Suggestion:
    """A candidate FMU variable for a role; ``unit`` is what the TOML should say (None: SI)."""

    name: str
    score: int
    reason: str
    unit: str | None = None


@dataclass
class KindMatch:
    """How one plant kind's roles map onto the FMU."""

    kind: str
    mapping: dict[str, str | None]  # role -> FMU variable (None: not found)
    problems: list[str] = field(default_factory=list)
    suggestions: dict[str, tuple[Suggestion, ...]] = field(default_factory=dict)

    @property
    def missing(self) -> tuple[str, ...]:
        return tuple(r for r, n in self.mapping.items() if n is None)

    @property
    def satisfied(self) -> bool:
        return not self.missing and not self.problems


@dataclass
class InspectReport:
    """Everything :func:`format_report` prints (also :meth:`to_dict` for ``--json``)."""

    path: str
    fmi_version: str
    model_name: str
    interfaces: dict[str, str]  # "ME"/"CS" -> modelIdentifier
    variables: tuple[VariableInfo, ...]
    interface_source: str
    kinds: dict[str, KindMatch]
    best_kind: str
    toml: str
    warnings: list[str] = field(default_factory=list)

    @property
    def satisfied_kinds(self) -> tuple[str, ...]:
        return tuple(k for k, m in self.kinds.items() if m.satisfied)

    def to_dict(self) -> dict:
        return {
            "path": self.path, "fmi_version": self.fmi_version, "model_name": self.model_name,
            "interfaces": self.interfaces, "interface_source": self.interface_source,
            "variables": [asdict(v) for v in self.variables],
            "kinds": {k: {"satisfied": m.satisfied, "mapping": m.mapping, "missing": list(m.missing),
                          "problems": m.problems,
                          "suggestions": {r: [asdict(s) for s in ss] for r, ss in m.suggestions.items()}}
                      for k, m in self.kinds.items()},
            "satisfied_kinds": list(self.satisfied_kinds), "best_kind": self.best_kind,
            "suggested_interface_toml": self.toml, "warnings": self.warnings,
        }


# -- reading ---------------------------------------------------------------------------------

def _variables(md) -> tuple[VariableInfo, ...]:
    out = []
    for v in md.modelVariables:
        unit = v.unit or (v.declaredType.unit if v.declaredType is not None and getattr(v.declaredType, "unit", None) else None)
        display = v.displayUnit or (getattr(v.declaredType, "displayUnit", None) if v.declaredType is not None else None)
        conv = unit_to_si(unit, md) if unit else None
        alias = getattr(v, "alias", None)
        out.append(VariableInfo(v.name, v.causality or "local", v.variability or "continuous", v.type, unit,
                                v.description or "", None if v.start is None else str(v.start), display,
                                conv[0] if conv else None, alias.name if alias is not None else None,
                                shape(v) or None))
    return tuple(out)


def _scalars(variables: Sequence[VariableInfo]) -> tuple[VariableInfo, ...]:
    """``variables`` with every array replaced by its elements ``name[i,j]`` (row-major, each with its
    start value): the names roles map to."""
    out = []
    for v in variables:
        if not v.dimensions:
            out.append(v)
            continue
        names = indexed_names(v.name, v.dimensions)
        starts = (v.start or "").split()
        if len(starts) == 1:
            starts *= len(names)
        for k, name in enumerate(names):
            out.append(replace(v, name=name, start=starts[k] if len(starts) == len(names) else None, dimensions=None))
    return tuple(out)


def _read(path: Path):
    from fmpy import read_model_description


    warnings: list[str] = []
    if not path.is_file():
        raise InspectError(f"file not found: {path}")
    if path.suffix.lower() == ".xml":
        check_no_dtd(path.read_bytes(), path, path.name)
    else:
        if not zipfile.is_zipfile(path):
            raise InspectError(f"not an FMU (not a zip archive): {path}")
        check_fmu_archive(path, require_binary=False)
        try:
            check_fmu_archive(path)
        except FMUSafetyError as exc:
            warnings.append(str(exc).split(": ", 1)[-1] + " — it cannot run on this machine")
    try:
        md = read_model_description(str(path), validate=False)
    except Exception as exc:  # fmpy raises bare Exceptions for broken model descriptions
        msg = first_line(exc)
        raise InspectError(f"{path}: unreadable modelDescription.xml: {msg}") from None
    return md, warnings


# -- matching ----------------------------------------------------------------------------------

def _last_component(name: str) -> str:
    """``a.b[1].c[2]`` -> ``c[2]``; dots inside brackets or quotes do not split."""
    depth, quote, cut = 0, False, 0
    for i, ch in enumerate(name):
        if ch == "'":
            quote = not quote
        elif not quote and ch == "[":
            depth += 1
        elif not quote and ch == "]":
            depth -= 1
        elif not quote and depth == 0 and ch == ".":
            cut = i + 1
    return name[cut:].strip("'")


def _norm(text: str) -> str:
    """Lower case, no ``_``, no blanks inside indices: ``Tau_R`` -> ``taur``, ``u[ 1 ]`` -> ``u[1]``."""
    return re.sub(r"\s+", "", text).lower().replace("_", "")


def _camel(text: str) -> str:
    """``torqueRight`` -> ``torque_right`` (then :func:`_norm` removes the ``_``)."""
    return re.sub(r"(?<=[a-z0-9])(?=[A-Z])", "_", text)


_SYN_NORM = {role: {_norm(s) for s in syns} | {_norm(role)} for role, syns in ROLE_SYNONYMS.items()}


def _unit_for(role: str, var: VariableInfo) -> tuple[int | None, str | None, str]:
    """(score bonus, TOML unit, note) for using ``var`` in ``role``; bonus None: wrong dimension."""
    si = ROLE_UNIT.get(role)
    unit = var.unit
    if not unit or unit == si:
        return (5 if unit else 0), None, ""
    if unit in _SI_OF:
        if _SI_OF[unit] == si:
            return 3, unit, f"unit {unit} converted"
        return None, None, f"unit {unit} is not a {si} quantity"
    if var.si_unit is not None:      # defined by the FMU's <UnitDefinitions>: the run takes it from there
        if var.si_unit == si:
            return 3, None, f"unit {unit} (defined by the FMU) converted"
        return None, None, f"unit {unit} is not a {si} quantity"
    return -5, None, f"unit '{unit}' unknown to the interface (assumed {si})"


def _score_name(role: str, var: VariableInfo) -> tuple[int, str] | None:
    name = var.name
    last = _last_component(name)
    if name == role:
        return 100, "same name"
    if name.lower() == role.lower():
        return 92, "same name, other case"
    if last == role:
        return 90, f"last path component is '{role}'"
    n_last = _norm(_camel(last))
    if n_last == _norm(role):
        return 85, f"last path component '{last}' ~ '{role}'"
    if n_last in _SYN_NORM[role] or _norm(last) in _SYN_NORM[role]:
        return 75, f"'{last}' is a synonym of '{role}'"
    stripped = _AFFIXES.sub("", _camel(last).lower())
    if stripped and stripped != last.lower() and _norm(stripped) in _SYN_NORM[role]:
        return 65, f"'{last}' without its affix is a synonym of '{role}'"
    bare = _UNIT_SUFFIX.sub("", last)
    if bare and bare != last and (bare == role or _norm(_camel(bare)) in _SYN_NORM[role]):
        return 80, f"'{last}' without its unit suffix is '{bare}' ~ '{role}'"
    return None


def _dimension_hit(role: str, var: VariableInfo, same_dimension: int) -> tuple[int, str] | None:
    """A candidate by unit alone: ``var`` declares a unit of ``role``'s dimension; unambiguous when it
    is the only variable of that dimension on its side (inputs or outputs)."""
    si = ROLE_UNIT.get(role)
    if not var.unit or si is None or (_SI_OF.get(var.unit) or var.si_unit) != si:
        return None
    if same_dimension == 1:
        return 50, f"the only {'input' if var.causality == 'input' else 'output'} in a {si} unit ({var.unit})"
    return 42, f"ambiguous: one of {same_dimension} variables in {si} units ({var.unit})"


def _generic_index(role: str, kind: str, var: VariableInfo) -> tuple[int, str] | None:
    """``u[k]`` for the k-th input role, ``y[k]`` for the k-th output role of ``kind``."""
    roles = PLANT_KINDS[kind]
    m = re.fullmatch(r"([a-z]+)\[(\d+)\]", _last_component(var.name).lower().replace(" ", ""))
    if not m:
        return None
    base, k = m.group(1), int(m.group(2)) - 1
    if role in roles["inputs"] and base == "u" and roles["inputs"].index(role) == k:
        return 50, f"input vector element {k + 1} of a {kind} plant"
    if role in roles["outputs"] and base == "y" and roles["outputs"].index(role) == k:
        return 45, f"output vector element {k + 1} of a {kind} plant"
    return None


def _eligible(var: VariableInfo, direction: str) -> bool:
    if var.type not in ("Real", "Float64", "Float32"):
        return False
    if var.name.startswith("der("):
        return False
    if direction == "input":
        return var.causality == "input"
    return var.causality not in ("input", "parameter", "calculatedParameter", "structuralParameter") \
        and var.variability not in ("constant", "fixed", "tunable")


def suggest_roles(variables: Sequence[VariableInfo], kind: str, roles: Sequence[str] | None = None,
                  limit: int = 3) -> dict[str, tuple[Suggestion, ...]]:
    """Candidate variables for ``roles`` (default: all roles of ``kind``), best first."""
    spec = PLANT_KINDS[kind]
    wanted = list(roles) if roles is not None else list(spec["inputs"] + spec["outputs"])
    out: dict[str, tuple[Suggestion, ...]] = {}
    for role in wanted:
        direction = "input" if role in spec["inputs"] else "output"
        cands = []
        si = ROLE_UNIT.get(role)
        same = sum(1 for v in variables if _eligible(v, direction) and v.unit and v.alias_of is None
                   and (_SI_OF.get(v.unit) or v.si_unit) == si)      # an alias is no second candidate
        for var in variables:
            if not _eligible(var, direction):
                continue
            hit = _score_name(role, var) or _generic_index(role, kind, var) or _dimension_hit(role, var, same)
            if hit is None:
                continue
            score, reason = hit
            bonus, unit, note = _unit_for(role, var)
            if bonus is None:  # e.g. a 'theta' in metres: never a candidate
                continue
            if direction == "output" and var.causality == "output":
                bonus += 5
            if score + bonus >= MIN_SCORE:
                cands.append(Suggestion(var.name, score + bonus, reason + (f"; {note}" if note else ""), unit))
        cands.sort(key=lambda s: (-s.score, s.name))
        out[role] = tuple(cands[:limit])
    return out


def _mapping_problem(direction: str, role: str, var: VariableInfo, given_unit: str | None) -> str | None:
    """Why ``var`` cannot serve ``role`` as mapped (with ``given_unit`` from the interface), or None."""
    name = var.name
    if var.type not in ("Real", "Float64", "Float32"):
        return f"{direction} role '{role}' maps to '{name}' of type {var.type}, not a real"
    if direction == "input" and var.causality != "input":
        return f"input role '{role}' maps to '{name}' whose causality is {var.causality}, not input"
    if direction == "output" and not _eligible(var, "output"):
        return f"output role '{role}' maps to '{name}' ({var.causality}, {var.variability}), not a time-varying output"
    if _unit_for(role, var)[0] is None:
        return f"{direction} role '{role}' maps to '{name}' in {var.unit}, not a {ROLE_UNIT[role]} quantity"
    declared = var.unit if var.unit in _SI_OF else None
    # a unit left out of the interface is taken from the FMU's declaration (orchestrate.plant.interface)
    if given_unit and declared is not None and UNITS[given_unit] != UNITS[declared]:
        return (f"{direction} role '{role}': '{name}' is in {declared} but the interface says "
                f"{given_unit}; use unit = \"{declared}\" or leave the unit out")
    return None


def _match_kind(kind: str, variables: Sequence[VariableInfo], iface: PlantInterface | None) -> KindMatch:
    by_name = {v.name: v for v in variables}
    spec = PLANT_KINDS[kind]
    given = {}
    if iface is not None and iface.kind == kind:
        given = {m.role: m for m in iface.inputs + iface.outputs}
    mapping: dict[str, str | None] = {}
    problems: list[str] = []
    bad_roles: list[str] = []
    for direction, roles in (("input", spec["inputs"]), ("output", spec["outputs"])):
        for role in roles:
            rm = given.get(role)
            name = rm.name if rm is not None else role
            var = by_name.get(name)
            mapping[role] = name if var is not None else None
            if var is None:
                bad_roles.append(role)
                continue
            problem = _mapping_problem(direction, role, var, rm.unit if rm else None)
            if problem:
                problems.append(problem)
                bad_roles.append(role)
    mapped = [(m.role, m.name) for m in given.values()] if given else []
    if problem := duplicate_roles(mapped):          # the check the adapter makes before a run
        problems.append(problem)
    if given:
        problems += [f"[parameters] {p} = '{n}': the FMU lacks variable '{n}'"
                     for p, n in iface.parameters.items() if n not in by_name]
    return KindMatch(kind, mapping, problems, suggest_roles(variables, kind, bad_roles))


def _assign(kind: str, match: KindMatch, variables: Sequence[VariableInfo]) -> dict[str, Suggestion | None]:
    """One variable per role, greedily by score; roles mapped without a problem keep their variable."""
    spec = PLANT_KINDS[kind]
    by_name = {v.name: v for v in variables}
    chosen: dict[str, Suggestion | None] = {}
    used: set[str] = set()
    for role, name in match.mapping.items():
        if name is not None and role not in match.suggestions:
            _, unit, _ = _unit_for(role, by_name[name])
            chosen[role] = Suggestion(name, 100, "mapped", unit)
            used.add(name)
    # Required roles first, best (score, role) pairs first; then optional outputs if clearly named.
    pairs = sorted(((s.score, role, s) for role, ss in match.suggestions.items() for s in ss),
                   key=lambda p: (-p[0], p[1]))
    for _, role, s in pairs:
        if role not in chosen and s.name not in used:
            chosen[role] = s
            used.add(s.name)
    for role in match.suggestions:
        chosen.setdefault(role, None)
    for role in OPTIONAL_OUTPUTS:
        if role in spec["inputs"] + spec["outputs"]:
            continue
        pool = suggest_roles(variables, "motor_driven" if role in ("i_R", "i_L") else "rigid_body", [role])[role]
        best = next((s for s in pool if s.name not in used and s.score >= 75), None)
        if best is not None:
            chosen[role] = best
            used.add(best.name)
    return chosen


def _toml_string(text: str) -> str:
    """``text`` as a TOML string, escaped by :mod:`tomli_w` (quotes, backslashes, control characters)."""
    return tomli_w.dumps({"v": text}).removeprefix("v = ").rstrip("\n")


def _comment(text: str) -> str:
    """``text`` safe inside a TOML comment: control characters (a newline would end it) become ``?``."""
    return re.sub(r"[\x00-\x1f\x7f]", "?", text)


def _toml_value(s: Suggestion) -> str:
    name = _toml_string(s.name)
    return f"{{ name = {name}, unit = {_toml_string(s.unit)} }}" if s.unit else name


def _toml(kind: str, chosen: dict[str, Suggestion | None], fmu_name: str) -> str:
    spec = PLANT_KINDS[kind]
    lines = [f"# interface for {_comment(fmu_name)}: suggested by wmr-cosim inspect; check every line before use",
             tomli_w.dumps({"plant": kind}).rstrip("\n")]
    for section, roles in (("inputs", spec["inputs"]), ("outputs", spec["outputs"] + tuple(
            r for r in OPTIONAL_OUTPUTS if r not in spec["inputs"] + spec["outputs"]))):
        lines.append(f"[{section}]")
        for role in roles:
            if role not in chosen:
                continue
            s = chosen[role]
            if s is None:
                lines.append(f"# {role} = \"?\"   # no candidate found: name the FMU variable here")
            else:
                note = "" if s.reason == "mapped" else f"   # {_comment(s.reason)}"
                lines.append(f"{role} = {_toml_value(s)}{note}")
    return "\n".join(lines) + "\n"


def inspect_fmu(path: str | Path, interface: PlantInterface | str | Path | None = None) -> InspectReport:
    """Read ``path`` (an ``.fmu`` or a ``modelDescription.xml``) and match it against every plant kind.

    ``interface``: a :class:`PlantInterface`, a TOML path, or ``None`` for
    ``<stem>.toml`` beside the FMU if present, else role = variable name.
    Raises :class:`InspectError`, :class:`~orchestrate.plant.safety.FMUSafetyError` or
    :class:`~orchestrate.plant.interface.InterfaceError` with a one-line cause.
    """
    path = Path(path)
    md, warnings = _read(path)
    variables = _variables(md)
    scalars = _scalars(variables)
    if interface is None and path.with_suffix(".toml").is_file() and path.suffix.lower() != ".toml":
        interface = path.with_suffix(".toml")
    if isinstance(interface, PlantInterface):
        iface, source = interface, interface.source
    elif interface is None:
        iface, source = None, "default (role = variable name)"
    else:
        iface, source = load_interface(interface), str(interface)
    kinds = {k: _match_kind(k, scalars, iface) for k in PLANT_KINDS}

    def coverage(k: str) -> tuple:
        m = kinds[k]
        found = sum(1 for r in m.mapping if m.mapping[r] is not None and r not in m.suggestions) + \
            sum(1 for r, s in m.suggestions.items() if s)
        return (m.satisfied, iface is not None and iface.kind == k, found / len(m.mapping), len(m.mapping))

    best = max(PLANT_KINDS, key=coverage)
    chosen = _assign(best, kinds[best], scalars)
    interfaces = {}
    if md.modelExchange is not None:
        interfaces["ME"] = md.modelExchange.modelIdentifier
    if md.coSimulation is not None:
        interfaces["CS"] = md.coSimulation.modelIdentifier
    for v in scalars:
        if v.unit and v.unit not in UNITS and any(v.name == s.name for s in chosen.values() if s):
            warnings.append(f"variable '{v.name}' has unit '{v.unit}', which the interface cannot convert (taken as SI)")
    return InspectReport(str(path), md.fmiVersion, md.modelName, interfaces, variables, source, kinds, best,
                         _toml(best, chosen, path.name), warnings)


# -- output ----------------------------------------------------------------------------------

def _described(v: VariableInfo) -> str:
    """The table's description column: an alias's variable, an array's shape, then the description."""
    notes = ([f"alias of {v.alias_of}"] if v.alias_of else []) + \
        ([f"array {'x'.join(map(str, v.dimensions))}, elements {v.name}[{','.join('1' * len(v.dimensions))}] ..."]
         if v.dimensions else [])
    return "; ".join(notes + ([v.description[:50]] if v.description else []))


def format_report(report: InspectReport) -> str:
    """Human-readable text: header, variable table, per-kind verdicts with suggestions, TOML."""
    kinds = ", ".join(f"{k} ({ident})" for k, ident in report.interfaces.items()) or "none"
    out = [f"{report.path}: FMI {report.fmi_version}, model {report.model_name}, interfaces: {kinds}",
           f"interface: {report.interface_source}"]
    out += [f"warning: {w}" for w in report.warnings]
    rows = [("name", "causality", "variability", "unit", "start", "description")]
    rows += [(v.name, v.causality, v.variability, v.unit or "", v.start or "", _described(v)) for v in report.variables]
    widths = [min(max(len(r[i]) for r in rows), 32) for i in range(5)]
    out.append("")
    out.append(f"variables ({len(report.variables)}):")
    for r in rows:
        out.append("  " + "  ".join(c.ljust(w) for c, w in zip(r[:5], widths)) + "  " + r[5])
    out.append("")
    for k, m in report.kinds.items():
        verdict = "OK" if m.satisfied else "no"
        mapped = ", ".join(f"{r}={n}" if n != r else r for r, n in m.mapping.items() if n is not None and r not in m.suggestions)
        out.append(f"{k}: {verdict}" + (f" ({mapped})" if mapped else ""))
        for p in m.problems:
            out.append(f"  problem: {p}")
        for role, sugg in m.suggestions.items():
            if sugg:
                out.append(f"  {role}: " + "; ".join(f"{s.name} [{s.score}: {s.reason}]" for s in sugg))
            else:
                out.append(f"  {role}: no candidate")
    out.append("")
    if report.satisfied_kinds and report.kinds[report.best_kind].satisfied and not report.kinds[report.best_kind].suggestions:
        out.append(f"usable as a {report.best_kind} plant as is; the interface it uses:")
    else:
        out.append(f"suggested interface (save as {Path(report.path).with_suffix('.toml').name} beside the FMU or pass --interface):")
    out.append(report.toml.rstrip())
    return "\n".join(out) + "\n"
