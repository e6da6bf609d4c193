"""One units table (orchestrate.units): the plant interface and the FMU inspection read it, the compiler agrees."""

from __future__ import annotations

import math

import pytest

from orchestrate import units
from orchestrate.plant import inspect_fmu, interface


def test_interface_and_inspection_use_the_one_table():
    assert interface.UNIT_SCALE is units.UNIT_SCALE and interface.ROLE_UNIT is units.ROLE_UNIT
    assert inspect_fmu.UNITS is units.UNITS and inspect_fmu.ROLE_UNIT is units.ROLE_UNIT
    assert inspect_fmu._SI_OF == {u: units.si_unit(u) for u in units.UNITS if u}


def test_a_unit_added_to_the_table_is_accepted_and_scaled(monkeypatch):
    """An edit of UNITS reaches the interface loader: the table is read, not copied."""
    monkeypatch.setitem(units.UNITS, "km", ("m", 1e3))
    rm = interface._role_map("x", {"name": "pos.x", "unit": "km"}, "test")
    assert rm.scale == 1e3
    monkeypatch.delitem(units.UNITS, "km")
    with pytest.raises(interface.InterfaceError, match="unknown unit 'km'"):
        interface._role_map("x", {"name": "pos.x", "unit": "km"}, "test")


def test_every_unit_converts_to_a_role_unit():
    roles = set(units.ROLE_UNIT.values())
    assert {si for si, _ in units.UNITS.values()} == roles   # "" (no unit) is the stuck flags' unit
    for unit, (si, factor) in units.UNITS.items():
        assert factor > 0 and math.isfinite(factor), unit
        if unit == si:
            assert factor == 1.0
    assert units.si_unit("furlong") is None
    assert units.to_si_factor("deg") == math.pi / 180.0 and units.to_si_factor("rpm") == 2.0 * math.pi / 60.0


def test_factors_agree_with_the_compilers_unit_parser():
    """fmu_writer's <BaseUnit> of each symbol it can parse: same dimension as the SI unit, same factor."""
    from orchestrate.compiler.fmu_writer import unit_definition

    def base(unit: str) -> dict[str, str] | None:
        found = unit_definition(unit).find("BaseUnit")
        return None if found is None else dict(found.attrib)

    checked = 0
    for unit, (si, factor) in units.UNITS.items():
        parsed = base(unit)
        if not unit or parsed is None:  # "", "rpm", "Nm", "N·m": no Modelica unit syntax
            continue
        want = base(si)
        assert {k: v for k, v in parsed.items() if k != "factor"} == want, unit
        assert float(parsed.get("factor", "1.0")) == pytest.approx(factor, rel=1e-15), unit
        checked += 1
    assert checked >= 15
