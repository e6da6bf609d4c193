"""Input tables handed to the Python API's open-loop simulate_fmu (issue 26): a NaN value, a NaN or
decreasing time and lengths that differ are refused in one line naming the column and the entry,
before the run -- they were reported as the simulation failing (or the closed loop diverging)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from orchestrate.cosim.master import SimulationConfigError
from orchestrate.cosim.open_loop import simulate_fmu


@pytest.mark.parametrize("table, needle", [
    ({"v": ([0.0, 1.0], [0.5, math.nan])}, "input column 'v': value 1 (at t = 1) is not finite"),
    ({"v": ([0.0, math.nan], [0.5, 0.5])}, "input column 'v': time 1 is nan, not a finite number"),
    ({"v": ([0.0, 1.0, 0.5], [0.5, 0.5, 0.5])}, "non-decreasing and as many as values (time 2 (0.5) is before time 1 (1))"),
    ({"v": ([0.0, 1.0], [0.5])}, "input column 'v': times must be non-decreasing and as many as values (2 times for 1 values"),
    ({"v": ([], [])}, "(0 times for 0 values, at least one)"),
    ({"omega": ([0.0], [math.inf])}, "input column 'omega': value 0 (at t = 0) is not finite"),
])
def test_bad_input_tables_are_refused_naming_the_entry(built_fmus, table, needle):
    with pytest.raises(SimulationConfigError) as e:
        simulate_fmu(built_fmus["Kinematic"]["ME3"], input=table, stop_time=1.0, output_interval=0.1)
    assert needle in str(e.value) and "\n" not in str(e.value)


def test_a_good_table_drives_the_plant(built_fmus):
    # v = 0.5 m/s from t = 0, heading 0: x(t) = 0.5 t exactly (the unicycle (1) with omega = 0).
    res = simulate_fmu(built_fmus["Kinematic"]["ME3"], input={"v": ([0.0, 1.0, 1.0], [0.5, 0.5, 0.5])},
                       stop_time=1.0, output_interval=0.1)
    np.testing.assert_allclose(res["x"], 0.5 * res.time, atol=1e-9)
