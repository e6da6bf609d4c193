"""compare_signals: the tolerance tube, verdicts, report files and the compare command."""

from __future__ import annotations

import json

import numpy as np
import pytest
from fmpy.util import validate_signal

from orchestrate.cli.compare import cli_compare
from orchestrate.results.compare import CompareError, compare_signals, reference_tube, write_report
from orchestrate.results.reference_io import write_cross_check_csv, write_dymola_mat
from orchestrate.results.result import SimulationResult

T_REF = np.linspace(0.0, 10.0, 1001)
Y_REF = np.sin(T_REF)  # range 2: with rel_tol = 0.01 the tube is +-0.02 high


def test_tube_equals_fmpy_validate_signal():
    """fmpy's tube (independent implementation): uniform 1000-sample grid, (2k+1)-sample min/max filter,
    w = dy * range. With a reference already on that grid the two tubes must coincide to rounding there.
    (Between grid points fmpy interpolates the limits linearly, ours are exact, so the verdicts are
    compared on result points that lie on the grid.)"""
    rng = np.random.default_rng(1)
    num, k, dy = 1000, 10, 0.05
    tr = np.linspace(0, 10, num)
    yr = np.sin(tr) + 0.3 * np.sign(np.sin(3 * tr)) + 0.05 * rng.standard_normal(num)
    t = tr[np.sort(rng.choice(np.arange(1, num - 1), 700, replace=False))]
    y = np.interp(t, tr, yr) + 0.2 * rng.standard_normal(700)
    t_band, y_min, y_max, fmpy_out = validate_signal(t, y, tr.copy(), yr, num=num, dx=2 * k + 1, dy=dy)
    tube = reference_tube(tr, yr, rel_tol=dy, abs_tol=0.0, time_tol=k / (num - 1))
    lo, hi = tube.bounds(t_band)
    np.testing.assert_allclose(lo, y_min, rtol=0, atol=1e-12)
    np.testing.assert_allclose(hi, y_max, rtol=0, atol=1e-12)
    s = compare_signals(t, {"a": y}, tr, {"a": yr}, rel_tol=dy, abs_tol=0.0, time_tol=k / (num - 1)).signals[0]
    assert 0 < s.outside < len(t)  # the data are meant to be partly outside
    np.testing.assert_array_equal(s.outside_mask, fmpy_out)


def test_identical_signals_pass():
    rep = compare_signals(T_REF, {"x": Y_REF, "y": np.zeros_like(T_REF)}, T_REF, {"x": Y_REF, "y": np.zeros_like(T_REF)})
    assert rep.passed and [s.name for s in rep.signals] == ["x", "y"]
    assert all(s.max_abs_deviation == 0 and s.outside == 0 for s in rep.signals)


def test_offset_inside_the_tube_passes_and_outside_fails():
    t = np.linspace(0, 10, 401)  # a coarser grid than the reference's
    inside = compare_signals(t, {"x": np.sin(t) + 0.015}, T_REF, {"x": Y_REF}, rel_tol=0.01, time_tol=0)
    assert inside.passed  # 0.015 < w = 0.01 * 2 = 0.02
    outside = compare_signals(t, {"x": np.sin(t) + 0.025}, T_REF, {"x": Y_REF}, rel_tol=0.01, time_tol=0)
    assert not outside.passed and outside.signals[0].outside == len(t)


def test_local_bump_fails_where_it_is():
    t = np.linspace(0, 10, 1001)
    y = np.sin(t) + np.where((t >= 4.0) & (t <= 4.2), 0.05, 0.0)
    s = compare_signals(t, {"x": y}, T_REF, {"x": Y_REF}, rel_tol=0.01).signals[0]
    assert not s.passed and s.outside == 21 and s.first_failure_time == pytest.approx(4.0)
    # Excess = bump - w - window widening; the window (+-0.02 s) widens the tube by ~0.02 s * |slope|,
    # least where |cos t| is smallest on [4, 4.2], i.e. at t = 4.2.
    assert s.max_excess == pytest.approx(0.05 - 0.02 - 0.02 * abs(np.cos(4.2)), abs=5e-4)


def test_time_window_absorbs_small_shifts_only():
    """Horizontal half-width dt = time_tol * 10 s = 0.02 s: a 0.01 s lag passes even with no vertical
    width, a 0.05 s lag does not. (1 - cos t is even, so the lagged value at t = 0 is a reference value.)"""
    kw = dict(rel_tol=0.0, abs_tol=0.0, time_tol=0.002)
    ref = {"x": 1 - np.cos(T_REF)}
    assert compare_signals(T_REF, {"x": 1 - np.cos(T_REF - 0.01)}, T_REF, ref, **kw).passed
    assert not compare_signals(T_REF, {"x": 1 - np.cos(T_REF - 0.05)}, T_REF, ref, **kw).passed


