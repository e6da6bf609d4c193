"""orchestrate.testing never passes vacuously (issue 26).

Property tests (Hypothesis) feed each helper data that must pass and data that must fail:

* must pass: an exact exponential ``s0·exp(-rate (t - t0))`` (``t0`` the first sample, not 0) with
  multiplicative noise of at most half ``rel_tol``; a result equal to the reference's piecewise
  linear interpolation plus at most half the tube's width; a run whose last pose lies within half
  the tolerances of a setpoint at least 1 m from the origin, read back from ``result.csv`` and the
  ``summary.json`` the result store wrote beside it.
* must fail: NaN or infinite times, a repeated or swapped time, a signal one value short or long,
  too few rows (or fewer checked points than ``min_points``), values off the claim by 1.5x to 100x
  the tolerance (either sign), NaN or infinite values, rows before or after the reference's span, a
  result cut short of the reference, and arguments that are not finite numbers in their range.

The expected verdicts are closed forms built here, independent of the helpers' code. Every passing
case holds with a margin of a factor 2 over its tolerance (rounding is ~1e-16 relative, the smallest
tolerance drawn 1e-9), every failing case exceeds it by at least 1.5x or breaks the data's form, so
no verdict can flip on rounding.
"""

from __future__ import annotations

import json
import math
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from orchestrate.results.result import SimulationResult
from orchestrate.testing import (assert_converges, assert_exponential, assert_in_tube, BadCheckArgument,
                                 CheckFailed)

FAST = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
#: The property that writes each run through the result store (a few ms per example).
FILES = settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])

#: What breaks a result's time or its lengths (each must fail every helper).
FORM_BREAKS = ("nan_time", "inf_time", "duplicate_time", "swapped_time", "signal_short", "signal_long", "few_rows")


@st.composite
def times(draw, n_min: int, n_max: int) -> np.ndarray:
    """Strictly increasing, finite times starting anywhere in [-50, 50] s."""
    n = draw(st.integers(n_min, n_max))
    t0 = draw(st.floats(-50.0, 50.0))
    steps = draw(st.lists(st.floats(1e-3, 1.0), min_size=n - 1, max_size=n - 1))
    return t0 + np.concatenate([[0.0], np.cumsum(steps)])


def unit_noise(draw, n: int) -> np.ndarray:
    return np.array(draw(st.lists(st.floats(-0.5, 0.5), min_size=n, max_size=n)))


def break_form(draw, kind: str, t: np.ndarray, values: dict[str, np.ndarray], name: str, min_rows: int):
    """``(t, values)`` broken by ``kind`` (one of :data:`FORM_BREAKS`)."""
    t, values = t.copy(), {k: v.copy() for k, v in values.items()}
    i = draw(st.integers(1, len(t) - 1))
    if kind == "nan_time":
        t[i] = math.nan
        values = {k: np.where(np.arange(len(t)) == i, 99.0, v) for k, v in values.items()}  # never checked before
    elif kind == "inf_time":
        t[i] = draw(st.sampled_from([math.inf, -math.inf]))
    elif kind == "duplicate_time":
        t[i] = t[i - 1]
    elif kind == "swapped_time":
        t[i - 1], t[i] = t[i], t[i - 1]
    elif kind == "signal_short":
        values[name] = values[name][:-1]
    elif kind == "signal_long":
        values[name] = np.append(values[name], values[name][-1])
    elif kind == "few_rows":                # the last rows: those that would pass a check of the final row
        k = draw(st.integers(0, min_rows - 1))
        t, values = t[len(t) - k:], {n: v[len(v) - k:] for n, v in values.items()}
    return t, values


# -- assert_exponential ---------------------------------------------------------------------

