"""Bad input found by a fuzzing pass (issue 16): each case exits 2 with one line naming the cause,
no traceback, and writes nothing outside ``--out``; a run that fails keeps its rows.

Every case is run through ``orchestrate.cli.main`` (the console script's function) with stderr
captured; the stiff runs also have a wall-clock bound, since before the no-progress guard they hung.
"""

from __future__ import annotations

import os
import re
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from orchestrate.cli import main
from orchestrate.errors import WmrCosimError
from orchestrate.results.result import SimulationResult

QUICK = ["--no-plots", "--quiet", "--stop-time", "0.1"]


def one_line(capsys, rc: int, *causes: str) -> str:
    """Assert exit code 2 and one stderr line ``wmr-cosim: error: ...`` containing every cause."""
    err = capsys.readouterr().err
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("wmr-cosim: error: ") and "Traceback" not in err, err
    for cause in causes:
        assert cause in lines[0], (cause, lines[0])
    return lines[0]


def files_under(folder: Path) -> set[Path]:
    return {p for p in folder.rglob("*")}


def _rewrite_md(src: Path, dst: Path, edit) -> Path:
    """A copy of the FMU ``src`` with its modelDescription.xml replaced by ``edit(text) -> bytes``."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for info in zin.infolist():
            data = zin.read(info.filename)
            zout.writestr(info.filename, edit(data.decode()) if info.filename == "modelDescription.xml" else data)
    return dst


# -- --out ----------------------------------------------------------------------------------

@pytest.mark.parametrize("case, cause", [
    ("existing file", "exists and is not a folder"),
    ("under a file", "cannot create output folder"),
    ("300 characters", "has a file name of 300 bytes (at most 255)"),
    ("/proc/self", "output folder /proc/self is not writable"),
    ("empty", "'out' is an empty path"),
    ("blank", "'out' is an empty path"),
])
def test_bad_out(built_fmus, tmp_path, capsys, monkeypatch, case, cause):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("keep me")
    out = {"existing file": "afile", "under a file": "afile/sub", "300 characters": "a" * 300,
           "/proc/self": "/proc/self", "empty": "", "blank": " "}[case]
    before = files_under(tmp_path)
    one_line(capsys, main(["run", "--out", out, *QUICK]), cause)
    assert files_under(tmp_path) == before and (tmp_path / "afile").read_text() == "keep me"


@pytest.mark.parametrize("argv", [
    ["compare", "r.csv", "r.csv"], ["sweep", "--n", "1", "--workers", "0"], ["compare", "--toolchain"],
    ["compare", "--toolchain", "rumoca"], ["motor-analysis"], ["benchmark-controllers"], ["compare-cascades"], ["build"],
])
@pytest.mark.parametrize("out", ["", "  "])
def test_empty_out_of_every_command_is_a_usage_error(tmp_path, capsys, monkeypatch, argv, out):
    """Path("") is Path("."): `--out ""` wrote compare.md or a whole sweep into the current folder."""
    monkeypatch.chdir(tmp_path)
    rc = main([*argv, "--out", out])
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "the output folder is an empty path" in err, err
    assert not any(tmp_path.iterdir())


# -- scenario files -------------------------------------------------------------------------

@pytest.mark.parametrize("text, cause", [
    ("[start_values]\nfoo = {a = 1}\n", "'start_values.foo' must be a finite number"),
    ("start_values = 5\n", "'start_values' must be a table"),
    ("stop_time = true\n", "'stop_time' must be a positive number of seconds, got True"),
    ("step = true\n", "'step' must be a positive number of seconds, got True"),
    ('animate = "yes"\n', "'animate' must be true or false"),
    ('[controller]\ncompiled = "yes"\n', "'controller.compiled' must be true or false"),
    ('[start_values]\nx = "str"\n', "'start_values.x' must be a finite number"),
    ("step = 1e-300\n", "stop_time / step = 30 / 1e-300 s asks for 3e+301 rows"),
    ("stop_tme = 3\n", "unknown key 'stop_tme' (did you mean 'stop_time'?)"),
    ("[controller]\ndelta_mn = 3\n", "controller 'dixon': unknown key 'delta_mn' (did you mean 'delta_min'?)"),
])
def test_bad_scenario_file(built_fmus, tmp_path, capsys, text, cause):
    f = tmp_path / "s.toml"
    f.write_text(text)
    one_line(capsys, main(["run", str(f), "--out", str(tmp_path / "o"), "--no-plots", "--quiet"]), cause)
    assert not (tmp_path / "o").exists()


def test_dev_zero_and_a_huge_file_are_refused_at_once(tmp_path, capsys):
    one_line(capsys, main(["run", "/dev/zero", "--out", str(tmp_path / "o")]), "scenario /dev/zero is not a regular file")
    huge = tmp_path / "huge.toml"
    with open(huge, "wb") as fh:        # 50 MB, sparse: the old reader took 43 s and 816 MB for it
        fh.truncate(50 * 2**20)
    t0 = time.perf_counter()
    one_line(capsys, main(["run", str(huge), "--out", str(tmp_path / "o")]), "is larger than 1048576 bytes")
    assert time.perf_counter() - t0 < 2.0
    assert not (tmp_path / "o").exists()


# -- stiff and exploding loops: one line naming gains and step, rows kept, no hang ----------------

@pytest.mark.parametrize("args, rows_at_least, limit_s", [
    (["--k", "1e12"], 1, 30),
    (["--k", "1e12", "--mode", "continuous", "--stop-time", "2"], 1, 60),     # hung > 180 s before
    (["--k", "1e12", "--integrator", "dop853"], 1, 60),                        # hung > 120 s before
    (["--k", "1e12", "--engine", "compiled"], 1, 30),                          # FMICallException traceback before
    # 1/delta_d^2 of (14)-(16) leaves the doubles at t > 0: the rows before it are kept ("math range
    # error" before) ...
    (["--alpha0", "1e-150", "--delta-min", "0"], 1, 30),
    # ... or already at t = 0 (delta_d < 1e-154): no row to keep, the same one line
    (["--alpha0", "1e-300", "--delta-min", "0"], 0, 30),
])
def test_stiff_or_exploding_loop_ends_naming_gains_and_step(built_fmus, tmp_path, capsys, args, rows_at_least, limit_s):
    out = tmp_path / "o"
    t0 = time.perf_counter()
    rc = main(["run", *args, "--out", str(out), "--no-plots", "--quiet"])
    elapsed = time.perf_counter() - t0
    line = one_line(capsys, rc, "likely cause: the gains (k=", "step h = 0.01 s", "rows before it are in")
    assert elapsed < limit_s, elapsed
    gain = args[1]
    assert f"{args[0][2:].replace('-', '_')}={float(gain):.3g}" in line, line
    res = SimulationResult.from_csv(out / "result.csv")          # the rows so far are kept
    assert len(res) >= rows_at_least and np.all(np.isfinite(res.data))
    assert rows_at_least or len(res) == 0          # 0 means none: the failure is at t = 0, before any row
    assert f"the {len(res)} rows before it" in line


@pytest.mark.parametrize("mode", [["--mode", "continuous"], ["--integrator", "dop853", "--relative-tolerance", "1e-10"]])
def test_no_progress_guard_counts_steps_per_communication_step(built_fmus, tmp_path, capsys, monkeypatch, mode):
    """The guard's wiring, fast: with a budget of 3 solver steps, a one-interval run (step = stop_time
    = 20 s, which DOP853 crosses in tens of steps) stops on the guard, and with the real budget it completes."""
    args = ["run", *mode, "--stop-time", "20", "--step", "20", "--out", str(tmp_path), "--quiet", "--no-plots"]
    assert main(args) == 0
    capsys.readouterr()     # that run's own lines (at h = 20 s its held commands exceed the default [limits])
    monkeypatch.setattr("orchestrate.cosim.integrators.base.MAX_SOLVER_STEPS", 3)
    one_line(capsys, main(args), "no progress: the ODE solver took 3 steps", "without reaching t = 20 s")


def test_no_progress_guard_names_the_solver(built_fmus, tmp_path, capsys):
    rc = main(["run", "--k", "1e12", "--mode", "continuous", "--stop-time", "2", "--out", str(tmp_path), "--quiet",
               "--no-plots"])
    one_line(capsys, rc, "no progress: the ODE solver took 5000 steps")


# -- messages that name the cause --------------------------------------------------------------

def test_duplicate_value_references_are_named(built_fmus, tmp_path, capsys):
    """F14_dupvr.fmu of the fuzzing pass: the third variable takes the second's value reference."""
    def dup(md: str) -> bytes:
        spans = [m.span() for m in re.finditer(r'valueReference="\d+"', md)]
        second = md[spans[1][0]:spans[1][1]]
        return (md[:spans[2][0]] + second + md[spans[2][1]:]).encode()

    fmu = _rewrite_md(built_fmus["Kinematic"]["ME3"], tmp_path / "F14_dupvr.fmu", dup)
    line = one_line(capsys, main(["run", "--plant", str(fmu), "--out", str(tmp_path / "o"), *QUICK]), "F14_dupvr.fmu")
    assert "value reference" in line and "duplicate" in line


