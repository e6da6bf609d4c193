"""`wmr-cosim run` with a sensor (issue 17): seeds, the measurement columns, the warning, bad values."""

from __future__ import annotations

import json

import numpy as np
import pytest

from orchestrate.cli import main
from orchestrate.results.result import SimulationResult

QUICK = ["--no-plots", "--quiet"]


def _run(built_fmus, out, *extra) -> int:
    return main(["run", "--plant", str(built_fmus["Kinematic"]["CS2"]), "--stop-time", "5", "--out", str(out),
                 *QUICK, *extra])


def test_same_seed_same_bytes_other_seed_other_bytes(built_fmus, tmp_path):
    flags = ["--noise", "1e-3", "1e-3", "--encoder-ticks", "1024", "--delay", "0.02", "--controller-period",
             "0.03", "--delta-min", "0.01"]
    assert _run(built_fmus, tmp_path / "a", *flags, "--seed", "3") == 0
    assert _run(built_fmus, tmp_path / "b", *flags, "--seed", "3") == 0
    assert _run(built_fmus, tmp_path / "c", *flags, "--seed", "4") == 0
    a, b, c = ((tmp_path / n / "result.csv").read_bytes() for n in "abc")
    assert a == b and a != c
    res = SimulationResult.from_csv(tmp_path / "a" / "result.csv")
    assert res.names[-3:] == ("x_meas", "y_meas", "theta_meas")
    assert not np.array_equal(res["x_meas"], res["x"])
    meta = json.loads((tmp_path / "a" / "summary.json").read_text())["meta"]
    assert meta["sensors"]["seed"] == 3 and meta["loop"] == "python"
    assert meta["sensors"]["noise"] == [1e-3, 1e-3] and meta["sensors"]["encoder_ticks"] == 1024
    assert meta["sensors"]["delay_steps"] == 2 and meta["sensors"]["controller_period_steps"] == 3


def test_without_a_sensor_the_columns_are_the_old_ones(built_fmus, tmp_path):
    assert _run(built_fmus, tmp_path / "a") == 0
    res = SimulationResult.from_csv(tmp_path / "a" / "result.csv")
    assert "x_meas" not in res.names
    assert "sensors" not in json.loads((tmp_path / "a" / "summary.json").read_text())["meta"]


def test_noise_against_the_floor_is_warned_naming_a_safe_delta_min(built_fmus, tmp_path, capsys):
    assert _run(built_fmus, tmp_path / "a", "--noise", "2e-3", "0") == 0
    err = capsys.readouterr().err
    assert "wmr-cosim: warning: sensor noise sigma = 0.002 is comparable to or above delta_min = 0.001" in err
    assert "--delta-min 0.015" in err
    assert _run(built_fmus, tmp_path / "b", "--noise", "2e-3", "0", "--delta-min", "0.015") == 0
    assert "warning" not in capsys.readouterr().err


def test_issue_measurement_default_floor_fails_with_the_sensor_named(built_fmus, tmp_path, capsys):
    """The issue's run (sigma 1 mm / 1 mrad, 100 Hz, from (-1, -1, pi/2)) on the default delta_min: warned
    first, then the run diverges and exits 2 naming the sensor; the rows before are on disk."""
    rc = main(["run", "--plant", str(built_fmus["Kinematic"]["CS2"]), "--initial", "-1", "-1", "1.5707963267948966",
               "--stop-time", "60", "--noise", "1e-3", "1e-3", "--seed", "1", "--out", str(tmp_path / "a"), *QUICK])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 2
    assert err[0].startswith("wmr-cosim: warning:") and "--delta-min 0.01" in err[0]
    assert err[1].startswith("wmr-cosim: error: the closed loop diverged") and "sensor" in err[1]
    assert json.loads((tmp_path / "a" / "summary.json").read_text())["status"].startswith("failed")


@pytest.mark.parametrize("extra, cause", [
    (["--noise", "-1e-3", "0"], "sensors.noise sigma_pos must be >= 0"),
    (["--encoder-ticks", "0"], "sensors.encoder_ticks must be a positive whole number"),
    (["--delay", "0.015"], "sensors.delay 0.015 s is not a whole number of communication steps"),
    (["--delay", "-0.01"], "sensors.delay must be >= 0"),
    (["--controller-period", "0.005"], "controller_period 0.005 s is shorter than the communication step"),
    (["--controller-period", "0"], "controller_period must be > 0"),
    (["--seed", "-2"], "sensors.seed must be a non-negative"),
    (["--noise", "1e-3", "0", "--mode", "continuous"], "needs mode = sampled"),
    (["--noise", "1e-3", "0", "--engine", "compiled"], "needs engine = python"),
    (["--noise", "1e-3", "0", "--compiled", "--loop", "native"], "the native loop has no sensor block"),
])
def test_bad_sensor_values_exit_2_with_one_line(built_fmus, tmp_path, capsys, extra, cause):
    rc = _run(built_fmus, tmp_path / "a", "--delta-min", "0.01", *extra)
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and err[0].startswith("wmr-cosim: error: ") and cause in err[0], err
