"""``orchestrate.scenario.scenario.as_scenario``, the one reading of a scenario argument (None, a Scenario, a
TOML path) that the SSP export, the engine comparison and the toolchain comparison share.

The expectations come from the scenario's own schema (the messages of :meth:`Scenario.validate` and of
:func:`load_scenario`), not from ``as_scenario``: it must hand a bad scenario object to the same check a bad
TOML file meets, instead of passing it through.
"""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from orchestrate.scenario.scenario import as_scenario, default_scenario, load_scenario, ScenarioError


def test_none_is_the_shipped_default():
    assert as_scenario(None) == default_scenario()


@pytest.mark.parametrize("step", [-1.0, 0.0, math.nan, math.inf])
def test_a_scenario_object_is_validated(step):
    bad = replace(default_scenario(), step=step)     # dataclasses.replace does not validate
    with pytest.raises(ScenarioError, match="'step'"):
        as_scenario(bad)


def test_a_valid_object_is_returned_as_it_is():
    sc = replace(default_scenario(), stop_time=2.0)
    assert as_scenario(sc) is sc


def test_a_path_is_loaded(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text("stop_time = 3.0\n")
    assert as_scenario(path) == load_scenario(path)
    assert as_scenario(str(path)).stop_time == 3.0
    with pytest.raises(ScenarioError):
        as_scenario(tmp_path / "missing.toml")