@st.composite
def decays(draw, tail: bool = False):
    """``(t, s, rate, rel_tol, floor)``: an exponential from ``t[0]`` with noise <= rel_tol / 2; at least
    rows 0, 1, 2 above the floor (the decay rate is at most 0.9 ln(1/floor) / (t[2] - t[0])), and for
    some decays (every one if ``tail``) a tail of rows 1 s apart after the envelope crossed the floor."""
    t = draw(times(3, 120))
    s0 = draw(st.floats(1e-3, 1e3)) * draw(st.sampled_from([1.0, -1.0]))
    rel_tol = draw(st.floats(1e-9, 0.1))
    floor = draw(st.floats(1e-12, 0.5))
    u = draw(st.floats(0.01 if tail else 0.0, 1.0))
    if tail or draw(st.booleans()):
        rate = u * 0.9 * -math.log(floor) / (t[2] - t[0])        # >= 3e-3 when u >= 0.01
        if rate > 1e-3:
            crossing = max(t[-1], t[0] + math.log(1.0 / floor) / rate)
            t = np.concatenate([t, crossing + np.arange(1.0, draw(st.integers(1 if tail else 0, 5)) + 1.0)])
    else:                                   # growth, at most e^5 over the run
        rate = -u * 5.0 / (t[-1] - t[0])
    env = s0 * np.exp(-rate * (t - t[0]))
    noise = unit_noise(draw, len(t)) * rel_tol
    noise[0] = 0.0                          # the anchor itself
    return t, env * (1.0 + noise), rate, rel_tol, floor


@FAST
@given(decays(), st.sampled_from(["pair", "mapping", "result"]))
def test_exponential_passes_an_exact_decay_with_noise_below_the_tolerance(case, kind):
    t, s, rate, rel_tol, floor = case
    obj = {"pair": (t, {"V": s}), "mapping": {"time": t, "V": s},
           "result": SimulationResult(("time", "V"), np.column_stack([t, s]))}[kind]
    assert_exponential(obj, "V", rate=rate, rel_tol=rel_tol, floor=floor)


@FAST
@given(decays(), st.sampled_from(("off", "sign", "nan_value", "inf_value", "min_points") + FORM_BREAKS),
       st.data())
def test_exponential_fails_on_data_that_breaks_the_claim(case, kind, data):
    t, s, rate, rel_tol, floor = case
    env = s[0] * np.exp(-rate * (t - t[0]))
    above = np.flatnonzero(np.abs(env) > floor * abs(s[0]))
    below = np.flatnonzero(np.abs(env) <= floor * abs(s[0]))
    min_points = 3
    if kind in ("off", "sign", "nan_value", "inf_value"):
        i = data.draw(st.sampled_from(above[1:].tolist()))
        s[i] = {"off": env[i] * (1.0 + data.draw(st.sampled_from([1.0, -1.0])) * data.draw(st.floats(1.5, 9.0)) * rel_tol),
                "sign": -env[i], "nan_value": math.nan, "inf_value": math.inf}[kind]
    elif kind == "min_points":
        min_points = above.size + 1         # the data pass with min_points = above.size
        assert_exponential((t, {"V": s}), "V", rate=rate, rel_tol=rel_tol, floor=floor, min_points=above.size)
    else:
        t, values = break_form(data.draw, kind, t, {"V": s}, "V", 3)
        s = values["V"]
    with pytest.raises(CheckFailed):
        assert_exponential((t, {"V": s}), "V", rate=rate, rel_tol=rel_tol, floor=floor, min_points=min_points)


@FAST
@given(decays(tail=True), st.data())
def test_exponential_fails_when_the_signal_rises_after_the_envelope_fell_below_the_floor(case, data):
    """Below the floor the relative check stops; a value 1.5x to 100x the floor there (either sign) fails."""
    t, s, rate, rel_tol, floor = case
    env = s[0] * np.exp(-rate * (t - t[0]))
    below = np.flatnonzero(np.abs(env) <= floor * abs(s[0]))
    assert below.size > 0
    assert_exponential((t, {"V": s}), "V", rate=rate, rel_tol=rel_tol, floor=floor)
    s[data.draw(st.sampled_from(below.tolist()))] = data.draw(st.floats(1.5, 100.0)) * floor * abs(s[0]) \
        * data.draw(st.sampled_from([1.0, -1.0]))
    with pytest.raises(CheckFailed, match="does not stay below the floor"):
        assert_exponential((t, {"V": s}), "V", rate=rate, rel_tol=rel_tol, floor=floor)


@FAST
@given(times(3, 80), st.data())
def test_exponential_fails_with_a_huge_rate_on_random_data(t, data):
    """Rate 1e6 on random data: the envelope is below any floor after the first sample (the steps are
    >= 1 ms), so nothing but the anchor would be compared -- it fails for checking too few points."""
    s = np.array(data.draw(st.lists(st.floats(0.1, 10.0), min_size=len(t), max_size=len(t))))
    with pytest.raises(CheckFailed, match=r"checked 1 of \d+ points of 'V', it needs at least 3"):
        assert_exponential((t, {"V": s}), "V", rate=1e6, rel_tol=1e-3)


