"""``compare --rule fmpy`` / ``compare_signals(rule="fmpy")``: fmpy's ``validate_signal`` band as an option.

The reference implementation is fmpy's own function (``fmpy.util.validate_signal``, called here
directly with its documented arguments): the option must give its verdict point for point, plus the
two checks the project adds (NaN/Inf outside, the result covering the reference's span). The cases
where the two rules disagree come from how fmpy builds its band (on a 1000-point resampled grid).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from fmpy.util import validate_signal

from orchestrate.cli.compare import cli_compare
from orchestrate.results.compare import FMPY_REL_TOL, FMPY_TIME_TOL, CompareError, compare_signals
from orchestrate.results.reference_io import write_cross_check_csv
from orchestrate.results.result import SimulationResult
from orchestrate.testing import BadCheckArgument, CheckFailed, assert_in_tube

T_REF = np.linspace(0.0, 10.0, 20001)


def spiked() -> np.ndarray:
    """sin with a spike 4 ms wide: between two points of fmpy's 10 ms grid, so its band never sees it."""
    return np.sin(T_REF) + 0.8 * (np.abs(T_REF - 5.0012) < 0.002)


def fmpy_outside(t, y, tr, yr) -> np.ndarray:
    """fmpy's verdict with its own defaults (num=1000, dx=20, dy=0.1)."""
    return validate_signal(t, y, tr.copy(), yr)[3]


def test_the_verdict_is_fmpys_own_point_for_point():
    """Random result points around a rough reference: the outside mask is fmpy's with its defaults, so the
    mapping dy = rel_tol, dx = round(2 time_tol 1000) reproduces num=1000, dx=20, dy=0.1 exactly."""
    rng = np.random.default_rng(3)
    tr = np.linspace(0, 10, 3001)
    yr = np.sin(tr) + 0.3 * np.sign(np.sin(3 * tr))
    t = np.sort(rng.uniform(0.001, 9.999, 800))
    y = np.interp(t, tr, yr) + 0.25 * rng.standard_normal(t.size)
    s = compare_signals(t, {"a": y}, tr, {"a": yr}, rel_tol=FMPY_REL_TOL, time_tol=FMPY_TIME_TOL, rule="fmpy").signals[0]
    expected = fmpy_outside(t, y, tr, yr)
    assert 0 < expected.sum() < t.size          # partly outside: the comparison can tell masks apart
    np.testing.assert_array_equal(s.outside_mask, expected)
    assert s.outside == int(expected.sum()) and not s.passed


def test_the_rules_disagree_on_a_feature_narrower_than_fmpys_grid():
    """The result is the reference itself: the tube holds it (any tolerance); fmpy's band, built on its
    resampled grid, lost the spike and rejects the points on it."""
    y = spiked()
    tube = compare_signals(T_REF, {"y": y}, T_REF, {"y": y}, rel_tol=FMPY_REL_TOL, time_tol=FMPY_TIME_TOL)
    band = compare_signals(T_REF, {"y": y}, T_REF, {"y": y}, rel_tol=FMPY_REL_TOL, time_tol=FMPY_TIME_TOL, rule="fmpy")
    assert tube.passed and tube.signals[0].outside == 0
    s = band.signals[0]
    assert not band.passed and s.outside == int(fmpy_outside(T_REF, y, T_REF, y).sum()) > 0
    assert abs(s.first_failure_time - 5.0012) <= 0.002 and "fmpy's band" in s.reason
    assert "fmpy's validate_signal band" in band.summary_line()


def test_a_passing_signal_names_the_rule_it_passed():
    """A result that is its reference passes both rules, each saying which band it stayed in."""
    y = np.sin(T_REF)
    reasons = {rule: compare_signals(T_REF, {"y": y}, T_REF, {"y": y}, rel_tol=FMPY_REL_TOL, time_tol=FMPY_TIME_TOL,
                                     rule=rule).signals[0] for rule in ("tube", "fmpy")}
    assert all(s.passed for s in reasons.values())
    assert (reasons["tube"].reason, reasons["fmpy"].reason) == ("inside the tube", "inside fmpy's band")


def test_both_rules_fail_an_offset_result():
    """0.5 above sin (range 2): beyond the tube's 0.02 and fmpy's 0.2 everywhere."""
    t = np.linspace(0, 10, 501)
    for rule in ("tube", "fmpy"):
        rep = compare_signals(t, {"y": np.sin(t) + 0.5}, T_REF, {"y": np.sin(T_REF)}, rel_tol=FMPY_REL_TOL,
                              time_tol=FMPY_TIME_TOL, rule=rule)
        s = rep.signals[0]
        assert not rep.passed and s.outside == s.checked > 0, rule


def test_nan_and_a_short_result_fail_though_fmpy_alone_passes_them():
    """fmpy's comparisons count a NaN inside and it ignores where the result stops; the option adds both."""
    t = np.linspace(0, 10, 501)
    y = np.sin(t)
    y[100] = np.nan
    assert not fmpy_outside(t, y, T_REF, np.sin(T_REF)).any()
    s = compare_signals(t, {"y": y}, T_REF, {"y": np.sin(T_REF)}, rel_tol=0.1, time_tol=0.01, rule="fmpy").signals[0]
    assert not s.passed and s.outside == 1 and s.first_failure_time == pytest.approx(2.0)
    half = t[t <= 5.0]
    assert not fmpy_outside(half, np.sin(half), T_REF, np.sin(T_REF)).any()
    s = compare_signals(half, {"y": np.sin(half)}, T_REF, {"y": np.sin(T_REF)}, rel_tol=0.1, time_tol=0.01,
                        rule="fmpy").signals[0]
    assert not s.passed and s.outside == 0 and "the result ends at t=5" in s.reason