@pytest.mark.parametrize("command", ["run", "inspect"])
def test_garbage_interface_file_is_named(built_fmus, tmp_path, capsys, command):
    garbage = tmp_path / "garbage.toml"
    garbage.write_bytes(bytes(range(128, 256)) * 20)
    fmu = str(built_fmus["Kinematic"]["ME3"])
    argv = ["run", "--plant", fmu, "--interface", str(garbage), "--out", str(tmp_path / "o"), *QUICK] \
        if command == "run" else ["inspect", fmu, "--interface", str(garbage)]
    one_line(capsys, main(argv), f"interface {garbage} is not UTF-8 text")


@pytest.mark.parametrize("command", ["run", "inspect"])
def test_utf16_model_description_with_an_entity_is_refused(built_fmus, tmp_path, capsys, command):
    def utf16_entity(md: str) -> bytes:
        head, body = md.split("?>", 1)
        head = head.replace("UTF-8", "UTF-16").replace("utf-8", "UTF-16")
        body = body.replace('description="', 'description="&e; ', 1)
        return (head + '?>\n<!DOCTYPE fmiModelDescription [<!ENTITY e "ENTITY TEXT">]>' + body).encode("utf-16")

    fmu = _rewrite_md(built_fmus["Kinematic"]["ME3"], tmp_path / "u16.fmu", utf16_entity)
    argv = ["run", "--plant", str(fmu), "--out", str(tmp_path / "o"), *QUICK] if command == "run" else ["inspect", str(fmu)]
    one_line(capsys, main(argv), "declares a DTD or XML entities")
    assert "ENTITY TEXT" not in capsys.readouterr().out