def test_event_in_reference_and_shifted_step():
    """A step at t = 5 stored as a repeated time point; a result stepping 0.01 s later is inside the
    0.02 s window, one stepping 0.1 s later is not."""
    tr = np.array([0.0, 5.0, 5.0, 10.0])
    yr = np.array([0.0, 0.0, 1.0, 1.0])
    t = np.linspace(0, 10, 2001)
    late = lambda d: (t >= 5.0 + d).astype(float)  # noqa: E731
    assert compare_signals(t, {"s": late(0.01)}, tr, {"s": yr}).passed
    s = compare_signals(t, {"s": late(0.1)}, tr, {"s": yr}).signals[0]
    assert not s.passed and 5.02 < s.first_failure_time < 5.03


def test_nan_is_always_outside():
    y = Y_REF.copy()
    y[500] = np.nan
    s = compare_signals(T_REF, {"x": y}, T_REF, {"x": Y_REF}, rel_tol=10.0).signals[0]
    assert not s.passed and s.outside == 1 and s.first_failure_time == pytest.approx(5.0)


def test_result_ending_early_fails():
    t = T_REF[T_REF <= 6.0]
    s = compare_signals(t, {"x": np.sin(t)}, T_REF, {"x": Y_REF}).signals[0]
    assert not s.passed and s.outside == 0 and "ends at t=6" in s.reason


def test_signal_mapping_and_unit_scale():
    """{result name: reference name}; a reference in degrees scaled to radians by ref_scale."""
    deg = np.degrees(Y_REF)
    rep = compare_signals(T_REF, {"theta": Y_REF}, T_REF, {"body.phi": deg}, signals={"theta": "body.phi"},
                          ref_scale={"body.phi": np.pi / 180})
    assert rep.passed and rep.signals[0].reference_name == "body.phi"
    assert not compare_signals(T_REF, {"theta": Y_REF}, T_REF, {"body.phi": deg}, signals={"theta": "body.phi"}).passed


@pytest.mark.parametrize("kwargs, cause", [
    (dict(signals=["nope"]), "the result has no signal 'nope'"),
    (dict(signals={"x": "nope"}), "the reference has no signal 'nope'"),
    (dict(signals=[]), "empty"),
    (dict(rel_tol=-1.0), "rel_tol must be"),
])
def test_bad_requests(kwargs, cause):
    with pytest.raises(CompareError, match=cause):
        compare_signals(T_REF, {"x": Y_REF}, T_REF, {"x": Y_REF}, **kwargs)


def test_nothing_shared():
    with pytest.raises(CompareError, match="share no signal"):
        compare_signals(T_REF, {"x": Y_REF}, T_REF, {"chassis.x": Y_REF})


def test_write_report_files(tmp_path):
    y = Y_REF + np.where(T_REF > 8, 0.1, 0.0)
    rep = compare_signals(T_REF, {"x": Y_REF, "u[1]": y}, T_REF, {"x": Y_REF, "u[1]": Y_REF, "extra": Y_REF})
    files = write_report(rep, tmp_path / "cmp")
    data = json.loads(files["json"].read_text())
    assert data["passed"] is False and data["reference_signals_not_compared"] == ["extra"]
    by_name = {s["name"]: s for s in data["signals"]}
    assert by_name["x"]["passed"] and not by_name["u[1]"]["passed"] and by_name["u[1]"]["points_outside"] == 200
    md = files["markdown"].read_text()
    assert "**FAIL**" in md and "(compare_u_1.png)" in md
    for key in ("png:x", "png:u[1]"):
        png = files[key].read_bytes()
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000


# -- the command ---------------------------------------------------------------------------------

@pytest.fixture
def result_csv(tmp_path):
    t = np.linspace(0, 10, 501)
    res = SimulationResult(("time", "x", "theta"), np.column_stack([t, np.cos(t), 0.1 * t]))
    return res.to_csv(tmp_path / "result.csv")


def test_cli_passes_on_csv_and_mat(tmp_path, result_csv, capsys):
    t = np.linspace(0, 10, 2001)
    write_cross_check_csv(tmp_path / "ref.csv", t, {"x": np.cos(t), "theta": 0.1 * t})
    assert cli_compare([str(result_csv), str(tmp_path / "ref.csv")]) == 0
    write_dymola_mat(tmp_path / "ref.mat", t, {"x": np.cos(t), "theta": 0.1 * t})
    assert cli_compare([str(result_csv), str(tmp_path / "ref.mat"), "--signals", "x", "--out", str(tmp_path / "o")]) == 0
    out = capsys.readouterr().out
    assert "PASS" in out and (tmp_path / "o" / "compare.md").is_file() and (tmp_path / "o" / "compare_x.png").is_file()


def test_cli_fails_outside_tube(tmp_path, result_csv, capsys):
    t = np.linspace(0, 10, 2001)
    write_cross_check_csv(tmp_path / "ref.csv", t, {"x": np.cos(t) + 0.1, "theta": 0.1 * t})
    assert cli_compare([str(result_csv), str(tmp_path / "ref.csv")]) == 1
    assert cli_compare([str(result_csv), str(tmp_path / "ref.csv"), "--signals", "theta"]) == 0
    assert cli_compare([str(result_csv), str(tmp_path / "ref.csv"), "--tol", "0.2"]) == 0  # w = 0.2 * 2 = 0.4
    assert "FAIL" in capsys.readouterr().out


