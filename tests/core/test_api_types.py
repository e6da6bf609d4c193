"""The Python API checks what it is given with one-line WmrCosimErrors (issue 26): before, a string
setpoint "000" was taken as (0, 0, 0), and run_scenario(None) / simulate(plant="path") ended in an
AttributeError. The shared validators of orchestrate.checks are fed data that must fail."""

from __future__ import annotations

import math

import numpy as np
import pytest

import orchestrate as o
from orchestrate.checks import (ArgumentTypeError, ArgumentValueError, check_int, check_number, check_numbers,
                               number_text)
from orchestrate.controllers.baselines.common import check_setpoint
from orchestrate.controllers.dixon.regulator import SetpointError
from orchestrate.cosim.master import SimulationConfigError
from orchestrate.errors import WmrCosimError


@pytest.mark.parametrize("setpoint", ["000", "0,0,0", (1.0, 2.0), (1.0, 2.0, math.nan), (1, 2, True), None,
                                      {"x": 0, "y": 0, "theta": 0}, {0: 1.0, 1: 2.0, 2: 3.0}, b"abc",
                                      np.zeros((3, 1))])
def test_setpoints_that_are_not_three_finite_numbers(setpoint):
    for check in (lambda s: o.DixonRegulator(setpoint=s), check_setpoint):
        with pytest.raises(SetpointError) as e:
            check(setpoint)
        assert str(e.value).startswith("setpoint (x_d, y_d, theta_d) must be") and "\n" not in str(e.value)
    assert o.DixonRegulator(setpoint=np.array([1, 2, 0.5])).setpoint == (1.0, 2.0, 0.5)


def test_simulate_and_run_scenario_refuse_wrong_objects(built_fmus):
    with pytest.raises(SimulationConfigError, match=r"plant must be an opened FMU \(orchestrate.open_plant"
                                                    r"\(path\)\), got a path \('x.fmu'\)"):
        o.simulate("x.fmu", o.DixonRegulator(), stop_time=1.0, step=0.1)
    plant = o.open_plant(built_fmus["Kinematic"]["ME3"])
    try:
        with pytest.raises(SimulationConfigError, match="controller must be a controller block"):
            o.simulate(plant, None, stop_time=1.0, step=0.1)
    finally:
        plant.close()
    with pytest.raises(ArgumentTypeError, match="run_scenario needs a Scenario .* got NoneType"):
        o.run_scenario(None)


@pytest.mark.parametrize("value, kw, err", [
    ("1", {}, ArgumentTypeError), (True, {}, ArgumentTypeError), (None, {}, ArgumentTypeError),
    (math.nan, {}, ArgumentValueError), (math.inf, {}, ArgumentValueError), (0.0, {"low": 0, "low_open": True},
                                                                              ArgumentValueError),
    (2.0, {"high": 1}, ArgumentValueError), (1.5, {"integer": True}, ArgumentValueError),
    (-math.inf, {}, ArgumentValueError), (np.float64("nan"), {"low": 0, "high": 1}, ArgumentValueError),
    (math.inf, {"integer": True}, ArgumentValueError), (np.bool_(True), {}, ArgumentTypeError),
    ([1.0], {}, ArgumentTypeError), (np.array([1.0]), {}, ArgumentTypeError),
])
def test_check_number_refuses(value, kw, err):
    with pytest.raises(err) as e:
        check_number(value, "x", **kw)
    assert str(e.value).startswith("x must be") and isinstance(e.value, WmrCosimError)


def test_check_number_and_int_pass_what_they_should():
    assert check_number(np.float32(0.5), "x", low=0, high=1) == 0.5
    assert check_number(3.0, "n", integer=True) == 3 and isinstance(check_number(3.0, "n", integer=True), int)
    assert check_int(np.int64(4), "n", low=1) == 4
    for bad in (4.0, True, "4", -1):
        with pytest.raises(WmrCosimError, match=r"n must be a non-negative whole number"):
            check_int(bad, "n", low=0)
    assert check_numbers([1, 2.5], "p", n=2) == (1.0, 2.5)
    for bad in ("12", [1, "2"], [1, math.nan], 3.0):
        with pytest.raises(WmrCosimError, match="p must be"):
            check_numbers(bad, "p", n=2)


@pytest.mark.parametrize("bad", [[], [1.0], [1.0, 2.0, 3.0], [1.0, math.inf], [-math.inf, 0.0], [True, 1.0],
                                 np.array([True, False]), np.zeros((2, 1)), np.array([np.nan, 1.0])])
def test_check_numbers_refuses_empty_short_long_nonfinite_and_bool(bad):
    """A count that differs (empty, one, three for two), a non-finite or a boolean entry, a 2-D array."""
    with pytest.raises(WmrCosimError, match="p must be") as e:
        check_numbers(bad, "p", n=2)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("text", ["nan", "NaN", "inf", "-inf", "1e400", "", "  ", "true", "1_0", "0x10"])
def test_number_text_refuses_what_is_not_a_finite_number(text):
    """A cell must be a finite decimal number; ``true`` only with ``booleans``; 1e400 overflows to inf."""
    with pytest.raises(ArgumentValueError, match="in.csv, line 2: '.*' is not"):
        number_text(text, "in.csv, line 2")
    assert number_text(" -2.5e-3 ", "w") == -2.5e-3 and number_text("TRUE", "w", booleans=True) == 1.0