# -- argument handling ------------------------------------------------------------------------

BAD = {
    "run": ["run", "--k", "0.1", "--stop-time", "0.1"],
    "compare": ["compare", "missing.csv", "missing2.csv"],
    "sweep": ["sweep", "--n", "1", "--plant", "missing.fmu"],
    "inspect": ["inspect", "missing.fmu"],
}


@pytest.mark.parametrize("command", sorted(BAD))
@pytest.mark.parametrize("where", ["before", "after"])
def test_debug_is_accepted_before_or_after_any_subcommand(built_fmus, tmp_path, monkeypatch, capsys, command, where):
    monkeypatch.chdir(tmp_path)
    argv = BAD[command]
    assert main(argv) == 2                       # without --debug: the one line
    capsys.readouterr()
    debug_argv = ["--debug", *argv] if where == "before" else [*argv, "--debug"]
    with pytest.raises(WmrCosimError):           # with it: the exception itself (its traceback)
        main(debug_argv)


def test_sweep_with_a_bad_plant_exits_2_before_any_run(tmp_path, capsys):
    out = tmp_path / "sweep"
    one_line(capsys, main(["sweep", "--n", "3", "--plant", "/etc/passwd", "--out", str(out), "--workers", "0"]),
             "not an FMU", "/etc/passwd")
    assert not out.exists()


