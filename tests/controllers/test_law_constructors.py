"""The public constructors of :mod:`orchestrate.controllers` (issue 23: backstepping, the cascade and the
baselines were reachable only through a Scenario). Reference: the Scenario path -- a ``[controller]``
table through the registry (``controller_params`` + ``make_controller``), as ``wmr-cosim run`` builds
it. Each law, built both ways with gains that are not its defaults (so a constructor that drops one
is caught), runs the same short loop; the two records must be equal to the bit."""

from __future__ import annotations

import numpy as np
import pytest

import orchestrate.controllers as oc
from orchestrate.controllers import DixonGains
from orchestrate.cosim.master import simulate
from orchestrate.plant.adapter import open_plant
from orchestrate.scenario.registry import CONTROLLERS, controller_params, make_controller
from orchestrate.scenario.scenario import Scenario

GAINS = DixonGains(k=1.3, alpha0=2.5, alpha1=0.35, delta_min=2e-3, phase0=0.7)
KIN = {"k": 1.3, "alpha0": 2.5, "alpha1": 0.35, "delta_min": 2e-3, "phase0": 0.7}
SETPOINT = (0.2, -0.1, 0.3)

#: law -> (plant, step, stop_time, constructor(plant), the scenario's [controller] table)
CASES = {
    "dixon": ("Kinematic", 0.01, 1.0, lambda p: oc.dixon_regulator(SETPOINT, GAINS), {"type": "dixon"} | KIN),
    "aicardi": ("Kinematic", 0.01, 1.0, lambda p: oc.aicardi(SETPOINT, gamma=0.7, k=3.0, h=1.5),
                {"type": "aicardi", "gamma": 0.7, "k": 3.0, "h": 1.5}),
    "canudas_sordalen": ("Kinematic", 0.01, 1.0, lambda p: oc.canudas_sordalen(SETPOINT, gamma=0.8, k=2.5),
                         {"type": "canudas_sordalen", "gamma": 0.8, "k": 2.5}),
    "mcloskey_murray": ("Kinematic", 0.01, 1.0, lambda p: oc.mcloskey_murray(SETPOINT, k=1.2, frequency=1.5),
                        {"type": "mcloskey_murray", "k": 1.2, "frequency": 1.5}),
    "teel": ("Kinematic", 0.01, 1.0, lambda p: oc.teel(SETPOINT, amplitude=0.8, frequency=2.0),
             {"type": "teel", "amplitude": 0.8, "frequency": 2.0}),
    "samson": ("Kinematic", 0.01, 1.0, lambda p: oc.samson(SETPOINT, k1=1.5, k3=2.5, c=0.5),
               {"type": "samson", "k1": 1.5, "k3": 2.5, "c": 0.5}),
    "backstepping": ("RigidBody", 0.01, 0.5, lambda p: oc.backstepping(p, SETPOINT, GAINS, ka=(15.0, 25.0), m=10.0),
                     {"type": "backstepping", "ka": [15.0, 25.0], "m": 10.0} | KIN),
    # sampled mode: the scenario gives the motor-level laws sample_time = step; the constructor is told
    "backstepping-current": ("MotorDriven", 1e-3, 0.05,
                             lambda p: oc.backstepping_current(p, SETPOINT, GAINS, bandwidth=250.0, sample_time=1e-3),
                             {"type": "backstepping-current", "bandwidth": 250.0} | KIN),
    "backstepping-voltage": ("MotorDriven", 1e-3, 0.05,
                             lambda p: oc.backstepping_voltage(p, SETPOINT, GAINS, bandwidth=250.0, sample_time=1e-3),
                             {"type": "backstepping-voltage", "bandwidth": 250.0} | KIN),
}


def test_every_registered_law_has_a_constructor():
    assert sorted(CASES) == sorted(CONTROLLERS)
    for name in CONTROLLERS:
        public = {"dixon": "dixon_regulator"}.get(name, name.replace("-", "_"))   # oc.dixon is the sub-package
        fn = getattr(oc, public)
        assert public in oc.__all__
        assert "Parameters" in fn.__doc__ and "Returns" in fn.__doc__     # numpydoc


@pytest.mark.parametrize("law", sorted(CASES))
def test_a_constructed_law_runs_the_loop_of_the_scenario_built_one_bit_for_bit(law, built_fmus):
    kind, step, stop, construct, table = CASES[law]
    path = built_fmus[kind]["ME3"]
    sc = Scenario(plant=str(path), controller=table, setpoint=SETPOINT, initial=(-0.5, 0.4, 0.2),
                  stop_time=stop, step=step)
    runs = []
    for build in (construct, lambda p: make_controller(controller_params(sc), sc.setpoint, p, sc.start_values)):
        plant = open_plant(path)
        law_block = build(plant)
        runs.append(simulate(plant, law_block, stop_time=stop, step=step, initial_pose=sc.initial))
    a, b = runs
    assert a.status == b.status == "completed" and len(a) == round(stop / step) + 1
    assert list(a.names) == list(b.names)
    np.testing.assert_array_equal(a.data, b.data)
    assert np.ptp(a["x"]) > 0          # the loop moved the robot: the equality is not of two idle runs


def test_dixon_takes_a_mapping_and_checks_the_gains():
    assert oc.dixon_regulator(gains={"k": 2.0}).gains == DixonGains(k=2.0)
    with pytest.raises(oc.GainError):
        oc.dixon_regulator(gains={"k": 0.1, "alpha1": 0.5})       # (29): k must exceed alpha1
