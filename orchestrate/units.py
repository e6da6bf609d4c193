"""The units the project converts, in one table: unit symbol -> (SI unit, factor to SI).

    value_SI = UNITS[unit][1] * value_in_unit           # UNITS["deg/s"] == ("rad/s", pi/180)

Used by the plant interface (a role mapped to an FMU variable in another unit is scaled by
the factor, :mod:`orchestrate.plant.interface`) and by the FMU inspection (a variable can serve
a role only if its unit converts to the role's SI unit, :mod:`orchestrate.plant.inspect_fmu`).
Core layer: imports nothing from ``orchestrate``.

The compiler's unit parser (``orchestrate.compiler.fmi_units``) is a different thing: it turns
any Modelica unit string into SI base-unit exponents for the ``<UnitDefinitions>`` of an FMU;
a test checks that it gives the factors of this table for the symbols both know.
"""

from __future__ import annotations

import math

__all__ = ["UNITS", "ROLE_UNIT", "UNIT_SCALE", "si_unit", "to_si_factor"]

_DEG = math.pi / 180.0
_RPM = 2.0 * math.pi / 60.0

#: Unit symbol -> (SI unit it converts to, factor): ``value_SI = factor * value_in_unit``.
#: ``""`` is "no unit given" (SI, factor 1, no dimension check).
UNITS: dict[str, tuple[str, float]] = {
    "m": ("m", 1.0), "mm": ("m", 1e-3), "cm": ("m", 1e-2),
    "rad": ("rad", 1.0), "deg": ("rad", _DEG),
    "m/s": ("m/s", 1.0), "mm/s": ("m/s", 1e-3), "cm/s": ("m/s", 1e-2),
    "rad/s": ("rad/s", 1.0), "deg/s": ("rad/s", _DEG), "rpm": ("rad/s", _RPM),
    "N.m": ("N.m", 1.0), "Nm": ("N.m", 1.0), "N·m": ("N.m", 1.0), "mN.m": ("N.m", 1e-3),
    "V": ("V", 1.0), "mV": ("V", 1e-3), "A": ("A", 1.0), "mA": ("A", 1e-3),
    "": ("", 1.0),
}

#: SI unit of each controller-facing role of a plant (pose, velocities, wheel torques, voltages, currents)
#: and of the recorded-only outputs of the friction plant (applied voltages, friction torques, stuck
#: flags); a flag is dimensionless: ``""``, the table's "no unit" (factor 1, no dimension check).
ROLE_UNIT: dict[str, str] = {
    "x": "m", "y": "m", "theta": "rad", "v": "m/s", "omega": "rad/s",
    "tau_R": "N.m", "tau_L": "N.m", "V_R": "V", "V_L": "V", "i_R": "A", "i_L": "A",
    "w_R": "rad/s", "w_L": "rad/s",
    "V_R_applied": "V", "V_L_applied": "V", "tau_f_R": "N.m", "tau_f_L": "N.m", "stuck_R": "", "stuck_L": "",
}

#: ``value_SI = UNIT_SCALE[unit] * value_in_unit`` (the factors of :data:`UNITS`).
UNIT_SCALE: dict[str, float] = {unit: factor for unit, (_, factor) in UNITS.items()}


def si_unit(unit: str) -> str | None:
    """The SI unit ``unit`` converts to, or ``None`` if the table does not know ``unit``.

    Parameters
    ----------
    unit : a unit symbol, e.g. ``"deg/s"``.

    Returns
    -------
    The SI unit (``"rad/s"``), ``""`` for ``""``, ``None`` for an unknown symbol.
    """
    entry = UNITS.get(unit)
    return None if entry is None else entry[0]


def to_si_factor(unit: str) -> float:
    """Factor from ``unit`` to its SI unit (``value_SI = factor * value``); ``KeyError`` if unknown.

    Parameters
    ----------
    unit : a unit symbol of :data:`UNITS`.

    Returns
    -------
    The factor, e.g. ``pi/180`` for ``"deg"``.
    """
    return UNITS[unit][1]