@pytest.mark.parametrize("kwargs, match", [
    ({"rate": math.nan}, "rate must be a finite number, got nan"),
    ({"rate": math.inf}, "rate must be a finite number"),
    ({"rate": -math.inf}, "rate must be a finite number"),
    ({"rate": "2"}, "rate must be a finite number"),
    ({"rel_tol": math.nan}, "rel_tol must be a finite number >= 0"),
    ({"rel_tol": math.inf}, "rel_tol must be a finite number >= 0"),
    ({"rel_tol": -1e-3}, "rel_tol must be a finite number >= 0"),
    ({"floor": 1.0}, r"floor must be a finite number in \[0, 1\)"),
    ({"floor": 1.5}, r"floor must be a finite number in \[0, 1\)"),
    ({"floor": math.inf}, "floor must be a finite number"),
    ({"floor": math.nan}, "floor must be a finite number"),
    ({"floor": -1e-9}, "floor must be a finite number"),
    ({"min_points": 1}, "min_points must be an integer >= 2"),
    ({"min_points": 2.5}, "min_points must be an integer >= 2"),
    ({"min_points": True}, "min_points must be an integer >= 2"),
])
def test_exponential_refuses_arguments_that_make_the_check_meaningless(kwargs, match):
    t = np.linspace(0.0, 5.0, 51)
    args = {"rate": 2.0} | kwargs
    with pytest.raises(BadCheckArgument, match=match) as info:
        assert_exponential((t, {"V": np.exp(-2.0 * t)}), "V", **args)
    assert isinstance(info.value, ValueError) and not isinstance(info.value, AssertionError)


def test_exponential_is_anchored_at_the_first_sample_not_at_t_0():
    """A record starting at t = 5 s: the exponential runs from s(5), so e^(-2 (t - 5)) passes and the
    same numbers read as e^(-2 t) from t = 0 (a factor e^10 off) would not."""
    t = np.linspace(5.0, 15.0, 1001)
    V = 3.0 * np.exp(-2.0 * (t - 5.0))
    assert_exponential((t, {"V": V}), "V", rate=2.0, rel_tol=1e-12)
    with pytest.raises(CheckFailed, match=r"'V' is not 3·exp\(-2.02 \(t - 5\)\) within rel_tol 0.001"):
        assert_exponential((t, {"V": V}), "V", rate=2.02, rel_tol=1e-3)


def test_exponential_issue_cases():
    """The cases of issue 26 that passed: floor 1, a one-row result, NaN times after t0."""
    t = np.linspace(0.0, 1.0, 11)
    V = np.exp(-t)
    with pytest.raises(BadCheckArgument):
        assert_exponential((t, {"V": V}), "V", rate=1.0, floor=1.0)
    with pytest.raises(CheckFailed, match="assert_exponential needs at least 3 rows of the result, it has 1"):
        assert_exponential((t[:1], {"V": V[:1]}), "V", rate=1.0)
    t_nan = t.copy()
    t_nan[1:] = math.nan
    with pytest.raises(CheckFailed, match=r"the result's time is not finite at 10 row\(s\), first at row 1"):
        assert_exponential((t_nan, {"V": V}), "V", rate=1.0)
    # below the floor the signal may not grow back
    V_back = V.copy()
    V_back[-1] = 1.0
    with pytest.raises(CheckFailed, match=r"does not stay below the floor: 1 of 4 points .* exceed 0.5005, first at t=1 s"):
        assert_exponential((t, {"V": V_back}), "V", rate=1.0, floor=0.5)   # e^-t <= 0.5 from t = 0.7 s


# -- assert_converges -----------------------------------------------------------------------

@st.composite
def runs(draw):
    """``(t, x, y, theta, setpoint, position_tol, heading_tol)``: random rows, the last within half the
    tolerances of a setpoint 1 m or more from the origin (so the origin as setpoint would fail)."""
    t = draw(times(2, 40))
    sp = (draw(st.floats(-5.0, 5.0)), draw(st.floats(-5.0, 5.0)), draw(st.floats(-3.0, 3.0)))
    assume(math.hypot(sp[0], sp[1]) >= 1.0)
    ptol, htol = draw(st.floats(1e-4, 0.1)), draw(st.floats(1e-4, 0.1))
    n = len(t)
    pose = [np.array(draw(st.lists(st.floats(-10.0, 10.0), min_size=n, max_size=n))) for _ in range(3)]
    r, phi = draw(st.floats(0.0, 0.5)) * ptol, draw(st.floats(-math.pi, math.pi))
    pose[0][-1] = sp[0] + r * math.cos(phi)
    pose[1][-1] = sp[1] + r * math.sin(phi)
    pose[2][-1] = sp[2] + draw(st.floats(-0.5, 0.5)) * htol
    return t, *pose, sp, ptol, htol


