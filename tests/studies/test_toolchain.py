"""Python co-simulation vs the Modelica closed-loop FMU (orchestrate.studies.toolchain): same scenario,
every recorded signal inside the tube; the tube catches a modelling slip; report files; CLI."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from orchestrate.cli.compare_toolchain import cli_compare_toolchain
from orchestrate.controllers.dixon.gains import DixonGains
from orchestrate.results.compare import compare_signals
from orchestrate.scenario.scenario import Scenario
from orchestrate.studies.toolchain import (
    DEFAULT_ABS_TOL,
    DEFAULT_REL_TOL,
    SIGNALS,
    ToolchainError,
    compare_toolchain,
    run_closed_loop_fmu,
    run_python_cosim,
)

SETPOINT = (0.3, -0.2, 0.5)
PAPER = {"type": "dixon", "k": 1.0, "alpha0": 1.0, "alpha1": 0.25, "delta_min": 0.0}
SCENARIOS = {
    # default gains (DixonGains), the default Scenario's start, 30 s
    "default": Scenario(stop_time=30.0, step=0.02),
    # heading error of exactly +pi and -pi
    "theta_err=+pi": Scenario(initial=(-0.7, 0.3, 0.5 + math.pi), setpoint=SETPOINT, stop_time=40.0, step=0.02),
    "theta_err=-pi": Scenario(initial=(1.0, 0.6, 0.5 - math.pi), setpoint=SETPOINT, stop_time=30.0, step=0.02,
                              controller=PAPER),
    # x~ = theta~ = 0, y~ = 1: the lateral offset that no smooth static feedback can remove
    "lateral offset": Scenario(initial=(0.3, 0.8, 0.5), setpoint=SETPOINT, stop_time=40.0, step=0.02),
    # the paper's pure law (delta_min = 0) with a phase0
    "pure law, phase0": Scenario(initial=(-1.0, -1.0, 0.3), stop_time=30.0, step=0.02,
                                 controller=PAPER | {"phase0": 1.3}),
}


@pytest.mark.parametrize("case", list(SCENARIOS))
def test_python_and_modelica_agree_inside_the_tube(built_fmus, case):
    rep = compare_toolchain(SCENARIOS[case], None)
    assert [s.name for s in rep.comparison.signals] == list(SIGNALS)
    assert rep.passed, rep.comparison.summary_line() + "; " + "; ".join(s.reason for s in rep.comparison.failed)
    # measured: <= 1e-9 of each signal's range (module docstring); the tube is 1e-6
    for s in rep.comparison.signals:
        assert s.tube_width == max(DEFAULT_ABS_TOL, DEFAULT_REL_TOL * np.ptp(s.tube.ref_values))
        assert s.checked == len(rep.python) == len(rep.modelica)


@pytest.mark.parametrize("variant", ["CS3", "CS2"])
def test_cosimulation_variants_agree_too(built_fmus, variant):
    rep = compare_toolchain(SCENARIOS["theta_err=+pi"], None, variant=variant)
    assert rep.passed, rep.comparison.summary_line()


@pytest.mark.parametrize("start_values", [{"k": DixonGains().k * (1 + 1e-4)}, {"alpha1": DixonGains().alpha1 * (1 + 1e-4)},
                                          {"phase0": 1e-4}, {"delta_min": 1.1e-3}])
def test_the_tube_catches_a_small_modelling_slip(built_fmus, start_values):
    """A gain off by 1e-4 (or delta_min by 10 %) in the Modelica run must leave the 1e-6 tube:
    the tube is not so wide that it would pass a wrong controller."""
    sc = SCENARIOS["lateral offset"]
    ref = run_python_cosim(sc)
    res = run_closed_loop_fmu(sc, start_values=start_values)
    rep = compare_signals(res.time, {s: res[s] for s in SIGNALS}, ref.time, {s: ref[s] for s in SIGNALS},
                          rel_tol=DEFAULT_REL_TOL, abs_tol=DEFAULT_ABS_TOL, time_tol=0.0)
    assert not rep.passed
    assert "x" in {s.name for s in rep.failed}  # the pose itself moves, not only a diagnostic


def test_report_files(built_fmus, tmp_path):
    rep = compare_toolchain(SCENARIOS["default"], tmp_path)
    assert rep.passed
    for name in ("compare.md", "compare.json", "toolchain.json", "python/result.csv", "modelica/result.csv"):
        assert (tmp_path / name).is_file(), name
    assert all((tmp_path / f"compare_{s}.png").stat().st_size > 1000 for s in SIGNALS)
    tc = json.loads((tmp_path / "toolchain.json").read_text())
    assert tc["passed"] and set(tc["max_abs_deviation"]) == set(SIGNALS)
    assert tc["closed_loop_start_values"]["x0"] == -1.0 and tc["time_tol"] == 0.0
    assert "PASS" in (tmp_path / "compare.md").read_text()


def test_wrong_plant_or_controller_is_rejected(built_fmus):
    with pytest.raises(ToolchainError, match="kinematic Model Exchange"):
        compare_toolchain(Scenario(plant="RigidBody_ME3.fmu"), None)
    with pytest.raises(ToolchainError, match="kinematic Model Exchange"):
        compare_toolchain(Scenario(plant="Kinematic_CS3.fmu"), None)
    with pytest.raises(ToolchainError, match="'dixon' controller only"):
        compare_toolchain(Scenario(controller={"type": "backstepping"}), None)
    with pytest.raises(ToolchainError, match="variant"):
        compare_toolchain(Scenario(), None, variant="ME1")


def _toml(tmp_path, text: str):
    path = tmp_path / "sc.toml"
    path.write_text(text)
    return str(path)


SHORT = 'initial = [0.3, 0.8, 0.5]\nsetpoint = [0.3, -0.2, 0.5]\nstop_time = 10.0\nstep = 0.05\n'


def test_cli_exit_codes(built_fmus, tmp_path, capsys):
    sc = _toml(tmp_path, SHORT)
    out = tmp_path / "out"
    assert cli_compare_toolchain(["--toolchain", sc, "--out", str(out), "--no-plots"]) == 0
    assert (out / "compare.md").is_file() and not list(out.glob("*.png"))
    assert "PASS" in capsys.readouterr().out
    # a zero-width tube cannot hold two independent integrations: fail, exit 1
    assert cli_compare_toolchain([sc, "--out", str(out), "--tol", "0", "--abs-tol", "0", "--no-plots"]) == 1
    assert "FAIL" in capsys.readouterr().out
    # bad input: exit 2 with one line on stderr
    for argv in ([str(tmp_path / "missing.toml")],
                 [_toml(tmp_path, SHORT + '[controller]\nk = 0.1\n')],  # k < alpha1 violates (29)
                 [_toml(tmp_path, SHORT + 'plant = "RigidBody_ME3.fmu"\n')],
                 [sc, "--tol", "-1"],
                 [sc, "--variant", "ME9"]):
        assert cli_compare_toolchain(argv + ["--out", str(out), "--no-plots"]) == 2, argv
        err = capsys.readouterr().err.strip()
        assert err and len(err.splitlines()) == 1, err
