"""Analytic motor-stage transfer functions (orchestrate.studies.motor_analysis) against the MotorDriven FMU,
against the state-space model they come from, and the report / CLI.
"""

from __future__ import annotations

import json

import control
import numpy as np
import pytest

from orchestrate.cosim.master import simulate
from orchestrate.cli.motor_analysis import cli_motor_analysis
from orchestrate.studies.motor_analysis import (MODES, MotorAnalysisError, MotorParams, mode_state_space,
                                        mode_transfer_functions, motor_interface, run_motor_analysis, wheel_plant,
                                        wheel_transfer_functions)
from orchestrate.plant.adapter import open_plant


class ConstantVoltage:
    """A controller block that holds (V_R, V_L) constant (open-loop test input)."""

    measured_roles = ("i_R",)
    command_names = ("V_R", "V_L")
    signal_names = ("V_R", "V_L")
    n_states = 0

    def __init__(self, v_r: float, v_l: float):
        self.v = np.array([v_r, v_l])

    def initial_state(self):
        return np.zeros(0)

    def signals(self, t, measured, xc, out=None):
        out = np.empty(2) if out is None else out
        out[:] = self.v
        return out

    def derivative(self, t, measured, xc):
        return np.zeros(0)

    def advance(self, t, h, measured, xc):
        return xc


@pytest.fixture(scope="module")
def motor(built_fmus):
    path = built_fmus["MotorDriven"]["ME3"]
    plant = open_plant(path, motor_interface())
    return plant, MotorParams.from_plant(plant)


def test_parameters_are_the_fmu_start_values(motor):
    plant, params = motor
    for name, value in params.as_dict().items():
        assert value == plant.start_value(name)
    assert params.J == pytest.approx(params.J_w + params.N ** 2 * params.J_m, rel=1e-15)
    with pytest.raises(MotorAnalysisError, match="must be > 0"):
        MotorParams(**(params.as_dict() | {"L_a": 0.0}))


def test_closed_form_transfer_functions_equal_the_mode_state_space(motor):
    _, params = motor
    g = mode_transfer_functions(params)
    w = np.geomspace(0.1, 1e5, 200)
    for mode in MODES:
        ss = mode_state_space(params, mode)
        for row, key in ((0, "V->i"), (1, "V->w")):
            ref = ss[row, 0](1j * w)
            np.testing.assert_allclose(g[mode][key](1j * w), ref, rtol=1e-10)


def test_per_wheel_transfer_functions_equal_the_two_wheel_plant(motor):
    # (G_c +- G_D)/2 by polynomial arithmetic vs the 4-state MIMO Jacobian (an independent path)
    _, params = motor
    wt = wheel_transfer_functions(params)
    P = wheel_plant(params)
    w = np.geomspace(0.1, 1e5, 200)
    np.testing.assert_allclose(wt["V_R->i_R"](1j * w), P[0, 0](1j * w), rtol=1e-9)
    np.testing.assert_allclose(wt["V_R->i_L"](1j * w), P[1, 0](1j * w), rtol=1e-9)


@pytest.mark.parametrize("mode", MODES)
def test_fmu_open_loop_step_follows_the_mode_transfer_functions(built_fmus, motor, mode):
    # d = 0: the velocity/current dynamics are linear, so the FMU's response to a voltage step is
    # exactly the mode model's. CVode at rtol 1e-10 (the voltage held, so one uninterrupted solve
    # stopping every 1e-4 s): error ~1e-9 relative; 1e-5 of the peak is the bound.
    plant, params = built_fmus["MotorDriven"]["ME3"], motor[1]
    volts = 6.0
    v_r, v_l = (volts, volts) if mode == "common" else (volts, -volts)
    res = simulate(open_plant(plant, motor_interface()), ConstantVoltage(v_r, v_l), stop_time=1.0, step=1e-4,
                   solver="cvode", relative_tolerance=1e-10)
    t = res["time"]
    g = mode_transfer_functions(params)[mode]
    i_model = volts * control.step_response(g["V->i"], t).outputs
    w_model = volts * control.step_response(g["V->w"], t).outputs
    i_mode = (res["i_R"] + res["i_L"]) / 2 if mode == "common" else (res["i_R"] - res["i_L"]) / 2
    w_mode = (res["w_R"] + res["w_L"]) / 2 if mode == "common" else (res["w_R"] - res["w_L"]) / 2
    assert np.abs(i_mode - i_model).max() <= 1e-5 * np.abs(i_model).max()
    assert np.abs(w_mode - w_model).max() <= 1e-5 * np.abs(w_model).max()
    # the other mode stays at zero (decoupled), and the DC gain is reached (1 s: exp(-15 rad/s x 1 s) ~ 3e-7)
    other = (res["i_R"] - res["i_L"]) / 2 if mode == "common" else (res["i_R"] + res["i_L"]) / 2
    assert np.abs(other).max() <= 1e-12
    assert w_mode[-1] == pytest.approx(volts * g["V->w"].dcgain(), rel=1e-4)