def _saved(folder: Path, t, x, y, th, sp) -> tuple[SimulationResult, Path]:
    res = SimulationResult(("time", "x", "y", "theta"), np.column_stack([t, x, y, th]), {"setpoint": list(sp)})
    return res, res.save(folder, plots=False)["csv"]


@FILES
@given(runs())
def test_converges_passes_a_converged_run_read_back_with_its_own_setpoint(case):
    t, x, y, th, sp, ptol, htol = case
    with tempfile.TemporaryDirectory() as tmp:
        res, csv = _saved(Path(tmp) / "run", t, x, y, th, sp)
        assert_converges(res, ptol, htol)
        assert_converges(csv, ptol, htol)                  # the setpoint of summary.json beside result.csv
        assert_converges(str(csv), position_tol=ptol, heading_tol=htol)
        bare = SimulationResult.from_csv(csv)              # rows only: the setpoint must be said
        with pytest.raises(BadCheckArgument, match=r"does not carry the run's setpoint: give it as setpoint="):
            assert_converges(bare, ptol, htol)
        assert_converges(bare, ptol, htol, setpoint=sp)
    with pytest.raises(BadCheckArgument, match="does not carry the run's setpoint"):
        assert_converges({"time": t, "x": x, "y": y, "theta": th}, ptol, htol)
    assert_converges({"time": t, "x": x, "y": y, "theta": th}, ptol, htol, setpoint=sp)


@FAST
@given(runs(), st.sampled_from(("far", "heading", "nan_pose", "inf_pose") + FORM_BREAKS), st.data())
def test_converges_fails_on_a_run_that_does_not_reach_its_setpoint(case, kind, data):
    t, x, y, th, sp, ptol, htol = case
    values = {"x": x, "y": y, "theta": th}
    if kind == "far":
        r, phi = data.draw(st.floats(1.5, 100.0)) * ptol, data.draw(st.floats(-math.pi, math.pi))
        x[-1], y[-1] = sp[0] + r * math.cos(phi), sp[1] + r * math.sin(phi)
    elif kind == "heading":                 # either sign: a negative heading error fails like a positive one
        th[-1] = sp[2] + data.draw(st.sampled_from([1.0, -1.0])) * data.draw(st.floats(1.5, 50.0)) * htol
    elif kind in ("nan_pose", "inf_pose"):
        values[data.draw(st.sampled_from(["x", "y", "theta"]))][-1] = math.nan if kind == "nan_pose" else -math.inf
    else:
        t, values = break_form(data.draw, kind, t, values, data.draw(st.sampled_from(["x", "y", "theta"])), 2)
    with pytest.raises(CheckFailed):
        assert_converges({"time": t, **values}, ptol, htol, setpoint=sp)
    if kind in ("far", "heading", "nan_pose", "inf_pose"):     # and as read back from its files
        with tempfile.TemporaryDirectory() as tmp:
            _, csv = _saved(Path(tmp) / "run", t, x, y, th, sp)
            with pytest.raises(CheckFailed, match=f"does not reach the setpoint \\({sp[0]:g}, {sp[1]:g}, {sp[2]:g}\\)"):
                assert_converges(csv, ptol, htol)