def test_cli_interface_maps_roles_and_units(tmp_path, result_csv):
    """An OpenModelica-style reference: names chassis.x and body.phi (in degrees) via an interface TOML."""
    t = np.linspace(0, 10, 2001)
    write_dymola_mat(tmp_path / "om_res.mat", t, {"chassis.x": np.cos(t), "body.phi": np.degrees(0.1 * t)})
    toml = tmp_path / "robot.toml"
    toml.write_text('plant = "kinematic"\n[inputs]\nv = "cmd.v"\nomega = "cmd.w"\n[outputs]\n'
                    'x = "chassis.x"\ny = "chassis.y"\ntheta = { name = "body.phi", unit = "deg" }\n')
    assert cli_compare([str(result_csv), str(tmp_path / "om_res.mat"), "--interface", str(toml)]) == 0
    assert cli_compare([str(result_csv), str(tmp_path / "om_res.mat"), "--signals", "theta=body.phi"]) == 1


@pytest.mark.parametrize("args, cause", [
    (["missing.csv", "REF"], "result file not found"),
    (["RES", "missing.mat"], "reference file not found"),
    (["RES", "REF", "--signals", "nope"], "no signal 'nope'"),
    (["RES", "REF", "--tol", "-1"], "rel_tol must be"),
    (["RES"], ""),  # argparse usage error
])
def test_cli_bad_input_exit_2(tmp_path, result_csv, capsys, args, cause):
    t = np.linspace(0, 10, 11)
    ref = write_cross_check_csv(tmp_path / "ref.csv", t, {"x": np.cos(t)})
    argv = [str(result_csv) if a == "RES" else str(ref) if a == "REF" else str(tmp_path / a) if a.startswith("missing") else a
            for a in args]
    assert cli_compare(argv) == 2
    err = capsys.readouterr().err
    assert cause in err
    if cause:
        assert err.count("\n") == 1 and err.startswith("wmr-cosim: error:")


def test_default_tolerance_is_one_percent_of_the_range():
    """With the defaults (rel_tol = 1e-2: w = 0.02 for sin, range 2) an offset of 0.015 passes and one
    of 0.03 fails near the extrema, where the 0.02 s time window widens the tube by ~1e-4 only.
    A default twice as large (w = 0.04) would pass the 0.03 offset."""
    assert compare_signals(T_REF, {"x": Y_REF + 0.015}, T_REF, {"x": Y_REF}).passed
    s = compare_signals(T_REF, {"x": Y_REF + 0.03}, T_REF, {"x": Y_REF}).signals[0]
    assert not s.passed and s.tube_width == pytest.approx(0.02, rel=1e-5)


def test_cli_default_tolerance_is_the_library_default(tmp_path, capsys):
    write_cross_check_csv(tmp_path / "ref.csv", T_REF, {"x": Y_REF})
    for offset, code in ((0.015, 0), (0.03, 1)):
        res = SimulationResult(("time", "x"), np.column_stack([T_REF, Y_REF + offset])).to_csv(tmp_path / "r.csv")
        assert cli_compare([str(res), str(tmp_path / "ref.csv")]) == code, offset
    assert "tube ±0.02" in capsys.readouterr().out


def test_constant_reference_tube_is_relative_to_its_value():
    """A constant reference 5.0 has range 0: the tube is rel_tol * |5.0| = 0.05 (not abs_tol = 1e-9),
    so 5.03 passes and 5.06 fails."""
    ref = np.full_like(T_REF, 5.0)
    s = compare_signals(T_REF, {"x": ref + 0.03}, T_REF, {"x": ref}).signals[0]
    assert s.passed and s.tube_width == pytest.approx(0.05)
    assert not compare_signals(T_REF, {"x": ref + 0.06}, T_REF, {"x": ref}).passed


def test_one_sample_reference_is_refused(tmp_path, result_csv, capsys):
    """A reference with one sample spans no time: every result point would lie 'inside' it."""
    with pytest.raises(CompareError, match="spanning no time"):
        reference_tube(np.array([0.0]), np.array([1.0]))
    one = write_cross_check_csv(tmp_path / "one.csv", np.array([0.0]), {"x": np.array([1.0])})
    assert cli_compare([str(result_csv), str(one)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "1 sample(s) spanning no time" in err


@pytest.mark.parametrize("where", ["result", "reference"])
@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_a_non_finite_time_is_refused(where, bad):
    """A NaN time compares false with everything: in the reference it passed the decreasing-time check,
    in the result its point lay in no time span and went unchecked, and the comparison passed."""
    t = T_REF.copy()
    t[len(t) // 2] = bad
    args = (t, {"x": Y_REF}, T_REF, {"x": Y_REF}) if where == "result" else (T_REF, {"x": Y_REF}, t, {"x": Y_REF})
    with pytest.raises(CompareError, match=f"{where} time has a NaN/Inf value"):
        compare_signals(*args)
