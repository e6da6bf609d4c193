"""``wmr-cosim build --library DIR --model NAME``: a user's own Modelica (package folder or single
.mo file) builds into the four FMUs and runs through ``wmr-cosim run``; bad input is one line, exit 2."""

from __future__ import annotations

import math
import shutil
import zipfile
from pathlib import Path

import pytest

from orchestrate.cli import main
from orchestrate.results.result import SimulationResult
from orchestrate.testing import assert_converges

USER_LIB = Path(__file__).resolve().parents[1] / "studies" / "data" / "UserLib"


@pytest.mark.parametrize("as_file", [False, True])
def test_a_users_plant_builds_and_runs(tmp_path, capsys, as_file):
    lib = USER_LIB
    if as_file:
        lib = tmp_path / "UserLib.mo"
        shutil.copy(USER_LIB / "package.mo", lib)
    out = tmp_path / "fmus"
    assert main(["build", "--library", str(lib), "--model", "UserLib.SlipUnicycle", "--out", str(out)]) == 0
    names = sorted(p.name for p in out.glob("*.fmu"))
    assert names == [f"SlipUnicycle_{v}.fmu" for v in ("CS2", "CS3", "ME2", "ME3")]
    md = zipfile.ZipFile(out / "SlipUnicycle_ME3.fmu").read("modelDescription.xml").decode()
    assert 'name="slip"' in md and 'causality="parameter"' in md
    # the paper's regulator on the user's plant: slip 0.9 scales the gains, it still converges
    run = tmp_path / "run"
    assert main(["run", "--plant", str(out / "SlipUnicycle_ME3.fmu"), "--initial", "1", "-1", "0.5",
                 "--stop-time", "40", "--out", str(run), "--no-plots", "--quiet"]) == 0
    res = SimulationResult.from_csv(run / "result.csv", {"setpoint": [0.0, 0.0, 0.0]})
    assert_converges(res, position_tol=0.01, heading_tol=math.radians(1.0))
    # a second build of unchanged sources is a no-op
    capsys.readouterr()
    assert main(["build", "--library", str(lib), "--model", "UserLib.SlipUnicycle", "--out", str(out)]) == 0
    assert "SlipUnicycle up to date" in capsys.readouterr().err


@pytest.mark.parametrize("argv, cause", [
    (["--library", str(USER_LIB)], "name the model(s)"),
    (["--library", str(USER_LIB), "--model", "Tank"], "model Tank is not in package UserLib (write UserLib.Tank?)"),
    (["--library", "/nonexistent/Lib", "--model", "Lib.M"], "library not found: /nonexistent/Lib"),
    (["--library", str(USER_LIB), "--model", "UserLib.Nope"], "model UserLib.Nope not found"),
])
def test_bad_input_is_one_line_exit_2(tmp_path, capsys, argv, cause):
    assert main(["build", *argv, "--out", str(tmp_path / "fmus")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and cause in err[0], err
    assert not (tmp_path / "fmus").exists() or not list((tmp_path / "fmus").glob("*.fmu"))
