"""The checks of ``simulate``'s arguments (:mod:`orchestrate.cosim.arguments`), each fed what must fail.

No FMU is opened: the checks read only the members named below, so a plain namespace stands in for
the plant and the block. What each check must refuse is what its docstring (and ``simulate``'s) says;
the expected grid is counted by hand.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from orchestrate.cosim.arguments import (SimulationConfigError, check_arguments, grid_steps, pose_start_values, resolve_solver,
                                         resolve_tolerances, run_grid)
from orchestrate.cosim.master import SimulationConfigError as ReExported


def _plant(kind: str = "ME", **extra) -> SimpleNamespace:
    return SimpleNamespace(kind=kind, initialize=lambda *a, **k: None, **extra)


def _block(**extra) -> SimpleNamespace:
    return SimpleNamespace(measured_roles=("x",), command_names=("v",), initial_state=lambda: None, **extra)


def _check(plant=None, controller=None, mode="sampled", start=0.0, stop=1.0, step=0.1, **kw):
    kw = {"loop": "auto", "keep": True, "sink": None} | kw
    return check_arguments(plant or _plant(), controller or _block(), mode, start, stop, step, **kw)


def test_the_master_re_exports_the_error():
    assert ReExported is SimulationConfigError


def test_a_run_is_its_span():
    assert _check(start=0.5, stop=2.0, step=0.25) == 1.5


@pytest.mark.parametrize("args, message", [
    ({"step": 1.5}, r"step must be in \(0, stop time - start time = 1 s\]"),   # longer than the run
    ({"step": 0.0}, "step must be in"),
    ({"step": -0.1}, "step must be in"),
    ({"step": math.nan}, "step must be in"),
    ({"step": math.inf}, "step must be in"),
    ({"stop": 0.0}, "stop time must be"),               # no time between start and stop
    ({"stop": -1.0}, "stop time must be"),
    ({"stop": math.nan}, "stop time must be"),
    ({"start": math.nan}, "start time must be"),
    ({"step": True}, "step must be a number of seconds, got True"),     # a bool is not read as 1.0
    ({"step": "0.1"}, "step must be a number of seconds"),               # nor a text as a number
    ({"start": None}, "start time must be a number of seconds, got None"),
    ({"stop": True}, "stop time must be a number of seconds"),
    ({"mode": "hybrid"}, "mode must be one of"),
    ({"loop": "fast"}, "loop must be one of"),
    ({"keep": False}, "keep=False needs a sink"),
    ({"mode": "continuous", "plant": _plant("CS")}, "continuous mode needs a Model Exchange"),
    ({"mode": "continuous", "plant": _plant(has_discrete_inputs=True)}, "cannot drive discrete inputs"),
    ({"mode": "continuous", "controller": _block(sampled_only=True)}, "samples at the communication step"),
])
def test_what_describes_no_run_is_refused_in_one_line(args, message):
    with pytest.raises(SimulationConfigError, match=message) as info:
        _check(**args)
    assert "\n" not in str(info.value)


def test_a_step_equal_to_the_span_is_one_run_step():
    assert _check(step=1.0) == 1.0


@pytest.mark.parametrize("span, step, expected", [
    (1.0, 0.1, (10, True)),          # whole within 1e-9 of the span despite 0.1's binary error
    (1.0, 0.3, (4, False)),          # 3 whole steps of 0.3 and a last one of 0.1
    (1.0, 1.0, (1, True)),
    (0.25, 1.0, (1, False)),         # one short step
])
def test_the_grid_counts_whole_steps_and_a_shorter_last_one(span, step, expected):
    assert grid_steps(span, step) == expected


def test_a_grid_of_more_steps_than_a_float_counts_is_refused_in_one_line():
    """``keep=False`` skips the kept-rows bound, so the grid itself must refuse a subnormal step."""
    with pytest.raises(SimulationConfigError, match="span of the run 1 s is more steps h = .* than can be counted"):
        run_grid(0.0, 1.0, 5e-324)


def test_the_grid_ends_at_the_stop_time():
    grid = run_grid(0.5, 1.5, 0.3)
    assert (grid.t0, grid.h, grid.n, grid.stop, grid.uniform) == (0.5, 0.3, 4, 1.5, False)


def test_solver_names_and_the_continuous_modes_one():
    assert resolve_solver(None, "sampled") == "cvode"
    assert resolve_solver(None, "continuous") == "dop853"
    with pytest.raises(SimulationConfigError, match="continuous mode integrates .* with dop853, not rk4"):
        resolve_solver("rk4", "continuous")
    with pytest.raises(SimulationConfigError):
        resolve_solver("no-such-solver", "sampled")


def test_the_relative_tolerance_replaces_rtol_in_continuous_mode_only():
    assert resolve_tolerances(None, "continuous", 1e-10, 1e-12) == (None, 1e-10, 1e-12)
    assert resolve_tolerances(1e-6, "sampled", 1e-10, 1e-12) == (1e-6, 1e-10, 1e-12)
    assert resolve_tolerances(1e-6, "continuous", 1e-10, 1e-12) == (1e-6, 1e-6, 1e-8)
    for bad in (0.0, -1e-6, math.nan, math.inf):
        with pytest.raises(SimulationConfigError):
            resolve_tolerances(bad, "sampled", 1e-10, 1e-12)


class _PosePlant:
    """What ``pose_start_values`` reads of a plant: its pose outputs (SI, FMU variable names)."""

    interface = SimpleNamespace(outputs=[SimpleNamespace(role=r, name=f"p_{r}", scale=1.0) for r in ("x", "y", "theta")])


@pytest.mark.parametrize("pose", [(1.0, 2.0), (1.0, 2.0, 3.0, 4.0), "abc", (1.0, 2.0, True), (1.0, math.nan, 0.0),
                                  (1.0, "2", 0.0), (), {"x": 1.0}])
def test_a_pose_that_is_not_three_finite_numbers_is_refused_in_one_line(pose):
    with pytest.raises(SimulationConfigError, match=r"^initial pose \(x y theta\) must be") as info:
        pose_start_values(_PosePlant(), pose)
    assert "\n" not in str(info.value)


def test_a_pose_is_its_start_values():
    assert pose_start_values(_PosePlant(), (1, -2.5, 0.25)) == {"p_x": 1.0, "p_y": -2.5, "p_theta": 0.25}
