"""`wmr-cosim run`: result files, plots, and one-line errors with exit code 2 for bad input."""

from __future__ import annotations

import json
import warnings
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from orchestrate.cli import main
from orchestrate.results.result import SimulationResult

REPO = Path(__file__).resolve().parents[2]
COLUMNS = "time,x,y,theta,v,omega,w,z1,z2,zd1,zd2,delta_d,V".split(",")


def test_run_writes_results_and_plots(built_fmus, tmp_path, capsys):
    out = tmp_path / "run"
    rc = main(["run", "--plant", str(built_fmus["Kinematic"]["CS2"]), "--initial", "1", "2", "0.5",
               "--setpoint", "0", "0", "0", "--stop-time", "60", "--step", "0.01", "--out", str(out), "--quiet"])
    assert rc == 0
    res = SimulationResult.from_csv(out / "result.csv")
    assert list(res.names[:len(COLUMNS)]) == COLUMNS and len(res) == 6001
    np.testing.assert_allclose(res.data[0, 1:4], [1, 2, 0.5])
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "completed"
    assert s["final_error"]["position_err"] < 0.01 and s["settling_time_1cm_1deg"] is not None
    assert s["peak_abs_v"] == pytest.approx(np.max(np.abs(res["v"])))
    for png in ("path", "errors", "lyapunov", "commands", "oscillator", "overview"):
        assert (out / f"{png}.png").stat().st_size > 10_000
    assert "k = 1.0" in (out / "scenario.toml").read_text()


def test_scenario_file_round_trips(built_fmus, tmp_path):
    out1, out2 = tmp_path / "a", tmp_path / "b"
    assert main(["run", "--stop-time", "2", "--k", "2.0", "--out", str(out1), "--quiet", "--no-plots"]) == 0
    # the scenario written beside the results repeats the run exactly
    assert main(["run", str(out1 / "scenario.toml"), "--out", str(out2), "--quiet", "--no-plots"]) == 0
    a, b = (SimulationResult.from_csv(o / "result.csv") for o in (out1, out2))
    np.testing.assert_array_equal(a.data, b.data)


def _bad(tmp_path: Path) -> dict[str, tuple[list[str], str]]:
    not_fmu = tmp_path / "notes.fmu"
    not_fmu.write_text("hello")
    broken = tmp_path / "broken.fmu"
    with zipfile.ZipFile(broken, "w") as z:
        z.writestr("readme.txt", "no modelDescription.xml here")
    malformed = tmp_path / "bad.toml"
    malformed.write_text("stop_time = [1, \n")
    wrong_key = tmp_path / "typo.toml"
    wrong_key.write_text("stop_tme = 3.0\n")
    iface = tmp_path / "renamed.toml"
    iface.write_text('plant = "kinematic"\n[outputs]\nx = "chassis.x"\n')
    return {
        "missing FMU": (["--plant", str(tmp_path / "nope.fmu")], "plant FMU not found"),
        "not an FMU": (["--plant", str(not_fmu)], "not an FMU"),
        "broken FMU": (["--plant", str(broken)], "no modelDescription.xml"),
        "lacks variable": (["--interface", str(iface)], "lacks variable 'chassis.x'"),
        "k <= alpha1": (["--k", "0.2", "--alpha1", "0.25"], "k must exceed alpha1"),
        "malformed scenario": ([str(malformed)], "malformed scenario"),
        "unknown key": ([str(wrong_key)], "unknown key 'stop_tme' (did you mean 'stop_time'?)"),
        "zero step": (["--step", "0"], "'step' must be a positive number"),
        "closed loop as plant": (["--plant", str(REPO / "fmus" / "KinematicClosedLoop_CS3.fmu")],
                                 "has no input variables, so no controller can drive it"),
        "native loop, Python law": (["--loop", "native"], "loop 'native' is not available: the native loop runs "
                                                          "the compiled Dixon regulator only (--compiled)"),
    }


@pytest.mark.parametrize("case", ["missing FMU", "not an FMU", "broken FMU", "lacks variable", "k <= alpha1",
                                  "malformed scenario", "unknown key", "zero step", "native loop, Python law",
                                  "closed loop as plant"])
