"""Plant variables recorded beside the roles: ``wmr-cosim run --record NAME ...`` and ``[record] names``.

    iface = recording_interface(plant, ["wheelR.w"])   # the plant's interface plus one output
    plant.set_interface(iface)                          # result.csv gains a column "wheelR.w"

A recorded variable is one more output of the plant's interface, so the master records it like a
role (its column follows the roles', before the controller's signals) and no controller sees it (a
controller reads only the roles it measures, by name). Its value is in the FMU's own unit: a role's
unit conversion belongs to the role, and a recorded variable has none.
"""

from __future__ import annotations

import difflib
from dataclasses import replace
from typing import Iterable, Sequence

from orchestrate.plant.errors import PlantError
from orchestrate.plant.interface import PlantInterface, RoleMap

__all__ = ["RecordError", "recording_interface", "recordable_names"]


class RecordError(PlantError):
    """A name given to ``--record`` / ``[record] names`` that the plant cannot record."""


def recordable_names(plant) -> list[str]:
    """The plant's variable names (fmpy's model description; an array's elements by ``name[i,j]``)."""
    names = []
    for v in plant.model_description.modelVariables:
        names.append(v.name)
    return names


def _close(name: str, candidates: Iterable[str]) -> str:
    """`` (close: a, b, c)`` or ``""``: difflib's nearest names, case-insensitive, and names that contain ``name``."""
    pool = list(dict.fromkeys(candidates))
    lower = {c.lower(): c for c in pool}
    near = [lower[c] for c in difflib.get_close_matches(name.lower(), list(lower), n=5, cutoff=0.6)]
    near += [c for c in pool if name.lower() in c.lower() and c not in near]
    return f" (close: {', '.join(near[:5])})" if near else ""


def recording_interface(plant, names: Sequence[str], taken: Sequence[str] = ()) -> PlantInterface:
    """``plant``'s interface with the variables ``names`` appended to its outputs (one column each).

    Parameters
    ----------
    plant : an open :class:`~orchestrate.plant.adapter.Plant` (its model description and interface).
    names : FMU variable names (an FMI 3 alias or an array element ``name[i,j]`` too), in column order.
    taken : column names already used by the record besides the plant's roles (the controller's signals).

    Returns
    -------
    PlantInterface
        The interface to give the plant (``plant.set_interface(interface)``, before it is initialized).

    Raises
    ------
    RecordError
        One line naming the first name that cannot be recorded and why: not a variable of the FMU
        (with the close names), given twice, already a role, a column of the controller, not a number.
    """
    iface = plant.interface
    roles = {r.role for r in iface.outputs}
    mapped = {r.name: r.role for r in iface.outputs}
    seen: set[str] = set()
    extra = []
    for name in names:
        if not isinstance(name, str) or not name.strip():
            raise RecordError(f"record: a variable name must be a non-empty text, got {name!r}")
        if name in seen:
            raise RecordError(f"record: variable '{name}' is named twice")
        seen.add(name)
        if plant.find(name) is None:
            raise RecordError(f"record: {plant.path.name} has no variable '{name}'"
                              f"{_close(name, recordable_names(plant))}")
        if name in roles or name in mapped:
            role = name if name in roles else mapped[name]
            raise RecordError(f"record: '{name}' is already in result.csv as the role '{role}'")
        if name in taken:
            raise RecordError(f"record: '{name}' is already a column of result.csv (a controller signal)")
        extra.append(RoleMap(role=name, name=name))
    if not extra:
        return iface
    return replace(iface, outputs=tuple(iface.outputs) + tuple(extra), source=f"{iface.source} + record")
