"""``Scenario.with_overrides(controller={...})`` merges the table into the scenario's ``[controller]``
(issue 23: it failed with "'controller.controller' must be a finite number"). Reference: the same
override given as keywords, and the gains the registry builds from it."""

from __future__ import annotations

import pytest

from orchestrate.scenario.registry import controller_params
from orchestrate.scenario.scenario import ScenarioError, ScenarioTypeError, default_scenario


def test_a_controller_table_is_the_same_as_keywords():
    sc = default_scenario()
    by_table = sc.with_overrides(controller={"k": 2.0, "alpha0": 4.0})
    by_keywords = sc.with_overrides(k=2.0, alpha0=4.0)
    assert by_table == by_keywords
    assert by_table.controller["k"] == 2.0 and by_table.controller["alpha1"] == sc.controller["alpha1"]
    assert sc.controller["k"] != 2.0                                   # the original is unchanged
    # a keyword wins over the table, as the later of two overrides
    assert sc.with_overrides(controller={"k": 2.0}, k=3.0).controller["k"] == 3.0


def test_a_bad_controller_table_is_refused_in_one_line():
    sc = default_scenario()
    with pytest.raises(ScenarioTypeError, match="table of controller parameters"):
        sc.with_overrides(controller=3.0)
    with pytest.raises(ScenarioError) as exc:
        sc.with_overrides(controller={"k": "fast"})
    assert "\n" not in str(exc.value) and "k" in str(exc.value)


def test_the_override_reaches_the_law():
    sc = default_scenario().with_overrides(controller={"k": 2.5})
    assert controller_params(sc)["k"] == 2.5