def test_converges_issue_cases(tmp_path):
    """Issue 26: a run that ended 1.42 m from (1, 1, 0) passed when read from its CSV (against the
    origin); time with 3 rows and x with 2 passed; with unsorted time the last element was taken."""
    t = np.array([0.0, 1.0, 2.0])
    x, y, th = np.array([2.0, 1.0, 0.0]), np.array([2.0, 1.0, 0.0]), np.zeros(3)
    res = SimulationResult(("time", "x", "y", "theta"), np.column_stack([t, x, y, th]), {"setpoint": [1.0, 1.0, 0.0]})
    csv = res.save(tmp_path / "run", plots=False)["csv"]
    with pytest.raises(CheckFailed, match=r"does not reach the setpoint \(1, 1, 0\) by t=2 s: position error 1.414 m"):
        assert_converges(csv)
    with pytest.raises(CheckFailed, match="does not reach the setpoint"):
        assert_converges(SimulationResult.from_csv(csv, json.loads((tmp_path / "run" / "summary.json").read_text())["meta"]))
    with pytest.raises(CheckFailed, match=r"the result's 'x' has 2 values for 3 times"):
        assert_converges({"time": t, "x": x[:2], "y": y, "theta": th}, setpoint=(0, 0, 0))
    with pytest.raises(CheckFailed, match=r"the result's time does not increase: row 2 has t = 1 s after t = 2 s"):
        assert_converges({"time": np.array([0.0, 2.0, 1.0]), "x": x, "y": y, "theta": th}, setpoint=(0, 0, 0))


def test_converges_fails_on_a_negative_heading_error_and_a_nan_position():
    t = np.array([0.0, 10.0])
    pose = {"x": np.array([1.0, 0.5]), "y": np.array([1.0, -0.5]), "theta": np.array([0.0, -0.1])}
    with pytest.raises(CheckFailed, match=r"heading error -0.1 rad \(-5.73°\) > heading_tol 0.0174533 rad"):
        assert_converges({"time": t, **pose}, setpoint=(0.5, -0.5, 0.0))
    pose["theta"][-1], pose["x"][-1] = 0.0, math.nan
    with pytest.raises(CheckFailed, match="position error nan m > position_tol 0.01 m"):
        assert_converges({"time": t, **pose}, setpoint=(0.5, -0.5, 0.0))


def test_converges_uses_only_the_summary_of_that_very_file(tmp_path):
    """A summary.json that does not list the CSV, or counts other rows, is not the run's: the
    setpoint must then be given (never the origin assumed)."""
    t = np.linspace(0.0, 1.0, 5)
    res = SimulationResult(("time", "x", "y", "theta"), np.column_stack([t, t, t, 0 * t]), {"setpoint": [1.0, 1.0, 0.0]})
    csv = res.save(tmp_path / "run", plots=False)["csv"]
    assert_converges(csv)
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    for change in ({"rows": 4}, {"files": ["summary.json"]}, {"meta": None}):
        (tmp_path / "run" / "summary.json").write_text(json.dumps(summary | change))
        with pytest.raises(BadCheckArgument, match="with no summary.json of that file beside it"):
            assert_converges(csv)
        assert_converges(csv, setpoint=(1, 1, 0))
    (tmp_path / "run" / "summary.json").write_text("{not json")
    with pytest.raises(BadCheckArgument, match="does not carry the run's setpoint"):
        assert_converges(csv)


@pytest.mark.parametrize("kwargs, match", [
    ({"position_tol": math.nan}, "position_tol must be a finite number >= 0"),
    ({"position_tol": math.inf}, "position_tol must be a finite number >= 0"),
    ({"position_tol": -0.01}, "position_tol must be a finite number >= 0"),
    ({"position_tol": None}, "position_tol must be a finite number >= 0"),
    ({"heading_tol": math.inf}, "heading_tol must be a finite number >= 0"),
    ({"heading_tol": math.nan}, "heading_tol must be a finite number >= 0"),
    ({"setpoint": (math.nan, 0.0, 0.0)}, r"setpoint must be three finite numbers"),
    ({"setpoint": (1.0, 2.0)}, r"setpoint must be three finite numbers"),
    ({"setpoint": "000"}, r"setpoint must be three finite numbers"),
    ({"min_points": 0}, "min_points must be an integer >= 1"),
])
def test_converges_refuses_arguments_that_make_the_check_meaningless(kwargs, match):
    t = np.array([0.0, 1.0])
    z = np.zeros(2)
    with pytest.raises(BadCheckArgument, match=match):
        assert_converges({"time": t, "x": z, "y": z, "theta": z}, **({"setpoint": (0, 0, 0)} | kwargs))


def test_converges_says_the_meta_setpoint_is_malformed():
    res = SimulationResult(("time", "x", "y", "theta"), np.zeros((2, 4)) + [[0, 0, 0, 0], [1, 0, 0, 0]],
                           {"setpoint": [None, 0.0, 0.0]})   # summary.json writes a NaN as null
    with pytest.raises(BadCheckArgument, match=r"the result's meta\['setpoint'\] must be three finite numbers"):
        assert_converges(res)


