"""orchestrate.testing: the helpers pass on what they should, fail with a message naming the
signal, the time and the amount, read every kind of input, and the pytest plugin's fixtures reach
a user's test file through the pytest11 entry point (examples/test_my_plant.py run by a fresh pytest)."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from orchestrate.results.reference_io import write_cross_check_csv, write_dymola_mat
from orchestrate.results.result import SimulationResult
from orchestrate.testing import (assert_converges, assert_exponential, assert_in_tube, as_signals, CheckFailed,
                                 NotASignalSource)

REPO = Path(__file__).resolve().parents[2]
T = np.linspace(0.0, 10.0, 1001)
SIG = {"x": np.cos(T), "y": np.sin(0.5 * T) + 2.0}


def _result(sig=SIG, setpoint=(0.0, 0.0, 0.0)) -> SimulationResult:
    names = ("time", *sig)
    return SimulationResult(names, np.column_stack([T, *sig.values()]), {"setpoint": list(setpoint)})


def test_in_tube_reads_every_kind_of_input(tmp_path):
    res = _result()
    kinds = [res, res.to_csv(tmp_path / "result.csv"), str(write_cross_check_csv(tmp_path / "cc.csv", T, SIG)),
             write_dymola_mat(tmp_path / "ref.mat", T, SIG), {"time": T, **SIG}, (T, SIG)]
    for a in kinds:
        t, values = as_signals(a)
        assert np.array_equal(t, T) and set(values) >= {"x", "y"}
        np.testing.assert_allclose(values["x"], SIG["x"], rtol=0, atol=1e-15)
        for b in kinds:
            assert_in_tube(a, b, signals=["x", "y"], rel_tol=1e-12)
    with pytest.raises(NotASignalSource, match="cannot read the reference from a list"):
        assert_in_tube(res, [1, 2, 3])


def test_in_tube_failure_names_signal_time_and_amount():
    y = SIG["y"].copy()
    y[500] += 3e-3                     # range of y is 2, rel_tol 1e-3: tube ±2e-3, excess 1e-3
    with pytest.raises(CheckFailed) as info:
        assert_in_tube({"time": T, "x": SIG["x"], "y": y}, (T, SIG), rel_tol=1e-3)
    msg = str(info.value)
    assert isinstance(info.value, AssertionError)
    assert "1 of 2 signal(s) leave the tube" in msg and "'y': 1 of 1001 points outside, first at t=5 s" in msg
    assert f"reference {SIG['y'][500]:.10g}" in msg and "tube ±0.002" in msg
    assert "largest excess 0.001 beyond the tube" in msg and "'x'" not in msg
    # just inside passes: the tube half-width is exactly rel_tol * range
    y[500] = SIG["y"][500] + 1.9e-3
    assert_in_tube({"time": T, "y": y}, (T, SIG), rel_tol=1e-3)


def test_converges_checks_the_final_pose_error():
    near = {"x": 0.506 + 0 * T, "y": -0.493 + 0 * T, "theta": math.radians(0.9) + 0 * T}
    assert_converges(_result(near, (0.5, -0.5, 0.0)), position_tol=0.01, heading_tol=math.radians(1))
    with pytest.raises(CheckFailed, match=r"position error 0.00922 m > position_tol 0.005 m \(x~ = 0.006, y~ = 0.007\)"):
        assert_converges(_result(near, (0.5, -0.5, 0.0)), position_tol=0.005)
    with pytest.raises(CheckFailed, match=r"heading error 0.01571 rad \(0.9°\) > heading_tol 0.01 rad"):
        assert_converges(_result(near, (0.5, -0.5, 0.0)), heading_tol=0.01)
    with pytest.raises(CheckFailed, match="no theta column"):
        assert_converges(_result())


def test_exponential_against_the_exact_decay():
    V = 2.5 * np.exp(-2.0 * T)
    assert_exponential((T, {"V": V}), "V", rate=2.0, rel_tol=1e-12)
    with pytest.raises(CheckFailed) as info:
        assert_exponential((T, {"V": V}), "V", rate=2.02, rel_tol=1e-3)
    msg = str(info.value)
    # e^(0.02 t) - 1 = 1.0005e-3 > 1e-3 at t = 0.05 s; the log-linear fit recovers the true rate
    assert "'V' is not 2.5·exp(-2.02 t) within rel_tol 0.001" in msg and "first at t=0.05 s" in msg
    assert "fitted rate 2" in msg


def test_the_plugin_serves_a_users_test_file():
    """A fresh pytest finds the fixtures through the pytest11 entry point (no conftest.py)."""
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "--rootdir",
                           str(REPO / "examples"), str(REPO / "examples" / "test_my_plant.py")],
                          capture_output=True, text=True, cwd=REPO / "examples", timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-2000:]
    assert "4 passed" in proc.stdout


def test_a_failing_user_test_reads_like_pytest(tmp_path):
    (tmp_path / "test_fail.py").write_text(
        "from orchestrate.testing import assert_exponential\n"
        "def test_v(scenario_run):\n"
        "    res = scenario_run({'mode': 'continuous', 'stop_time': 2.0, 'controller': {'k': 1.0}})\n"
        "    assert_exponential(res, 'V', rate=2.2, rel_tol=1e-3)\n")
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(tmp_path)],
                          capture_output=True, text=True, cwd=tmp_path, timeout=600)
    assert proc.returncode == 1, proc.stdout[-3000:]
    out = proc.stdout
    assert "test_fail.py:4: CheckFailed" in out          # the user's line, not the helper's frames
    assert "'V' is not" in out and "fitted rate 2" in out
    assert "assertions.py" not in out
