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


@pytest.fixture(scope="module")
def users_tank(tmp_path_factory) -> Path:
    """The folder of the user's tank FMUs, built once by ``wmr-cosim build --library`` for both variants
    below (one build makes all four FMUs; each test runs its own)."""
    out = tmp_path_factory.mktemp("users_tank") / "fmus"
    assert main(["build", "--library", str(USER_LIB), "--model", "UserLib.Tank", "--out", str(out)]) == 0
    return out


@pytest.mark.parametrize("variant", ["ME3", "CS2"])
def test_a_users_model_runs_open_loop_through_simulate(users_tank, tmp_path, variant):
    """The user's tank, built from its Modelica and run by ``wmr-cosim simulate`` with an input table:
    the reference is the closed form of ``A h' = q_in - c h`` (A = 2, c = 0.5, h(0) = 1), with the
    inflow switched from 0 to 1 at t = 2 s: h = e^(-t/4) before, then 2 + (h(2) - 2) e^(-(t-2)/4).
    The tolerance 1e-6 is well above the integrators' error (CVode at rtol 1e-9 on ME, the CS FMU's own
    integrator on CS: ~1e-8) and far below the effect of a wrong parameter or input (~1e-2)."""
    out = users_tank
    table = tmp_path / "inputs.csv"
    table.write_text("time,q_in\n0,0\n1.999999,0\n2,1\n10,1\n")
    csv = tmp_path / "tank.csv"
    assert main(["simulate", str(out / f"Tank_{variant}.fmu"), "--stop-time", "8", "--output-interval", "0.01",
                 "--input-file", str(table), "--output-file", str(csv), "--out", str(tmp_path / "sim"),
                 "--relative-tolerance", "1e-9", "--no-plots"]) == 0
    import numpy as np

    data = np.genfromtxt(csv, delimiter=",", names=True)
    t, h = data["time"], data["h"]
    h2 = math.exp(-0.5)
    expected = np.where(t < 2.0, np.exp(-t / 4.0), 2.0 + (h2 - 2.0) * np.exp(-(t - 2.0) / 4.0))
    keep = np.abs(t - 2.0) > 0.011          # the sample at the switch itself is the tables' business
    assert np.max(np.abs(h[keep] - expected[keep])) < 1e-6
