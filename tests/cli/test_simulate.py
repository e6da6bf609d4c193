"""``wmr-cosim simulate``: fmpy's flags and defaults, through the project's adapter and master,
on FMUs this project did not write; the CSV against fmpy's ``simulate_fmu`` on the same FMU (CVode
for ME, the FMU's own stepping for CS) within issue 13's target."""

from __future__ import annotations

import csv

import fmpy
import numpy as np
import pytest

from agreement import assert_agree
from c_fmus import c_fmus  # noqa: F401  (fixture)
from orchestrate.cli import main
from pythonfmu_robots import pythonfmu_robots  # noqa: F401  (fixture)


def _read(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:], np.array([[float(v) for v in r] for r in rows[1:]])


def _agree(header, data, ref, names):
    assert_agree(data[:, 0], {name: data[:, header.index(name)] for name in names}, ref, names)


def test_simulate_defaults_follow_fmpy_and_the_csv_names_the_fmu_variables(c_fmus, tmp_path, capsys):
    out = tmp_path / "ball"
    assert main(["simulate", str(c_fmus["bouncing_ball"]), "--out", str(out)]) == 0
    header, rows, data = _read(out / "result.csv")
    assert header == ["time", "h", "v", "bounces", "falling"]        # the FMU's outputs, its names
    ref = fmpy.simulate_fmu(str(c_fmus["bouncing_ball"]))            # fmpy's defaults: same grid
    # fmpy's default interval: stepSize 1 ms doubled while more than 1000 intervals -> 4 ms (plus its event rows)
    assert data[-1, 0] == pytest.approx(3.0) and len(data) == 751 and ref["time"][1] == pytest.approx(data[1, 0])
    assert {r[header.index("falling")] for r in rows} == {"0", "1"}  # booleans as 0/1
    assert all("." not in r[header.index("bounces")] for r in rows)  # integers as integers
    _agree(header, data, ref, ["h", "v", "bounces", "falling"])
    assert (out / "outputs.png").stat().st_size > 0
    assert "result.csv: 751 rows" in capsys.readouterr().err


def test_simulate_with_an_input_file_start_values_and_an_output_file(c_fmus, tmp_path):
    inputs = tmp_path / "in.csv"
    inputs.write_text("time,n_in,on,k\n0,0,false,1\n1,0,false,1.5\n1,3,false,1.5\n2,3,true,2\n"
                      "2.5,3,true,2.25\n2.5,-2,true,2.25\n4,-2,true,3\n")
    target = tmp_path / "elsewhere" / "io.csv"
    assert main(["simulate", str(c_fmus["discrete_io"]), "--input-file", str(inputs), "--output-file", str(target),
                 "--out", str(tmp_path / "o"), "--no-plots", "--stop-time", "3"]) == 0
    header, _, data = _read(target)
    assert header[:5] == ["time", "y", "doubled", "mode", "flag"] and data[-1, 0] == pytest.approx(3.0)
    assert not (tmp_path / "o" / "outputs.png").exists()
    sig = np.array([(0, 0, 1, False), (1, 0, 1.5, False), (1, 3, 1.5, False), (2, 3, 2, True),
                    (2.5, 3, 2.25, True), (2.5, -2, 2.25, True), (4, -2, 3, True)],
                   dtype=[("time", float), ("n_in", np.int32), ("k", float), ("on", np.bool_)])
    ref = fmpy.simulate_fmu(str(c_fmus["discrete_io"]), input=sig, stop_time=3)
    _agree(header, data, ref, ["y", "doubled", "mode", "flag"])
    # start values: a parameter of the ball, and the terminateSimulation it causes
    ball = tmp_path / "ball.csv"
    assert main(["simulate", str(c_fmus["bouncing_ball"]), "--start-values", "e", "0.5", "max_bounces", "2",
                 "--output-file", str(ball), "--no-plots", "--output-interval", "0.001"]) == 0
    header, _, data = _read(ball)     # the last row: the 2nd impact, with the count after it
    assert data[-1, header.index("bounces")] == 2 and data[-2, header.index("bounces")] == 1 and data[-1, 0] < 1.0


def test_simulate_a_co_simulation_fmu_from_pythonfmu3_against_fmpy(pythonfmu_robots, tmp_path):
    inputs = tmp_path / "cmd.csv"
    inputs.write_text("time,cmd.lin,cmd.ang\n0,0.5,30\n1,0.5,30\n1,0.2,-45\n2,0.2,-45\n")
    out = tmp_path / "robot"
    assert main(["simulate", str(pythonfmu_robots["fmi3"]), "--fmi-type", "CoSimulation", "--input-file", str(inputs),
                 "--start-values", "start.heading", "10", "--out", str(out), "--no-plots"]) == 0
    header, _, data = _read(out / "result.csv")
    assert header[:4] == ["time", "pose.x_mm", "pose.y_mm", "pose.heading"]
    sig = np.array([(0, 0.5, 30), (1, 0.5, 30), (1, 0.2, -45), (2, 0.2, -45)],
                   dtype=[("time", float), ("cmd.lin", float), ("cmd.ang", float)])
    ref = fmpy.simulate_fmu(str(pythonfmu_robots["fmi3"]), input=sig, start_values={"start.heading": 10.0},
                            validate=False)      # pythonfmu3 0.3.4 declares no independent variable
    _agree(header, data, ref, ["pose.x_mm", "pose.y_mm", "pose.heading"])
    # Both step the FMU's own doStep on the same grid with the same inputs, so they agree to rounding
    # (3e-13 mm measured), not only within 2 % of the range: a wrong unit scale or input timing of any
    # size shows here.
    assert len(data) == len(ref)
    for name in ("pose.x_mm", "pose.y_mm", "pose.heading"):
        assert np.max(np.abs(data[:, header.index(name)] - ref[name])) < 1e-9, name
    assert data[0, header.index("pose.heading")] == 10.0