def test_bad_input_exits_2_with_one_line(built_fmus, tmp_path, capsys, case):
    args, expected = _bad(tmp_path)[case]
    rc = main(["run", *args, "--out", str(tmp_path / "out"), "--quiet", "--stop-time", "1"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1 and err[0].startswith("wmr-cosim: error: ") and expected in err[0], err


def test_console_script_exit_code(tmp_path):
    """The installed entry point itself exits with 2 (not a traceback) on a missing plant."""
    p = subprocess.run([sys.executable, "-m", "orchestrate.cli", "run", "--plant", str(tmp_path / "x.fmu")],
                       capture_output=True, text=True, cwd=REPO)
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "plant FMU not found" in p.stderr


def test_example_script_runs(built_fmus, tmp_path):
    p = subprocess.run([sys.executable, str(REPO / "examples" / "regulate_kinematic.py"), str(tmp_path)],
                       capture_output=True, text=True, cwd=REPO, timeout=300)
    assert p.returncode == 0, p.stderr
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["final_error"]["position_err"] < 0.01


def test_backstepping_run_writes_torque_columns_and_plot(built_fmus, tmp_path):
    out = tmp_path / "bs"
    rc = main(["run", "--plant", str(built_fmus["RigidBody"]["ME3"]), "--controller", "backstepping",
               "--ka", "10", "10", "--stop-time", "30", "--out", str(out), "--quiet"])
    assert rc == 0
    res = SimulationResult.from_csv(out / "result.csv")
    for c in ("tau_R", "tau_L", "eta1", "eta2", "V2") + tuple(COLUMNS):
        assert c in res.names, c
    s = json.loads((out / "summary.json").read_text())
    assert s["final_error"]["position_err"] < 0.01
    assert s["peak_abs_tau_L"] == pytest.approx(np.max(np.abs(res["tau_L"])))
    assert (out / "torques.png").stat().st_size > 10_000
    assert 'type = "backstepping"' in (out / "scenario.toml").read_text()


def test_backstepping_needs_a_rigid_body_plant(built_fmus, tmp_path, capsys):
    rc = main(["run", "--controller", "backstepping", "--stop-time", "1", "--out", str(tmp_path), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and err[0].startswith("wmr-cosim: error: "), err


def test_compiled_engine_matches_continuous_mode(built_fmus, tmp_path):
    """--engine compiled runs the Modelica closed loop (an error-controlled integrator inside the CS FMU,
    tolerance 1e-9): it must give the continuous-mode trajectory of the Python master (DOP853, rtol
    1e-10) to the two integrators' errors (measured 4.1e-10 on this scenario; 1e-7 leaves room for
    other poses)."""
    a_dir, b_dir = tmp_path / "compiled", tmp_path / "continuous"
    common = ["--initial", "0.5", "1.0", "-2.0", "--stop-time", "20", "--quiet", "--no-plots"]
    assert main(["run", "--engine", "compiled", "--out", str(a_dir), *common]) == 0
    assert main(["run", "--mode", "continuous", "--out", str(b_dir), *common]) == 0
    a, b = (SimulationResult.from_csv(d / "result.csv") for d in (a_dir, b_dir))
    assert a.names == b.names and len(a) == len(b) == 2001
    for c in ("x", "y", "theta", "v", "omega", "w", "V"):
        assert np.max(np.abs(a[c] - b[c])) < 1e-7, c
    assert json.loads((a_dir / "summary.json").read_text())["meta"]["engine"] == "compiled"


def test_backstepping_current_run_writes_motor_columns(built_fmus, tmp_path, capfd):
    """The cascade from the command line: the sample time reaches the PI design (the summary's design is
    for h = 0.001 s, and no "cascade PI designed for" warning: the CLI prints warnings as lines on stderr,
    so a warnings filter in this process would not see one: read at the file descriptor), the motor
    columns are written and the voltage is the PI's unsaturated command clipped at the rated 12 V.
    1.5 s: the voltage's peak (3.9 V) comes at 1.37 s of the 3 s run this was (at most 3.8 V after 1 s)."""
    out = tmp_path / "cascade"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rc = main(["run", "--plant", str(built_fmus["MotorDriven"]["ME3"]), "--controller", "backstepping-current",
                   "--step", "0.001", "--stop-time", "1.5", "--out", str(out), "--quiet"])
    assert rc == 0
    assert "warning" not in capfd.readouterr().err
    design = json.loads((out / "summary.json").read_text())["meta"]["backstepping"]["current_pi"]
    assert design["sample_time"] == 0.001 and design["requested_bandwidth"] == 300.0
    res = SimulationResult.from_csv(out / "result.csv")
    for c in ("V_R", "V_L", "i_R", "i_L", "i_R_ref", "i_L_ref"):
        assert c in res.names, c
    for side in ("R", "L"):
        unsat = res[f"V_{side}_unsat"]
        assert np.max(np.abs(unsat)) > 1.0                       # the PI did command something
        assert np.array_equal(res[f"V_{side}"], np.clip(unsat, -12.0, 12.0)), side
    assert (out / "motors.png").is_file()


def test_compare_cascades_command(built_fmus, tmp_path, capsys):
    """A few lines of conclusions on stdout, the table in comparison.md (and on stdout with --table)."""
    from orchestrate.studies.headlines import cascade_headline

    assert main(["compare-cascades", "--stop-time", "2", "--out", str(tmp_path)]) == 0
    table = (tmp_path / "comparison.md").read_text()
    assert "PI cascade" in table and "voltage" in table
    out = capsys.readouterr().out
    rows = json.loads((tmp_path / "comparison.json").read_text())["rows"]
    assert out.splitlines() == cascade_headline(rows) + [f"table: {tmp_path / 'comparison.md'}"]
    assert "|---" not in out and "peak |V|" in out
    # --table prints the file this run writes: 0.5 s is enough for that (its two closed loops are the cost)
    assert main(["compare-cascades", "--stop-time", "0.5", "--out", str(tmp_path), "--table"]) == 0
    out = capsys.readouterr().out
    assert out.startswith((tmp_path / "comparison.md").read_text()) and "peak |V|" in out


def test_animation_gif_has_the_robot_moving(built_fmus, tmp_path):
    from PIL import Image

    from orchestrate.results.plots import animate

    out = tmp_path / "anim"
    assert main(["run", "--stop-time", "10", "--out", str(out), "--quiet", "--no-plots"]) == 0
    res = SimulationResult.from_csv(out / "result.csv", meta={"setpoint": [0, 0, 0]})
    gif = animate(res, out / "animation.gif", frames=12)
    with Image.open(gif) as im:
        assert im.n_frames == 12
        im.seek(0)
        first = np.asarray(im.convert("RGB"), dtype=int)
        im.seek(11)
        last = np.asarray(im.convert("RGB"), dtype=int)
    assert np.abs(first - last).sum() > 0       # the robot moved between the first and last frame


def test_compiled_controller_flag_gives_the_identical_run(built_fmus, tmp_path):
    a, b = tmp_path / "py", tmp_path / "c"
    common = ["--plant", str(built_fmus["Kinematic"]["CS3"]), "--stop-time", "5", "--quiet", "--no-plots"]
    assert main(["run", "--out", str(a), *common]) == 0
    assert main(["run", "--compiled", "--out", str(b), *common]) == 0
    assert (a / "result.csv").read_bytes() == (b / "result.csv").read_bytes()
    assert "compiled = true" in (b / "scenario.toml").read_text()


@pytest.mark.skipif(__import__("orchestrate.native_build").native_build.python_include() is None,
                    reason="no Python.h: the native loop cannot be built")
def test_native_loop_flag_gives_the_identical_run_and_says_so(built_fmus, tmp_path):
    a, b = tmp_path / "py", tmp_path / "native"
    common = ["--plant", str(built_fmus["Kinematic"]["ME3"]), "--compiled", "--solver", "rk4", "--stop-time", "5",
              "--quiet", "--no-plots"]
    assert main(["run", "--loop", "python", "--out", str(a), *common]) == 0
    assert main(["run", "--loop", "native", "--out", str(b), *common]) == 0
    assert (a / "result.csv").read_bytes() == (b / "result.csv").read_bytes()
    meta = {d: json.loads((d / "summary.json").read_text())["meta"] for d in (a, b)}
    assert meta[a]["loop"] == "python" and meta[b]["loop"] == "native"
    assert 'loop = "native"' in (b / "scenario.toml").read_text()
