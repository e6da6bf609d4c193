"""The ``<UnitDefinitions>`` of an FMU: a Modelica unit string -> its SI base-unit exponents.

:func:`unit_definition` writes the ``<Unit>`` element (with its ``<BaseUnit>`` when the unit string
is understood) that FMI 2.0 and 3.0 alike carry; :mod:`.fmu_writer` and the wrappers use it.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET

__all__ = ["unit_definition"]

_BASE = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


def _exps(**e: int) -> dict[str, int]:
    return {k: v for k, v in e.items() if v}


# symbol -> (exponents of the SI base units, factor, offset)
_UNITS: dict[str, tuple[dict[str, int], float, float]] = {
    "1": ({}, 1.0, 0.0),
    "kg": (_exps(kg=1), 1.0, 0.0),
    "g": (_exps(kg=1), 1e-3, 0.0),
    "m": (_exps(m=1), 1.0, 0.0),
    "s": (_exps(s=1), 1.0, 0.0),
    "min": (_exps(s=1), 60.0, 0.0),
    "h": (_exps(s=1), 3600.0, 0.0),
    "A": (_exps(A=1), 1.0, 0.0),
    "K": (_exps(K=1), 1.0, 0.0),
    "degC": (_exps(K=1), 1.0, 273.15),
    "mol": (_exps(mol=1), 1.0, 0.0),
    "cd": (_exps(cd=1), 1.0, 0.0),
    "rad": (_exps(rad=1), 1.0, 0.0),
    "deg": (_exps(rad=1), math.pi / 180.0, 0.0),
    "rev": (_exps(rad=1), 2.0 * math.pi, 0.0),
    "Hz": (_exps(s=-1), 1.0, 0.0),
    "N": (_exps(kg=1, m=1, s=-2), 1.0, 0.0),
    "J": (_exps(kg=1, m=2, s=-2), 1.0, 0.0),
    "W": (_exps(kg=1, m=2, s=-3), 1.0, 0.0),
    "Pa": (_exps(kg=1, m=-1, s=-2), 1.0, 0.0),
    "C": (_exps(A=1, s=1), 1.0, 0.0),
    "V": (_exps(kg=1, m=2, s=-3, A=-1), 1.0, 0.0),
    "Ohm": (_exps(kg=1, m=2, s=-3, A=-2), 1.0, 0.0),
    "S": (_exps(kg=-1, m=-2, s=3, A=2), 1.0, 0.0),
    "F": (_exps(kg=-1, m=-2, s=4, A=2), 1.0, 0.0),
    "H": (_exps(kg=1, m=2, s=-2, A=-2), 1.0, 0.0),
    "Wb": (_exps(kg=1, m=2, s=-2, A=-1), 1.0, 0.0),
    "T": (_exps(kg=1, s=-2, A=-1), 1.0, 0.0),
}
_PREFIXES = {"G": 1e9, "M": 1e6, "k": 1e3, "c": 1e-2, "m": 1e-3, "u": 1e-6, "n": 1e-9}
_OPERAND = re.compile(r"^([A-Za-z]+)([+-]?\d+)?$")


def _parse_operand(text: str) -> tuple[dict[str, int], float, float] | None:
    if text == "1":
        return _UNITS["1"]
    match = _OPERAND.match(text)
    if not match:
        return None
    symbol, exponent = match.group(1), int(match.group(2) or 1)
    if symbol in _UNITS:
        exps, factor, offset = _UNITS[symbol]
    elif symbol[0] in _PREFIXES and symbol[1:] in _UNITS:
        exps, factor, offset = _UNITS[symbol[1:]]
        factor *= _PREFIXES[symbol[0]]
    else:
        return None
    if offset and exponent != 1:
        return None
    return {k: v * exponent for k, v in exps.items()}, factor**exponent, offset


def _parse_unit(unit: str) -> tuple[dict[str, int], float, float] | None:
    """Modelica unit string (``"m/s2"``, ``"kg.m2"``, ``"N.m/rad"``) -> base-unit exponents, factor, offset."""
    numerator, _, denominator = unit.replace(" ", "").partition("/")
    denominator = denominator.strip("()")
    total: dict[str, int] = {}
    factor, offset, n_operands = 1.0, 0.0, 0
    for sign, part in ((1, numerator), (-1, denominator)):
        if not part:
            continue
        for operand in part.split("."):
            parsed = _parse_operand(operand)
            if parsed is None:
                return None
            exps, f, off = parsed
            n_operands += 1
            offset = off
            for k, v in exps.items():
                total[k] = total.get(k, 0) + sign * v
            factor = factor * f if sign > 0 else factor / f
    if offset and n_operands != 1:
        return None
    return {k: v for k, v in total.items() if v}, factor, offset


def unit_definition(unit: str, tag: str = "Unit") -> ET.Element:
    """``<Unit name=...>`` with a ``<BaseUnit>`` when the unit string is understood (FMI 2 and 3 alike)."""
    element = ET.Element(tag, {"name": unit})
    parsed = _parse_unit(unit)
    if parsed is not None:
        exps, factor, offset = parsed
        attrs = {k: str(exps[k]) for k in _BASE if k in exps}
        if factor != 1.0:
            attrs["factor"] = repr(factor)
        if offset:
            attrs["offset"] = repr(offset)
        ET.SubElement(element, "BaseUnit", attrs)
    return element
