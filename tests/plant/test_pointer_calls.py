"""CVode's callbacks hand the FMU its own vectors (``Plant.state_derivatives_into``,
``Plant.event_indicators_into``): the FMU reads the states from and writes the derivatives or the
indicators into C arrays, instead of through the adapter's buffers. The reference is the copying path
(``state_derivatives``, ``event_indicators``) on the same FMU at the same points, which must give the
same numbers bit for bit (the same FMI calls with the same values), on hand-written C FMUs (FMI 2 and 3,
with event indicators) and on the project's motor plant; and a failing FMI status is still named.
"""

from __future__ import annotations

import ctypes

import numpy as np
import pytest

from c_fmus import c_fmus  # noqa: F401  (fixture)
from orchestrate.cosim.open_loop import generic_plant
from orchestrate.plant.adapter import open_plant
from orchestrate.plant.errors import FMICallError


def _pointer(a: np.ndarray):
    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


def _compare(plant, rng, n=50):
    x0 = plant.states()
    for k in range(n):
        t = float(rng.uniform(0.0, 2.0)) if k % 3 else 0.5          # repeated times: SetTime skipped
        x = x0 + rng.normal(size=plant.nx) * (0.1 + np.abs(x0))
        got = np.full(plant.nx, np.nan)
        plant.state_derivatives_into(t, _pointer(x), _pointer(got))     # first: it loads the point itself
        assert np.array_equal(got, plant.state_derivatives(t, x.copy())), (t, x)
        if plant.nz:
            z = np.full(plant.nz, np.nan)
            y = x + 1e-3                                                 # states of its own: it loads them
            plant.event_indicators_into(t, _pointer(y), _pointer(z))
            assert np.array_equal(z, plant.event_indicators(t, y.copy())), (t, y)


@pytest.mark.parametrize("name", ["bouncing_ball", "bouncing_ball3", "alias_inertia3"])
def test_the_pointer_calls_give_what_the_copying_calls_give_on_c_fmus(c_fmus, name):
    plant = generic_plant(c_fmus[name])
    plant.initialize({})
    try:
        assert plant.nx > 0
        _compare(plant, np.random.default_rng(7))
    finally:
        plant.release()


def test_the_pointer_calls_give_what_the_copying_calls_give_on_the_motor_plant(built_fmus):
    plant = open_plant(built_fmus["MotorDrivenFriction"]["ME3"])
    plant.initialize({})
    try:
        assert plant.nx == 7 and plant.nz > 0
        plant.set_inputs(np.array([3.0, -2.0]))
        _compare(plant, np.random.default_rng(11))
    finally:
        plant.close()


def test_a_failing_status_is_named(c_fmus):
    """The ball's derivatives return fmi2Error after ``fail_time``: the pointer path raises the copying
    path's error, naming the FMI function."""
    plant = generic_plant(c_fmus["bouncing_ball"])
    plant.initialize({"fail_time": 0.5})
    try:
        x, dx = plant.states(), np.zeros(plant.nx)
        with pytest.raises(FMICallError) as pointers:       # first: the pointer path must set the time itself
            plant.state_derivatives_into(0.75, _pointer(x), _pointer(dx))
        with pytest.raises(FMICallError) as copying:
            plant.state_derivatives(0.75, x.copy())
        assert str(pointers.value) == str(copying.value) and "GetContinuousStateDerivatives" in str(pointers.value)
    finally:
        plant.release()
