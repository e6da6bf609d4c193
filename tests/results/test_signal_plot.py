"""``simulate``'s outputs.png: each panel's y label carries the unit its FMU declares (issue 23: no axis
without a unit). The units are read back from the matplotlib figure and compared with the FMU's own
modelDescription.xml, parsed here with ElementTree (not through fmpy, which declared_units uses)."""

from __future__ import annotations

import zipfile
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from orchestrate.results.result import SimulationResult
from orchestrate.results.signal_plot import axis_label, declared_units, signals_figure


def _xml_units(fmu) -> dict[str, str]:
    """name -> unit from the FMU's XML: a variable's own unit attribute, or its declared type's."""
    with zipfile.ZipFile(fmu) as zf:
        root = ET.fromstring(zf.read("modelDescription.xml"))
    types = {}
    for t in root.iter():
        if t.get("name") and t.get("unit") and t.tag in ("SimpleType", "Float64Type", "Float32Type"):
            types[t.get("name")] = t.get("unit")
        for child in t:
            if t.tag == "SimpleType" and child.get("unit"):
                types[t.get("name")] = child.get("unit")
    out = {}
    for var in root.iter():
        name = var.get("name")
        if name is None or var.tag in ("SimpleType", "Unit", "Float64Type", "Float32Type", "Category"):
            continue
        elems = [var, *list(var)]
        unit = next((e.get("unit") for e in elems if e.get("unit")), None)
        dt = next((e.get("declaredType") for e in elems if e.get("declaredType")), None)
        unit = unit or types.get(dt)
        if unit:
            out[name] = unit
    return out


def test_outputs_png_labels_carry_the_fmus_declared_units(built_fmus):
    fmu = built_fmus["Kinematic"]["ME3"]
    units = declared_units(fmu)
    ref = _xml_units(fmu)
    assert {"x", "theta", "v"} <= set(units) and {n: ref[n] for n in units} == units
    names = ("time", "x", "theta", "v")
    t = np.linspace(0, 1, 11)
    res = SimulationResult(names, np.column_stack([t, t, 2 * t, 3 * t]), {})
    fig = signals_figure(res, names[1:], units=units)
    try:
        labels = [ax.get_ylabel() for ax in fig.axes]
        assert labels == [f"{n} [{ref[n]}]" for n in names[1:]]
        assert fig.axes[-1].get_xlabel() == "time [s]"
    finally:
        import matplotlib.pyplot as plt
        plt.close(fig)


@pytest.mark.parametrize("variant", ["ME3", "CS2"])
def test_simulate_fmu_says_its_outputs_units_as_an_ssp_run_does(built_fmus, variant):
    """``simulate`` labels outputs.png from ``res.meta["output_units"]`` for an FMU as for an SSP
    (tests/ssp/test_ssp_run.py): an FMU's run carries the units its XML declares for every output."""
    from orchestrate.cosim.open_loop import simulate_fmu
    fmu = built_fmus["Kinematic"][variant]
    res = simulate_fmu(fmu, stop_time=0.1, output_interval=0.05)
    ref = _xml_units(fmu)
    outputs = res.meta["outputs"]
    assert {"x", "y", "theta"} <= set(outputs)
    assert res.meta["output_units"] == {n: ref[n] for n in outputs if n in ref}
    assert res.meta["output_units"]["x"] == "m"


@pytest.mark.parametrize("names, units, want", [
    (["h"], {"h": "m"}, "h [m]"),
    (["n"], {}, "n (no unit declared)"),
    (["a", "b"], {"a": "m", "b": "m"}, "[m]"),
    (["a", "b"], {"a": "m", "b": "rad"}, "values [see legend]"),
    (["a", "b"], {"a": "m"}, "values [see legend]"),
])
def test_axis_label(names, units, want):
    assert axis_label(names, units) == want