# -- assert_in_tube -------------------------------------------------------------------------

@st.composite
def tubes(draw):
    """``(t, y, tr, yr, rel_tol, abs_tol, w)``: a reference, and a result covering its span (both
    ends and interior times) equal to its linear interpolation plus at most w / 2, w the tube's
    half-width ``max(abs_tol, rel_tol * range)`` (``rel_tol * |y0|`` for a constant reference)."""
    tr = draw(times(2, 60))
    yr = np.array(draw(st.lists(st.floats(-100.0, 100.0), min_size=len(tr), max_size=len(tr))))
    rel_tol, abs_tol = draw(st.floats(1e-6, 0.1)), draw(st.floats(1e-9, 1e-3))
    span = float(np.ptp(yr))
    w = max(abs_tol, rel_tol * (span if span > 0 else abs(float(yr[0]))))
    inner = np.array(draw(st.lists(st.floats(0.0, 1.0), max_size=60)))
    t = np.unique(np.concatenate([tr[[0, -1]], tr[0] + inner * (tr[-1] - tr[0])]))
    t = t[(t >= tr[0]) & (t <= tr[-1])]
    y = np.interp(t, tr, yr) + unit_noise(draw, len(t)) * w
    return t, y, tr, yr, rel_tol, abs_tol, w


@FAST
@given(tubes(), st.sampled_from(["pair", "mapping", "result"]))
def test_in_tube_passes_a_result_inside_the_tube(case, kind):
    t, y, tr, yr, rel_tol, abs_tol, _ = case
    obj = {"pair": (t, {"y": y}), "mapping": {"time": t, "y": y},
           "result": SimulationResult(("time", "y"), np.column_stack([t, y]))}[kind]
    assert_in_tube(obj, (tr, {"y": yr}), rel_tol=rel_tol, abs_tol=abs_tol)


@FAST
@given(tubes(), st.sampled_from(("off", "nan_value", "inf_value", "after", "before", "cut_short", "no_point",
                                 "min_points", "reference_nan") + FORM_BREAKS), st.data())
def test_in_tube_fails_on_a_result_outside_the_tube_or_the_span(case, kind, data):
    t, y, tr, yr, rel_tol, abs_tol, w = case
    allow = False
    min_points = 2
    if kind == "off":
        i = data.draw(st.integers(0, len(t) - 1))
        y[i] = np.interp(t[i], tr, yr) + data.draw(st.sampled_from([1.0, -1.0])) * data.draw(st.floats(1.5, 100.0)) * w
    elif kind in ("nan_value", "inf_value"):
        y[data.draw(st.integers(0, len(t) - 1))] = math.nan if kind == "nan_value" else math.inf
    elif kind == "after":                   # the issue's 1e9 after the reference ends
        t, y = np.append(t, max(1e9, tr[-1] + 1.0)), np.append(y, 1e9)
    elif kind == "before":
        t, y = np.insert(t, 0, tr[0] - data.draw(st.floats(1e-3, 100.0))), np.insert(y, 0, yr[0])
    elif kind == "cut_short":               # every row inside the tube and the span, but the result stops early
        t = tr[0] + np.linspace(0.0, data.draw(st.floats(0.05, 0.9)), data.draw(st.integers(2, 30))) * (tr[-1] - tr[0])
        y = np.interp(t, tr, yr)
    elif kind == "no_point":                # every row after the reference: nothing to compare, even when allowed
        t, allow = t + (tr[-1] - tr[0]) + 1.0, data.draw(st.booleans())
    elif kind == "min_points":
        min_points = len(t) + 1
        assert_in_tube((t, {"y": y}), (tr, {"y": yr}), rel_tol=rel_tol, abs_tol=abs_tol, min_points=len(t))
    elif kind == "reference_nan":
        yr = yr.copy()
        yr[data.draw(st.integers(0, len(yr) - 1))] = math.nan
    else:
        assume(len(t) >= 2)
        t, values = break_form(data.draw, kind, t, {"y": y}, "y", 2)
        y = values["y"]
    with pytest.raises(CheckFailed):
        assert_in_tube((t, {"y": y}), (tr, {"y": yr}), rel_tol=rel_tol, abs_tol=abs_tol, min_points=min_points,
                       allow_outside_span=allow)