def test_one_row_empty_and_unknown_rule():
    one = compare_signals(np.array([5.0]), {"y": np.array([np.sin(5.0)])}, T_REF, {"y": np.sin(T_REF)}, rule="fmpy")
    assert not one.passed                         # one point covers no span
    with pytest.raises(CompareError, match="non-empty"):
        compare_signals(np.array([]), {"y": np.array([])}, T_REF, {"y": np.sin(T_REF)}, rule="fmpy")
    with pytest.raises(CompareError, match="unknown comparison rule 'csv-compare'"):
        compare_signals(T_REF, {"y": np.sin(T_REF)}, T_REF, {"y": np.sin(T_REF)}, rule="csv-compare")


def test_cli_rule_option(tmp_path, capsys):
    """Default unchanged (the tube, its tolerances, no "rule" key); --rule fmpy takes fmpy's defaults."""
    ref = write_cross_check_csv(tmp_path / "ref.csv", T_REF, {"y": spiked()})
    same = SimulationResult(("time", "y"), np.column_stack([T_REF, spiked()])).to_csv(tmp_path / "same.csv")
    assert cli_compare([str(same), str(ref), "--out", str(tmp_path / "a"), "--no-plots"]) == 0
    assert "rule" not in json.loads((tmp_path / "a" / "compare.json").read_text())
    assert cli_compare([str(same), str(ref), "--rule", "fmpy", "--out", str(tmp_path / "b"), "--no-plots"]) == 1
    record = json.loads((tmp_path / "b" / "compare.json").read_text())
    assert record["rule"] == "fmpy" and record["tolerances"]["rel_tol"] == FMPY_REL_TOL
    t = np.linspace(0, 10, 501)             # 0.05 off sin: outside the tube's 0.02, inside fmpy's 0.2
    off = SimulationResult(("time", "y"), np.column_stack([t, np.sin(t) + 0.05])).to_csv(tmp_path / "off.csv")
    sine = write_cross_check_csv(tmp_path / "sine.csv", T_REF, {"y": np.sin(T_REF)})
    assert cli_compare([str(off), str(sine)]) == 1
    assert cli_compare([str(off), str(sine), "--rule", "fmpy"]) == 0
    assert cli_compare([str(off), str(sine), "--rule", "fmpy", "--tol", "0.01"]) == 1
    capsys.readouterr()
    assert cli_compare([str(off), str(sine), "--rule", "fmpy", "--abs-tol", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--abs-tol applies to --rule tube only" in err


def test_assert_in_tube_takes_the_rule():
    y = spiked()
    assert_in_tube((T_REF, {"y": y}), (T_REF, {"y": y}), rel_tol=0.1, time_tol=0.01)
    with pytest.raises(CheckFailed, match="fmpy rule"):
        assert_in_tube((T_REF, {"y": y}), (T_REF, {"y": y}), rel_tol=0.1, time_tol=0.01, rule="fmpy")
    with pytest.raises(BadCheckArgument, match="rule must be one of"):
        assert_in_tube((T_REF, {"y": y}), (T_REF, {"y": y}), rule="csv")


def test_a_result_equal_to_the_reference_passes_on_its_own_coarse_grid():
    """fmpy leaves its band's end instants unchecked; they still count as covered. A result identical to a
    101-sample reference, at a time_tol whose band reach (2 of 1000 steps) is below the 0.01 s sampling,
    must pass; it failed ("the result ends at t=0.99 s") when coverage was taken from the checked points."""
    tr = np.linspace(0.0, 1.0, 101)
    for tt in (0.002, 0.01):
        s = compare_signals(tr, {"y": np.sin(tr)}, tr, {"y": np.sin(tr)}, rel_tol=0.01, time_tol=tt,
                            rule="fmpy").signals[0]
        assert s.passed, (tt, s.reason)
    ends = np.array([0.0, 1.0])            # only the two unchecked instants: nothing checked, so it fails
    s = compare_signals(ends, {"y": np.sin(ends)}, tr, {"y": np.sin(tr)}, rule="fmpy").signals[0]
    assert not s.passed and s.checked == 0 and "no result point" in s.reason


def test_a_nan_at_the_bands_unchecked_end_instants_still_fails():
    """The module promises a NaN/Inf is always outside; fmpy's band does not check its first and last instant."""
    tr = np.linspace(0.0, 1.0, 101)
    for k, bad in ((0, np.nan), (-1, np.inf)):
        y = np.sin(tr)
        y[k] = bad
        s = compare_signals(tr, {"y": y}, tr, {"y": np.sin(tr)}, rel_tol=FMPY_REL_TOL, time_tol=FMPY_TIME_TOL,
                            rule="fmpy").signals[0]
        assert not s.passed and s.outside == 1 and s.first_failure_time == tr[k], (k, s.reason)
