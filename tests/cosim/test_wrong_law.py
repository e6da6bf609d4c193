"""A law whose commands a plant does not take is refused in one line naming the law that fits
(issue 23). Reference: the plant kinds' input roles (``plant.interface.PLANT_KINDS``) against the
``command_names`` of the controller classes the message names."""

from __future__ import annotations

import re

import pytest

import orchestrate.controllers.dynamic.cascade as cascade
import orchestrate.controllers.dynamic.voltage_backstepping as voltage
from orchestrate import DixonRegulator, open_plant, simulate
from orchestrate.controllers.dynamic.backstepping import BacksteppingController
from orchestrate.cosim.master import LAWS_FOR_KIND, SimulationConfigError
from orchestrate.plant.interface import PLANT_KINDS

CLASSES = {"DixonRegulator": DixonRegulator, "BacksteppingController": BacksteppingController,
           "BacksteppingCurrentController": cascade.BacksteppingCurrentController,
           "VoltageBacksteppingController": voltage.VoltageBacksteppingController}


def test_every_named_law_takes_the_plant_kinds_commands():
    assert set(LAWS_FOR_KIND) == set(PLANT_KINDS)
    for kind, text in LAWS_FOR_KIND.items():
        named = [c for c in re.findall(r"\b([A-Z]\w+Controller|DixonRegulator)\b", text)]
        assert named, kind
        for name in named:
            assert set(CLASSES[name].command_names) == set(PLANT_KINDS[kind]["inputs"]), (kind, name)


def test_the_kinematic_law_on_a_rigid_body_names_backstepping(built_fmus):
    with pytest.raises(SimulationConfigError) as exc:
        simulate(open_plant(built_fmus["RigidBody"]["ME3"]), DixonRegulator(), stop_time=1.0, step=0.1)
    msg = str(exc.value)
    assert "\n" not in msg and "BacksteppingController" in msg and "backstepping" in msg
