"""Every axis of ``compare_<signal>.png`` has a label with its unit (issue 23), read back from the
matplotlib figure ``comparison_figure`` draws: a role has its SI unit from the units table
(``orchestrate.units.ROLE_UNIT``), an FMU variable the unit handed in (an FMU's declared units), and a
signal with neither says "no unit declared" rather than being left bare.

The signals are synthetic (a sine and a shifted copy); what is checked is the figure, not the tube.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from orchestrate.results.compare import comparison_figure, compare_signals, signal_unit
from orchestrate.units import ROLE_UNIT

T = np.linspace(0.0, 5.0, 201)
UNIT = re.compile(r"\[([^\]]+)\]")


def _labels(s):
    """(top y label, bottom y label, bottom x label) of the signal's comparison figure, as drawn."""
    fig = comparison_figure(s)
    fig.canvas.draw()
    top, bottom = [a for a in fig.axes if a.get_visible() and a.axison]
    return top.get_ylabel(), bottom.get_ylabel(), bottom.get_xlabel()


def _report(names, ref_names=None, units=None):
    ref_names = ref_names or names
    values = {n: np.sin(T) + 0.001 * i for i, n in enumerate(names)}
    ref = {r: np.sin(T) for r in ref_names}
    return compare_signals(T, values, T, ref, dict(zip(names, ref_names)), units=units)


@pytest.mark.parametrize("role, unit", [("x", "m"), ("theta", "rad"), ("omega", "rad/s"), ("tau_R", "N.m"),
                                        ("V_L", "V"), ("i_R", "A"), ("stuck_R", "1")])
def test_a_role_is_labelled_with_its_si_unit(role, unit):
    """The units table's unit on both y axes (a dimensionless flag as "1"), time in seconds below."""
    assert ROLE_UNIT[role] == ("" if unit == "1" else unit)
    s = _report([role]).signals[0]
    top, dev, xlabel = _labels(s)
    assert top == f"{role} [{unit}]"
    assert UNIT.findall(dev) == [unit] and dev.startswith("result − reference")
    assert xlabel == "time [s]"


def test_an_fmu_variable_has_the_unit_handed_in_and_it_overrides_the_role_table():
    """units= (e.g. ``declared_units(fmu)``) names FMU variables; it wins over the role table too."""
    rep = _report(["chassis.phi", "x"], units={"chassis.phi": "deg", "x": "mm"})
    (phi_top, phi_dev, _), (x_top, x_dev, _) = (_labels(s) for s in rep.signals)
    assert phi_top == "chassis.phi [deg]" and UNIT.findall(phi_dev) == ["deg"]
    assert x_top == "x [mm]" and UNIT.findall(x_dev) == ["mm"]


def test_a_signal_without_a_unit_says_so_on_both_axes():
    """The case that must fail a bare-label figure: no unit is known for ``u[1]``, so neither y axis may
    end in a unit in brackets (the name's own ``[1]`` is an index), and neither may be left bare or
    unlabelled: both say so."""
    assert signal_unit("u[1]") is None and signal_unit("u[1]", {"other": "m"}) is None
    s = _report(["u[1]"]).signals[0]
    assert s.unit is None
    top, dev, _ = _labels(s)
    for label in (top, dev):
        assert label.endswith("(no unit declared)") and "]" not in label[len("u[1]"):], label
    assert top.startswith("u[1]")


def test_the_unit_does_not_change_the_report_files_columns():
    """compare.json keeps its columns: the unit is for the figures only."""
    s = _report(["x"]).signals[0]
    assert s.unit == "m" and "unit" not in s.to_dict()
