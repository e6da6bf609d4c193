"""One set of default gains and one start pose: DixonGains' field defaults, used everywhere.

The policy (issue 23): the gains of ``DixonGains()`` are the gains of the shipped default scenario
(``orchestrate/scenario/data/default_scenario.toml``), of ``Scenario()``, of a sweep given no gains
and of the README's examples; ``Scenario()`` starts where the shipped default scenario does. The
default scenario adds ``phase0 = "aligned"``, which depends on the start pose and so cannot be a
field default (DixonGains' own ``phase0`` is 0). The Modelica copies (``WMR.Control.DixonRegulator``,
``WMR.Examples.KinematicClosedLoop`` and the FMUs built from them) are held to DixonGains and to
``Scenario().initial`` by ``tests/compiler/test_modelica_regulator.py``.

Each test reads the other side (the TOML file, the README's text, the sweep's tasks) rather than a
copy of the numbers, so a default changed in one place and not another fails here.
"""

from __future__ import annotations

import ast
import re
import tomllib
from dataclasses import fields
from importlib import resources
from pathlib import Path

import pytest

from orchestrate.controllers.dixon.gains import DixonGains
from orchestrate.controllers.dixon.regulator import aligned_phase
from orchestrate.scenario.run import controller_params, make_controller
from orchestrate.scenario.scenario import Scenario, default_scenario
from orchestrate.studies.benchmark_controllers import make_controller_block
from orchestrate.studies.sweep import make_tasks

REPO = Path(__file__).resolve().parents[2]
DEFAULTS = {f.name: f.default for f in fields(DixonGains)}
#: The gains a scenario names as numbers (phase0 may be "aligned", a rule rather than a number).
NUMERIC = [n for n in DEFAULTS if n != "phase0"]


def _shipped_toml() -> dict:
    text = resources.files("orchestrate.scenario").joinpath("data/default_scenario.toml").read_text()
    return tomllib.loads(text)


def _readme_toml() -> dict:
    """The documented scenario-file example (docs/cli.md, the README's reference for scenario files):
    the ```toml block after 'A scenario file holds only'."""
    text = (REPO / "docs" / "cli.md").read_text()
    after = text[text.index("A scenario file holds only"):]
    block = re.search(r"```toml\n(.*?)```", after, re.S)
    assert block, "docs/cli.md's scenario-file example (```toml) is gone"
    return tomllib.loads(block.group(1))


def _dixon_gains_calls(source: str) -> list[dict]:
    """The keyword arguments of every ``DixonGains(...)`` call in Python ``source`` whose values are literals."""
    calls = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "DixonGains":
            calls.append({kw.arg: ast.literal_eval(kw.value) for kw in node.keywords
                          if isinstance(kw.value, ast.Constant)})
    return calls


def _readme_python() -> str:
    text = (REPO / "README.md").read_text()
    after = text[text.index("## From Python"):]
    return re.search(r"```python\n(.*?)```", after, re.S).group(1)


def test_dixon_gains_defaults_are_the_default_scenarios_gains():
    table = _shipped_toml()["controller"]
    assert table["type"] == "dixon"
    named = {n: table[n] for n in NUMERIC if n in table}
    assert {"k", "alpha0", "alpha1"} <= set(named), f"the default scenario names its gains: {table}"
    assert named == {n: DEFAULTS[n] for n in named}
    assert table.get("phase0") == "aligned"


def test_default_scenario_runs_dixon_gains_with_the_aligned_phase():
    sc = default_scenario()
    ctrl = make_controller(controller_params(sc), sc.setpoint)
    assert ctrl.gains == DixonGains(phase0=aligned_phase(sc.initial, sc.setpoint))


def test_scenario_defaults_are_the_shipped_default_scenarios():
    shipped, built = default_scenario(), Scenario()
    assert built.initial == shipped.initial == tuple(_shipped_toml()["initial"])
    for name in ("plant", "setpoint", "stop_time", "step", "mode", "out"):
        assert getattr(built, name) == getattr(shipped, name), name
    assert make_controller(built.controller, built.setpoint).gains == DixonGains()


def test_a_sweep_given_no_gains_runs_dixon_gains():
    """DixonGains' numbers, with the default scenario's phase0 rule: aligned to each run's start pose."""
    tasks = make_tasks(3, seed=1)
    assert _shipped_toml()["controller"]["phase0"] == "aligned"
    for task in tasks:
        gains = make_controller_block(task["controller"], task["gains"], task["setpoint"]).gains
        assert gains == DixonGains(phase0=aligned_phase(task["initial"], task["setpoint"]))


def test_readme_scenario_example_uses_the_default_gains():
    table = _readme_toml()["controller"]
    assert table["type"] == "dixon"
    assert {n: table[n] for n in NUMERIC if n in table} == {n: DEFAULTS[n] for n in NUMERIC if n in table}
    assert {"k", "alpha0", "alpha1"} <= set(table)


@pytest.mark.parametrize("where", ["README", "examples/regulate_kinematic.py"])
def test_python_examples_use_the_default_gains(where):
    source = _readme_python() if where == "README" else (REPO / where).read_text()
    calls = _dixon_gains_calls(source)
    assert calls, f"no DixonGains(...) call in {where}"
    for kw in calls:
        assert {n: kw[n] for n in NUMERIC if n in kw} == {n: DEFAULTS[n] for n in NUMERIC if n in kw}, where


def test_the_readme_python_example_starts_where_its_toml_example_does():
    source = _readme_python()
    start = re.search(r"start, goal = (\(.*?\)), ", source)
    assert start, "the README's Python example names its start pose as `start, goal = (...), (...)`"
    assert list(ast.literal_eval(start.group(1))) == _readme_toml()["initial"]


def test_dixon_gains_defaults_are_read_not_copied(monkeypatch):
    """A changed default reaches a scenario that leaves the gain out (nothing else holds the number)."""
    init = DixonGains.__init__
    monkeypatch.setattr(init, "__defaults__", tuple(0.002 if v == DEFAULTS["delta_min"] else v
                                                    for v in init.__defaults__))
    sc = default_scenario()
    assert "delta_min" not in sc.controller
    assert make_controller(controller_params(sc), sc.setpoint).gains.delta_min == pytest.approx(0.002)