@FAST
@given(tubes(), st.lists(st.tuples(st.booleans(), st.floats(1e-3, 1e9)), min_size=1, max_size=5),
       st.floats(-1e9, 1e9))
def test_in_tube_fails_on_rows_outside_the_reference_span_unless_told(case, extra, value):
    """Rows before the reference starts or after it ends (of any value) cannot be checked: they fail,
    and with ``allow_outside_span=True`` they are left out and the rest passes."""
    t, y, tr, yr, rel_tol, abs_tol, _ = case
    before = sorted({tr[0] - d for late, d in extra if not late})
    after = sorted({tr[-1] + d for late, d in extra if late})
    t2 = np.concatenate([before, t, after])
    y2 = np.concatenate([np.full(len(before), value), y, np.full(len(after), value)])
    with pytest.raises(CheckFailed, match=f"{len(before) + len(after)} of {t2.size} rows of the result lie outside"):
        assert_in_tube((t2, {"y": y2}), (tr, {"y": yr}), rel_tol=rel_tol, abs_tol=abs_tol)
    assert_in_tube((t2, {"y": y2}), (tr, {"y": yr}), rel_tol=rel_tol, abs_tol=abs_tol, allow_outside_span=True)


def test_in_tube_issue_cases():
    """Issue 26: result rows with NaN time (values 99 in a ±0.002 tube) and a row after the
    reference ends (1e9) passed; a cut-short result and one with no point in the span must fail."""
    T = np.linspace(0.0, 10.0, 101)
    ref = (T, {"y": np.sin(T)})                      # range 2, rel_tol 1e-3: tube ±0.002
    t = np.append(T, [math.nan, math.nan])
    y = np.append(np.sin(T), [99.0, 99.0])
    with pytest.raises(CheckFailed, match=r"the result's time is not finite at 2 row\(s\), first at row 101"):
        assert_in_tube((t, {"y": y}), ref)
    t, y = np.append(T, 1e9), np.append(np.sin(T), 1e9)
    with pytest.raises(CheckFailed, match=r"1 of 102 rows of the result lie outside the reference's time span "
                                          r"\[0, 10\] s, first at row 101 \(t=1e\+09 s\)"):
        assert_in_tube((t, {"y": y}), ref)
    assert_in_tube((t, {"y": y}), ref, allow_outside_span=True)       # told otherwise: that row unchecked
    with pytest.raises(CheckFailed, match=r"'y': the result ends at t=5 s, the reference at 10 s"):
        assert_in_tube((T[:51], {"y": np.sin(T[:51])}), ref)
    with pytest.raises(CheckFailed, match="no result point inside the reference's time span"):
        assert_in_tube((T + 20.0, {"y": np.sin(T)}), ref, allow_outside_span=True)
    with pytest.raises(CheckFailed, match=r"'y': only 1 point\(s\) checked inside the reference's span, min_points is 2"):
        assert_in_tube((T + 10.0, {"y": np.sin(T)}), ref, allow_outside_span=True, time_tol=1.0)


@pytest.mark.parametrize("kwargs, match", [
    ({"rel_tol": math.nan}, "rel_tol must be a finite number >= 0"),
    ({"rel_tol": math.inf}, "rel_tol must be a finite number >= 0"),
    ({"abs_tol": math.inf}, "abs_tol must be a finite number >= 0"),
    ({"abs_tol": -1.0}, "abs_tol must be a finite number >= 0"),
    ({"time_tol": math.nan}, "time_tol must be a finite number >= 0"),
    ({"min_points": 0}, "min_points must be an integer >= 1"),
])
def test_in_tube_refuses_arguments_that_make_the_check_meaningless(kwargs, match):
    T = np.linspace(0.0, 1.0, 11)
    with pytest.raises(BadCheckArgument, match=match):
        assert_in_tube((T, {"y": T}), (T, {"y": T}), **kwargs)


@pytest.mark.parametrize("ref_time", [np.array([0.0, math.nan, 1.0]), np.array([0.0]), np.array([0.0, math.inf, 1.0])])
def test_in_tube_refuses_a_reference_time_that_is_not_finite_or_too_short(ref_time):
    with pytest.raises(BadCheckArgument, match="the reference's time must be finite with at least 2 rows"):
        assert_in_tube((np.array([0.0, 1.0]), {"y": np.zeros(2)}), (ref_time, {"y": np.zeros(ref_time.size)}))
