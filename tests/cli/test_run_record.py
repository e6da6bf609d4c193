"""``run --record NAME ...`` and ``[record] names``: plant variables that are not roles, in result.csv.

References, none of them the recording code: the plant's own kinematics (5) -- the Kinematic FMU's
``der(x)`` and ``der(theta)`` are ``v cos(theta)`` and ``omega`` of the command it holds, i.e. the
controller's command of the row before (zero-order hold) -- the FMU's declared start value of a
parameter, and the run without ``--record`` (its columns must not move by one bit)."""

from __future__ import annotations

import numpy as np
import pytest

from orchestrate.cli import main
from orchestrate.plant.adapter import open_plant
from orchestrate.results.result import SimulationResult
from orchestrate.scenario.scenario import ScenarioError, default_scenario, load_scenario

RUN = ["run", "--stop-time", "2", "--no-plots", "--quiet"]


def test_recorded_columns_follow_the_kinematics_and_leave_the_others_alone(built_fmus, tmp_path):
    plain, rec = tmp_path / "plain", tmp_path / "rec"
    assert main(RUN + ["--out", str(plain)]) == 0
    assert main(RUN + ["--out", str(rec), "--record", "der(theta)", "der(x)"]) == 0
    a, b = SimulationResult.from_csv(plain / "result.csv"), SimulationResult.from_csv(rec / "result.csv")
    assert [n for n in b.names if n not in ("der(theta)", "der(x)")] == list(a.names)   # nothing renamed or lost
    for name in a.names:
        np.testing.assert_array_equal(b[name], a[name], err_msg=name)                # the run itself unchanged
    # the recorded values are the plant's: (5) with the command held since the row before. The FMU
    # computes v*cos(theta) in C and numpy in its own libm: a few ulp apart at most (|v| < 1 m/s)
    np.testing.assert_allclose(b["der(x)"][1:], b["v"][:-1] * np.cos(b["theta"][1:]), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(b["der(theta)"][1:], b["omega"][:-1])
    assert b["der(x)"][0] == 0.0        # before the first command the input is its start value, 0
    # in the order given, after the plant's roles and before the controller's signals (docs/cli_feedback.md)
    assert list(b.names) == list(a.names[:4]) + ["der(theta)", "der(x)"] + list(a.names[4:])


def test_a_parameter_is_recorded_at_its_declared_value(built_fmus, tmp_path):
    out = tmp_path / "rb"
    assert main(["run", "--plant", str(built_fmus["RigidBody"]["ME3"]), "--controller", "backstepping",
                 "--stop-time", "0.5", "--no-plots", "--quiet", "--out", str(out), "--record", "m", "der(v)"]) == 0
    res = SimulationResult.from_csv(out / "result.csv")
    plant = open_plant(built_fmus["RigidBody"]["ME3"])
    try:
        assert np.all(res["m"] == plant.start_value("m"))
    finally:
        plant.close()
    # the scenario written beside the run repeats it with the same record
    sc = load_scenario(out / "scenario.toml")
    assert sc.record_names == ("m", "der(v)")


@pytest.mark.parametrize("names, words", [
    (["dertheta"], ["no variable 'dertheta'", "der(theta)"]),       # a typo: the close names listed
    (["x"], ["already in result.csv as the role 'x'"]),
    (["v"], ["already a column of result.csv"]),                     # the controller's command column
    (["der(x)", "der(x)"], ["named twice"]),
])
def test_a_name_that_cannot_be_recorded_is_one_line_and_exit_2(names, words, built_fmus, tmp_path, capsys):
    out = tmp_path / "bad"
    assert main(RUN + ["--out", str(out), "--record", *names]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("wmr-cosim: error: record: "), err
    assert all(w in err[0] for w in words), err
    assert not (out / "result.csv").exists()                  # refused before anything was written


def test_the_record_table_of_a_scenario_is_checked(tmp_path):
    for text, word in (("[record]\nnames = 'der(x)'\n", "names"), ("[record]\nname = ['der(x)']\n", "names"),
                       ("[record]\nnames = ['']\n", "names"), ("engine = 'compiled'\n[record]\nnames = ['der(x)']\n",
                                                                 "engine = python")):
        f = tmp_path / "s.toml"
        f.write_text(text)
        with pytest.raises(ScenarioError, match=word):
            load_scenario(f)
    f.write_text("[record]\nnames = ['der(x)']\n")
    assert load_scenario(f).record_names == ("der(x)",)
    assert "record" not in default_scenario().to_toml()            # no [record]: the written file is as before