def test_report_files_and_numbers(built_fmus, tmp_path, monkeypatch):
    import matplotlib.pyplot as plt
    closed = []                                 # the figures, read back before the study closes them
    real_close = plt.close
    monkeypatch.setattr(plt, "close", lambda fig=None: (closed.append(fig), real_close(fig)))
    rep = run_motor_analysis(built_fmus["MotorDriven"]["ME3"], tmp_path, fmu_checks=False)
    bodes = [f for f in closed if f is not None and any("phase" in a.get_ylabel() for a in f.axes)]
    assert len(bodes) == 3                      # current, speed, current loop
    for fig in bodes:                           # magnitude in dB, phase in degrees, every axis labelled
        labels = [a.get_ylabel() for a in fig.axes]
        assert any("dB" in lab for lab in labels) and any("deg" in lab for lab in labels), labels
        for a in fig.axes:
            if "dB" in a.get_ylabel():
                assert a.get_yscale() == "linear"          # dB is drawn on a linear axis, not log |G|
    for name in rep["files"]:
        assert (tmp_path / name).is_file(), name
    assert {"report.md", "report.json", "bode_current.png", "bode_current_loop.png", "step_current_loop.png"} <= set(rep["files"])
    data = json.loads((tmp_path / "report.json").read_text())
    for point in ("rest", "moving"):
        assert max(data["linearization"][point][f"rel_err_{m}"] for m in "ABCD") <= 1e-6
    cont = data["current_loop"]["continuous"]
    assert cont["bandwidth"] == pytest.approx(300.0, rel=1e-9)
    assert cont["phase_margin"] >= 60.0
    # the open-loop common-mode final speed is the DC gain times the rated voltage
    params = MotorParams(**data["parameters"])
    g = mode_transfer_functions(params)["common"]["V->w"]
    assert data["open_loop_step"]["common"]["w_final_rad_s"] == pytest.approx(12.0 * g.dcgain(), rel=1e-12)
    assert "Current loop" in (tmp_path / "report.md").read_text()
    assert {"bode_current.png", "bode_speed.png", "step_open_loop.png"} <= set(rep["files"])
    titles = [t.get_text() for fig in bodes for t in fig.texts] + [a.get_title() for fig in bodes for a in fig.axes]
    assert any("Armature current per volt" in t for t in titles) and any("Wheel speed per volt" in t for t in titles)
    # report.md: the sections in order, each after a blank line, every table row as wide as its header
    lines = (tmp_path / "report.md").read_text().split("\n")
    headings = [line for line in lines if line.startswith("## ")]
    assert headings == ["## Parameters", "## Model: what is exact", "## FMU linearization vs the analytic model",
                        "## Open-loop transfer functions", "## Current loop (PI per wheel)"], headings
    for i, line in enumerate(lines):
        if line.startswith("## "):
            assert lines[i - 1] == "" and lines[i + 1] == "", (lines[i - 1], line)
        if line.startswith("|---"):
            width, j = lines[i - 1].count("|"), i + 1
            while j < len(lines) and lines[j].startswith("|"):
                assert lines[j].count("|") == width, (lines[i - 1], lines[j])
                j += 1
            assert j > i + 1, lines[i - 1]          # a table has rows


def test_cli_bad_input_exits_2_with_one_line(built_fmus, tmp_path, capsys):
    assert cli_motor_analysis(["--plant", str(tmp_path / "missing.fmu"), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("wmr-cosim: error:") and "\n" not in err
    assert cli_motor_analysis(["--plant", str(built_fmus["MotorDriven"]["ME3"]), "--out", str(tmp_path),
                               "--bandwidth", "5", "--no-plots", "--no-fmu-checks"]) == 2
    err = capsys.readouterr().err.strip()
    assert "less than 10x" in err and "\n" not in err
    assert cli_motor_analysis(["--plant", str(built_fmus["Kinematic"]["ME3"]), "--out", str(tmp_path)]) == 2
    assert "kinematic plant" in capsys.readouterr().err
    assert cli_motor_analysis(["--bogus"]) == 2
