"""One place for the default gains: the field defaults of DixonGains.

The Modelica copies (``WMR.Control.DixonRegulator``, ``WMR.Examples.KinematicClosedLoop`` and the
FMUs built from them) are held to DixonGains by ``tests/compiler/test_modelica_regulator.py``
(``test_parameter_defaults_equal_dixon_gains``, ``test_fmu_start_values_equal_dixon_gains``).
The shipped default scenario chooses its own gains (faster settling within Pioneer speed limits)
and names only those: a gain it leaves out comes from DixonGains, and it never repeats a default.
"""

from __future__ import annotations

from dataclasses import fields

import pytest

from orchestrate.controllers.dixon.gains import DixonGains
from orchestrate.scenario.run import controller_params, make_controller
from orchestrate.scenario.scenario import Scenario, default_scenario

DEFAULTS = {f.name: f.default for f in fields(DixonGains)}


def test_default_scenario_repeats_no_default_gain():
    table = default_scenario().controller
    repeated = {n: table[n] for n in DEFAULTS if n in table and table[n] == DEFAULTS[n]}
    assert not repeated, f"default_scenario.toml repeats DixonGains defaults {repeated}: leave them out"


def test_gains_a_scenario_leaves_out_come_from_dixon_gains():
    sc = default_scenario()
    ctrl = make_controller(controller_params(sc), sc.setpoint)
    omitted = [n for n in DEFAULTS if n not in sc.controller]
    assert omitted  # delta_min at least
    assert {n: getattr(ctrl.gains, n) for n in omitted} == {n: DEFAULTS[n] for n in omitted}
    assert make_controller(Scenario().controller, (0.0, 0.0, 0.0)).gains == DixonGains()


def test_dixon_gains_defaults_are_read_not_copied(monkeypatch):
    """A changed default reaches a scenario that leaves the gain out (nothing else holds the number)."""
    init = DixonGains.__init__
    monkeypatch.setattr(init, "__defaults__", tuple(0.002 if v == DEFAULTS["delta_min"] else v
                                                    for v in init.__defaults__))
    sc = default_scenario()
    assert make_controller(controller_params(sc), sc.setpoint).gains.delta_min == pytest.approx(0.002)