def test_negative_numbers_in_exponent_form_are_values(built_fmus, tmp_path, capsys):
    """`--delta-min -1e-3` reaches the gain check (it was read as an option: a 12-line usage)."""
    one_line(capsys, main(["run", "--delta-min", "-1e-3", "--out", str(tmp_path / "a"), *QUICK]),
             "delta_min must be >= 0, got -0.001")
    assert main(["run", "--initial", "-1", "-1e-1", "-2E-1", "--out", str(tmp_path / "b"), *QUICK]) == 0
    res = SimulationResult.from_csv(tmp_path / "b" / "result.csv")
    np.testing.assert_array_equal(res.data[0, 1:4], [-1.0, -0.1, -0.2])


def test_usage_errors_are_one_line(capsys):
    for argv in (["run", "--bogus"], ["run", "--k"], ["sweep", "--n", "x"], ["compare"], [], ["nope"]):
        rc = main(argv)
        err = capsys.readouterr().err
        assert rc == 2 and len(err.strip().splitlines()) == 1 and "--help" in err, (argv, err)


def test_compare_with_a_one_row_reference(built_fmus, tmp_path, capsys):
    assert main(["run", "--out", str(tmp_path / "r"), *QUICK]) == 0
    lines = (tmp_path / "r" / "result.csv").read_text().splitlines()
    (tmp_path / "onerow.csv").write_text("\n".join(lines[:2]) + "\n")
    one_line(capsys, main(["compare", str(tmp_path / "r" / "result.csv"), str(tmp_path / "onerow.csv")]),
             "spanning no time")


# -- paths in scenarios -----------------------------------------------------------------------

def test_written_scenario_repeats_from_any_folder(built_fmus, tmp_path, monkeypatch):
    """The scenario.toml a run writes names the plant absolutely and out = '.', so it repeats the
    run from another folder, into its own folder (it failed before: the plant path was relative to
    where the first command ran)."""
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir(), b.mkdir()
    fmu = built_fmus["Kinematic"]["CS2"]
    os.symlink(fmu, a / "robot.fmu")
    monkeypatch.chdir(a)
    assert main(["run", "--plant", "robot.fmu", "--out", "results/x", *QUICK]) == 0
    first = (a / "results" / "x" / "result.csv").read_bytes()
    monkeypatch.chdir(b)
    assert main(["run", str(a / "results" / "x" / "scenario.toml"), "--quiet", "--no-plots"]) == 0
    assert (a / "results" / "x" / "result.csv").read_bytes() == first
    assert not any(b.iterdir())                   # nothing written where the second command ran


def test_relative_paths_in_a_scenario_are_relative_to_the_file(built_fmus, tmp_path, monkeypatch):
    cfg, elsewhere = tmp_path / "cfg", tmp_path / "elsewhere"
    cfg.mkdir(), elsewhere.mkdir()
    os.symlink(built_fmus["Kinematic"]["CS2"], cfg / "robot.fmu")
    (cfg / "run.toml").write_text('plant = "robot.fmu"\nout = "out/run1"\nstop_time = 0.1\n')
    monkeypatch.chdir(elsewhere)
    assert main(["run", str(cfg / "run.toml"), "--quiet", "--no-plots"]) == 0
    assert (cfg / "out" / "run1" / "result.csv").is_file() and not any(elsewhere.iterdir())
    # the scenario that run wrote repeats it into its own folder (its out is ".", not "out/run1" again)
    first = (cfg / "out" / "run1" / "result.csv").read_bytes()
    assert main(["run", str(cfg / "out" / "run1" / "scenario.toml"), "--quiet", "--no-plots"]) == 0
    assert (cfg / "out" / "run1" / "result.csv").read_bytes() == first and not (cfg / "out" / "run1" / "out").exists()