@pytest.mark.parametrize("args, expected", [
    (["nope.fmu"], "plant FMU not found"),
    (["BALL", "--start-values", "e"], "--start-values takes NAME VALUE pairs"),
    (["BALL", "--start-values", "e", "abc"], "'abc' is not a number"),
    (["BALL", "--input-file", "BAD"], "the first line must be 'time,NAME,...'"),
    (["BALL", "--input-file", "NOT_INPUT"], "'h' is not an input of the FMU"),
    (["BALL", "--output-variables", "nope"], "lacks variable 'nope'"),
    (["BALL", "--fmi-type", "CoSimulation"], "no CoSimulation interface"),
    (["BALL", "--stop-time", "-1"], "stop time must be a number of seconds after the start time"),
])
def test_simulate_bad_input_exits_2_with_one_line(c_fmus, tmp_path, capsys, args, expected):
    (tmp_path / "bad.csv").write_text("t,x\n0,1\n")
    (tmp_path / "not_input.csv").write_text("time,h\n0,1\n")
    subst = {"BALL": str(c_fmus["bouncing_ball"]), "BAD": str(tmp_path / "bad.csv"),
             "NOT_INPUT": str(tmp_path / "not_input.csv"), "nope.fmu": str(tmp_path / "nope.fmu")}
    rc = main(["simulate", *[subst.get(a, a) for a in args], "--out", str(tmp_path / "out"), "--no-plots"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and err[0].startswith("wmr-cosim: error: ") and expected in err[0], err
    assert not (tmp_path / "out" / "result.csv").exists()


def test_simulate_records_the_row_at_the_terminating_event(c_fmus, tmp_path, capsys):
    """stair_stop.c terminates in the event iteration at t = 9 s (counter 10, s = 45): the CSV's last
    row is that time with the values after the event (tests/plant/test_events.py compares with fmpy)."""
    out = tmp_path / "stair"
    assert main(["simulate", str(c_fmus["stair_stop3"]), "--out", str(out), "--no-plots"]) == 0
    header, rows, data = _read(out / "result.csv")
    assert header == ["time", "s", "counter"]
    assert rows[-1][2] == "10" and data[-1, 0] == pytest.approx(9.0) and data[-1, 1] == pytest.approx(45.0)
    assert "(terminated by the FMU at t = 9 s)" in capsys.readouterr().err


def test_simulate_aliases_and_arrays_through_the_command_line(c_fmus, tmp_path, capsys):
    """--output-variables under alias and array names (a whole array as its elements, as fmpy records
    it), --input-file with element columns, --start-values of an array as one word; fmpy on the same."""
    (tmp_path / "in.csv").write_text("time,u[1],u[2],u[3]\n0,1,2,4\n3,1,2,4\n")
    out = tmp_path / "arr"
    assert main(["simulate", str(c_fmus["array_gain3"]), "--input-file", str(tmp_path / "in.csv"),
                 "--start-values", "k", "1 3", "--output-variables", "Y", "x[2]", "--out", str(out), "--no-plots",
                 "--relative-tolerance", "1e-10"]) == 0
    header, _, data = _read(out / "result.csv")
    assert header == ["time", "Y[1,1]", "Y[1,2]", "Y[1,3]", "Y[2,1]", "Y[2,2]", "Y[2,3]", "x[2]", "u[1]", "u[2]", "u[3]"]
    ref = fmpy.simulate_fmu(str(c_fmus["array_gain3"]), start_values={"k": "1 3"}, output=["Y", "x"],
                            relative_tolerance=1e-10, output_interval=0.01)
    np.testing.assert_allclose(ref["time"], data[:, 0], atol=1e-9)
    # CVode against CVode, both at rtol 1e-10, on time constants >= 1/3 s (tests/plant/test_fmi3_names.py)
    assert np.max(np.abs(data[:, header.index("Y[2,1]")] - ref["Y"][:, 1, 0])) < 1e-6
    assert np.max(np.abs(data[:, header.index("x[2]")] - ref["x"][:, 1])) < 1e-6
    out = tmp_path / "alias"
    assert main(["simulate", str(c_fmus["alias_inertia3"]), "--output-variables", "J1.phi", "w",
                 "--start-values", "J1.J", "2", "--out", str(out), "--no-plots"]) == 0
    header, _, data = _read(out / "result.csv")
    assert header == ["time", "J1.phi", "w", "tau"]
