"""A block's account of itself (``controllers/block.py``): what the master writes into a run's metadata.

The reference is the metadata the master wrote before it stopped reading controllers' attributes
itself: class name, setpoint, every gain as a float and ``delta_min`` (0 for a law without one),
in that order. A user's block without ``describe()`` still runs, reported by its class name.
"""

from __future__ import annotations

from dataclasses import asdict

import numpy as np

from orchestrate.controllers.baselines.aicardi import AicardiRegulator
from orchestrate.controllers.block import describe
from orchestrate.controllers.dixon.gains import DixonGains
from orchestrate.controllers.dixon.regulator import DixonRegulator
from orchestrate.cosim.master import simulate
from orchestrate.plant.adapter import open_plant


def test_the_dixon_regulator_reports_name_setpoint_and_every_gain():
    g = DixonGains(k=1.5, alpha0=2.0, alpha1=0.5, delta_min=0.01)
    info = describe(DixonRegulator(g, (0.5, -0.2, 0.1)))
    assert list(info) == ["controller", "setpoint", "gains", "delta_min"]
    assert info["controller"] == "DixonRegulator" and info["setpoint"] == [0.5, -0.2, 0.1]
    assert info["gains"] == {k: float(v) for k, v in asdict(g).items()} and info["delta_min"] == 0.01


def test_a_law_without_a_floor_reports_delta_min_zero():
    info = describe(AicardiRegulator(setpoint=(0.0, 0.0, 0.0)))
    assert info["controller"] == "AicardiRegulator" and info["delta_min"] == 0.0 and info["gains"]


class _UsersBlock:
    """A controller written by a user: the protocol and nothing else."""

    measured_roles = ("x", "y", "theta")
    command_names = ("v", "omega")
    signal_names = ("v", "omega")
    n_states = 0
    setpoint = (9.0, 9.0, 9.0)      # an attribute of its own: not reported without describe()

    def initial_state(self):
        return np.zeros(0)

    def signals(self, t, measured, xc, out=None):
        out = np.empty(2) if out is None else out
        out[:] = (0.1, 0.0)
        return out

    def advance(self, t, h, measured, xc):
        return xc


def test_a_users_block_without_describe_is_reported_by_its_name(built_fmus):
    res = simulate(open_plant(built_fmus["Kinematic"]["CS3"]), _UsersBlock(), stop_time=0.1, step=0.05)
    assert res.meta["controller"] == "_UsersBlock" and "setpoint" not in res.meta and "gains" not in res.meta


def test_the_master_writes_what_the_block_describes_and_the_caller_overrides_it(built_fmus):
    class Described(_UsersBlock):
        def describe(self):
            return {"controller": "mine", "gains": {"k": 2.0}}

    res = simulate(open_plant(built_fmus["Kinematic"]["CS3"]), Described(), stop_time=0.1, step=0.05,
                   meta={"controller": "from the caller"})
    assert res.meta["gains"] == {"k": 2.0} and res.meta["controller"] == "from the caller"
