"""The WMR Modelica library in the Modelica Standard Library's manner (issue 24).

The layout is checked on the files (folders with ``package.mo`` and a ``package.order`` naming exactly
their classes, one class per file named as the file, ``within`` matching the folder: Modelica 3.6
§13.4 "Mapping package/class structures to a hierarchical file system"); the constructs the front end
reads for it are tested in ``test_modelica_connectors.py``.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from orchestrate.compiler.frontend import load_explicit_ode

MODELICA = Path(__file__).resolve().parents[2] / "modelica"
WMR = MODELICA / "WMR"
_CLASS = re.compile(r"^(?:(?:partial|encapsulated|final)\s+)*(model|block|connector|record|package|type|function|class)"
                    r"\s+(\w+)\s*(?:\"|=|$)", re.M)


def _classes_in(path: Path) -> list[str]:
    """Names of the classes a file defines at its top level (its first column)."""
    return [m.group(2) for m in _CLASS.finditer(path.read_text())]


def layout_problems(root: Path) -> list[str]:
    """Every departure of the package folder ``root`` from the MSL's one-class-per-file layout."""
    problems = []
    for folder in [root, *sorted(p for p in root.rglob("*") if p.is_dir())]:
        within = ".".join(folder.relative_to(root.parent).parts)
        pkg, order = folder / "package.mo", folder / "package.order"
        if not pkg.is_file() or not order.is_file():
            problems.append(f"{folder.name}: no package.mo or package.order")
            continue
        members = sorted([p.stem for p in folder.glob("*.mo") if p.name != "package.mo"]
                         + [p.name for p in folder.iterdir() if p.is_dir()])
        listed = [n for n in order.read_text().split() if n]
        if sorted(listed) != members:
            problems.append(f"{within}: package.order {listed} != the classes {members}")
        for f in folder.glob("*.mo"):
            if f.name == "package.mo":
                want = "within;" if folder == root else f"within {within.rsplit('.', 1)[0]};"
            else:
                want = f"within {within};"
            if f.read_text().split("\n", 1)[0].strip() != want:
                problems.append(f"{within}/{f.name}: does not start '{want}'")
            names = _classes_in(f)
            expect = folder.name if f.name == "package.mo" else f.stem
            if names != [expect]:
                problems.append(f"{within}/{f.name}: defines {names}, not just {expect}")
    return problems


def test_the_library_has_one_class_per_file_and_package_orders():
    assert layout_problems(WMR) == []
    for folder in ("Components", "Interfaces", "Plants/BaseClasses", "Control", "Examples"):
        assert (WMR / folder / "package.order").is_file(), folder


def test_the_layout_check_finds_a_multi_class_file_and_a_stale_order(tmp_path):
    """The check itself: two classes in one file, and a package.order missing a class, are found."""
    lib = tmp_path / "L"
    lib.mkdir()
    (lib / "package.mo").write_text("within;\npackage L\nend L;\n")
    (lib / "package.order").write_text("A\n")
    (lib / "A.mo").write_text("within L;\nmodel A\nend A;\nmodel B\nend B;\n")
    (lib / "C.mo").write_text("within L;\nmodel C\nend C;\n")
    found = layout_problems(lib)
    assert any("defines ['A', 'B']" in p for p in found) and any("package.order ['A']" in p for p in found)
    (lib / "A.mo").write_text("within L;\nmodel A\nend A;\n")
    (lib / "package.order").write_text("A\nC\n")
    assert layout_problems(lib) == []


def test_types_are_written_through_the_si_alias():
    """No ``WMR.Units.X`` written in full outside the alias itself (``import SI = WMR.Units``)."""
    full = [f"{f.relative_to(WMR)}:{i}" for f in WMR.rglob("*.mo")
            for i, line in enumerate(f.read_text().splitlines(), 1)
            if "WMR.Units." in line and "import SI = WMR.Units" not in line]
    assert full == []
    assert len([f for f in WMR.rglob("*.mo") if "import SI = WMR.Units;" in f.read_text()]) >= 20


def test_the_package_has_a_version():
    assert re.search(r'annotation\(version="\d+\.\d+\.\d+"', (WMR / "package.mo").read_text())


def test_the_examples_have_an_experiment():
    examples = [f for f in (WMR / "Examples").glob("*.mo") if f.name != "package.mo"]
    assert examples
    for f in examples:
        m = re.search(r"experiment\(([^)]*)\)", f.read_text())
        assert m, f.name
        keys = {kv.split("=")[0].strip() for kv in m.group(1).split(",")}
        assert keys == {"StartTime", "StopTime", "Tolerance", "Interval"}, f.name


def test_the_regulator_and_the_closed_loop_share_one_gains_record():
    """The defaults of the regulator's parameters are written once, in ``DixonGains``; both classes
    extend it and neither declares a parameter of its own with the record's names."""
    record = (WMR / "Control" / "DixonGains.mo").read_text()
    names = re.findall(r"parameter [\w.]+ (\w+)(?:\([^)]*\))? =", record)
    assert names == ["k", "alpha0", "alpha1", "delta_min", "phase0", "x_d", "y_d", "theta_d"]
    for f in (WMR / "Control" / "DixonRegulator.mo", WMR / "Examples" / "KinematicClosedLoop.mo"):
        text = f.read_text()
        assert "extends WMR.Control.DixonGains;" in text, f.name
        assert not [n for n in names if re.search(rf"parameter [\w.]+ {n}(?:\([^)]*\))? =", text)], f.name


def test_the_regulator_and_the_closed_loop_read_the_record(regulator_ode_new, loop_ode_new):
    """Both ODEs have the record's parameters with its defaults (the closed loop's also x0, y0, theta0)."""
    from orchestrate.controllers.dixon.gains import DixonGains
    from orchestrate.scenario.scenario import Scenario

    g = DixonGains()        # the one set of defaults (issue 23), read, not copied
    gains = {"k": g.k, "alpha0": g.alpha0, "alpha1": g.alpha1, "delta_min": g.delta_min, "phase0": g.phase0,
             "x_d": 0.0, "y_d": 0.0, "theta_d": 0.0}
    x0, y0, theta0 = Scenario().initial
    assert {v.name: v.start for v in regulator_ode_new.parameters} == gains
    assert {v.name: v.start for v in loop_ode_new.parameters} == {**gains, "x0": x0, "y0": y0, "theta0": theta0}


@pytest.fixture(scope="module")
def regulator_ode_new():
    return load_explicit_ode(MODELICA, "WMR.Control.DixonRegulator")


@pytest.fixture(scope="module")
def loop_ode_new():
    return load_explicit_ode(MODELICA, "WMR.Examples.KinematicClosedLoop")
