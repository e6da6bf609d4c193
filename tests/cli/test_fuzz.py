"""Property-based fuzzing (Hypothesis) of the scenario parser and of the command line's argument handling.

Properties (issue 16):

* the scenario parser, given any TOML table (known keys with values of any type, unknown keys,
  nested tables) or any bytes, returns a scenario that validates or raises a one-line
  :class:`~orchestrate.scenario.schema.ScenarioError`; nothing else;
* ``wmr-cosim`` given any argument list built from the real options with hostile values exits
  with 0, with 2 and at most 3 lines on stderr, or (``inspect``, ``compare``, ``sweep``: a verdict) with 1;
  never a traceback or the internal-error line; and it writes nothing outside ``--out``.

The example counts are modest so the suite stays fast (the CLI examples run real, short runs).
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import tempfile
from pathlib import Path

import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from orchestrate.cli import main
from orchestrate.errors import BUG_HINT
from orchestrate.scenario.schema import TOP_LEVEL, ScenarioError
from orchestrate.scenario.scenario import Scenario, load_scenario

REPO = Path(__file__).resolve().parents[2]

# -- the scenario parser --------------------------------------------------------------------

_scalars = st.one_of(
    st.booleans(), st.integers(-10**20, 10**20),
    st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0.0, -0.0, 1e-300, 1e300, 0.01, 2.0, 30.0]),
    st.text(max_size=12), st.sampled_from(["sampled", "continuous", "rk4", "dop853", "python", "compiled", "auto",
                                           "native", "dixon", "aligned", "Kinematic_CS2.fmu", ""]),
)
_values = st.recursive(_scalars, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                         st.dictionaries(st.text(max_size=8), inner, max_size=3)),
                       max_leaves=6)
_keys = st.one_of(st.sampled_from(sorted(TOP_LEVEL)), st.text(max_size=10))
_tables = st.dictionaries(_keys, _values, max_size=6)


def _check_parse(path: Path) -> None:
    try:
        sc = load_scenario(path)
    except ScenarioError as exc:
        msg = str(exc)
        assert msg and "\n" not in msg, msg
        return
    assert isinstance(sc, Scenario)
    sc.validate()                                    # what was accepted satisfies the schema
    assert not isinstance(sc.stop_time, bool) and math.isfinite(sc.stop_time) and sc.stop_time > 0


@settings(max_examples=150, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])
@given(table=_tables)
def test_scenario_parser_accepts_or_refuses_in_one_line(table):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "s.toml"
        path.write_text(tomli_w.dumps(table))
        _check_parse(path)


@settings(max_examples=60, deadline=None, database=None)
@given(data=st.binary(max_size=300))
def test_scenario_parser_survives_any_bytes(data):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "s.toml"
        path.write_bytes(data)
        _check_parse(path)


#: Tables every key of which is valid (the parser must accept them and keep the values): without this
#: property, a parser that refused everything would pass the two above.
_finite = st.floats(-1e3, 1e3, allow_nan=False)
_valid_tables = st.fixed_dictionaries({}, optional={
    "stop_time": st.floats(0.5, 100.0), "step": st.sampled_from([0.001, 0.01, 0.05]),
    "mode": st.sampled_from(["sampled", "continuous"]), "solver": st.sampled_from(["cvode", "rk4", "dop853", "euler"]),
    "relative_tolerance": st.floats(1e-12, 1e-2),
    "engine": st.sampled_from(["python", "compiled"]), "loop": st.sampled_from(["auto", "python", "native"]),
    "initial": st.lists(_finite, min_size=3, max_size=3), "setpoint": st.lists(_finite, min_size=3, max_size=3),
    "animate": st.booleans(), "plant": st.sampled_from(["Kinematic_CS2.fmu", "Kinematic_ME3.fmu"]),
    "controller": st.fixed_dictionaries({"type": st.just("dixon")}, optional={
        "k": st.floats(0.1, 10.0), "alpha0": st.floats(0.1, 10.0), "alpha1": st.floats(0.1, 1.0),
        "delta_min": st.floats(1e-4, 1e-1)}),
    "sensors": st.fixed_dictionaries({}, optional={"seed": st.integers(0, 2**31)}),
}).filter(lambda t: t.get("mode") != "continuous" or t.get("solver", "dop853") == "dop853")   # (the rest: refused)


@settings(max_examples=80, deadline=None, database=None)
@given(table=_valid_tables)
def test_scenario_parser_accepts_every_valid_table_and_keeps_its_values(table):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "s.toml"
        path.write_text(tomli_w.dumps(table))
        sc = load_scenario(path)
    for key, value in table.items():
        got = getattr(sc, key)
        if key in ("initial", "setpoint"):
            assert tuple(got) == tuple(value), key
        elif key == "plant":
            assert Path(got).name == value
        elif isinstance(value, dict):
            assert {k: got[k] for k in value} == value, key
        else:
            assert got == value, key


# -- the command line -----------------------------------------------------------------------

_numbers = st.sampled_from(["1", "0", "-1", "-1e-3", "1e12", "1e-300", "nan", "inf", "-inf", "0.25", "2", "x", "",
                            "--", "1e400", "0x10", "true"])
_paths = st.sampled_from(["Kinematic_CS2.fmu", "Kinematic_ME3.fmu", str(REPO / "fmus" / "Kinematic_CS2.fmu"), "/etc/passwd", "/dev/zero", "missing.fmu", "",
                          ".", "/proc/self", "a" * 300, "../x", "scenario.toml", "result.csv"])

_RUN_OPTIONS = {
    "--k": _numbers, "--alpha0": _numbers, "--alpha1": _numbers, "--delta-min": _numbers, "--phase0": _numbers,
    "--stop-time": st.sampled_from(["0.05", "0.1", "0", "-1", "nan", "true", "1e-300", "x"]),
    "--step": st.sampled_from(["0.01", "0.05", "0", "-0.01", "1e-300", "inf", "x"]),
    "--mode": st.sampled_from(["sampled", "continuous", "fast", ""]),
    "--integrator": st.sampled_from(["rk4", "dop853", "euler"]),
    "--solver": st.sampled_from(["cvode", "rk4", "dop853", "euler", "radau"]),
    "--relative-tolerance": st.sampled_from(["1e-6", "0", "1", "nan", "-1e-3", "x"]),
    "--engine": st.sampled_from(["python", "compiled", "c"]),
    "--loop": st.sampled_from(["auto", "python", "native", "x"]),
    "--controller": st.sampled_from(["dixon", "aicardi", "teel", "nope", ""]),
    "--plant": _paths, "--interface": _paths,
}
_TRIPLES = ("--initial", "--setpoint")
_FLAGS = ("--compiled", "--animate", "--bogus", "-k")


@st.composite
def _run_argv(draw) -> list[str]:
    argv = ["run"]
    if draw(st.booleans()):
        argv.append(draw(st.sampled_from(["SCENARIO", "/dev/zero", "missing.toml", "/etc/passwd"])))
    for opt in draw(st.lists(st.sampled_from(sorted(_RUN_OPTIONS) + list(_TRIPLES) + list(_FLAGS)), max_size=4,
                             unique=True)):
        if opt in _RUN_OPTIONS:
            argv += [opt, draw(_RUN_OPTIONS[opt])]
        elif opt in _TRIPLES:
            argv += [opt, *draw(st.lists(_numbers, min_size=2, max_size=3))]
        else:
            argv.append(opt)
    if "--stop-time" not in argv:
        argv += ["--stop-time", "0.1"]                 # keep every example a short run
    return argv + ["--no-plots", "--quiet"]


#: Mostly usable inputs, so that a bad option is what an example tests (not always a missing file).
_results = st.sampled_from(["result.csv"] * 4 + ["missing.csv", "/dev/zero", "scenario.toml", ""])
_fmus = st.sampled_from([str(REPO / "fmus" / "Kinematic_CS2.fmu")] * 3 + ["/etc/passwd", "missing.fmu", "", "/dev/zero"])


@st.composite
def _other_argv(draw) -> list[str]:
    command = draw(st.sampled_from(["inspect", "compare", "sweep"]))
    if command == "inspect":
        return ["inspect", draw(st.one_of(_fmus, _paths))] + draw(st.sampled_from([[], ["--json"], ["--interface", "/dev/zero"],
                                                                 ["--interface", "SCENARIO"], ["--bogus"]]))
    if command == "compare":
        return ["compare", draw(_results), draw(_results)] + draw(st.sampled_from(
            [[], [], ["--no-plots"], ["--tol", "-1"], ["--tol", "nan"], ["--signals", ""], ["--signals", "x=y,,"], ["--time-tol", "1e400"]]))
    return ["sweep", "--n", draw(st.sampled_from(["0", "-1", "x", "1"])), "--plant", draw(_fmus), "--workers", "0",
            "--no-plots"] + draw(st.sampled_from([["--stop-time", "0.1"], ["--step", "0"], ["--controller", "nope"],
                                                  ["--stop-time", "-1"]]))


def _snapshot(folder: Path) -> dict[str, float]:
    return {str(p.relative_to(folder)): p.stat().st_mtime for p in folder.rglob("*")}


#: ``--out`` values: the sandbox's out/, or one that must be refused without writing anything.
_outs = st.sampled_from(["OUT"] * 3 + ["", " ", "scenario.toml", "/proc/self", "a" * 300, "scenario.toml/sub"])


def _check_cli(argv: list[str], out: str = "OUT") -> None:
    with tempfile.TemporaryDirectory() as tmp:
        sandbox = Path(tmp)
        (sandbox / "scenario.toml").write_text("stop_time = 0.1\n")
        (sandbox / "result.csv").write_text("time,x,theta\n0,1,0\n0.5,0.5,0.1\n1,0,0.2\n")
        argv = [str(sandbox / "scenario.toml") if a == "SCENARIO" else a for a in argv]
        if argv[0] != "inspect":
            argv += ["--out", str(sandbox / "out") if out == "OUT" else out]
        before = _snapshot(sandbox)
        fmus_before = _snapshot(REPO / "fmus")
        err, out = io.StringIO(), io.StringIO()
        cwd = os.getcwd()
        os.chdir(sandbox)
        try:
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
                rc = main(argv)
        finally:
            os.chdir(cwd)
        text = err.getvalue()
        assert "Traceback" not in text and BUG_HINT not in text, (argv, text)
        # 1 is a verdict, not an error: inspect (no plant kind satisfied), compare (FAIL), sweep (a run failed)
        assert rc in ((0, 1, 2) if argv[0] in ("inspect", "compare", "sweep") else (0, 2)), (argv, rc, text)
        if rc == 2:
            assert 1 <= len(text.strip().splitlines()) <= 3, (argv, text)
        after = _snapshot(sandbox)
        outside = {p for p in after if not p.startswith("out") and after[p] != before.get(p)}
        assert not outside, (argv, outside)
        assert _snapshot(REPO / "fmus") == fmus_before, argv


#: Each CLI example runs the command in a fresh sandbox; no example database is written into the repository.
_CLI = dict(deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])


@pytest.mark.usefixtures("built_fmus")
@settings(max_examples=25, **_CLI)
@given(argv=_run_argv(), out=_outs)
def test_run_arguments_exit_0_or_2_in_few_lines_and_write_only_out(argv, out):
    _check_cli(argv, out)


@pytest.mark.usefixtures("built_fmus")
@settings(max_examples=40, **_CLI)
@given(argv=_other_argv(), out=_outs)
def test_other_commands_exit_0_1_or_2_in_few_lines_and_write_only_out(argv, out):
    _check_cli(argv, out)


_VALID_RUN_OPTIONS = {
    "--k": st.sampled_from(["0.5", "1", "2"]), "--alpha0": st.sampled_from(["1", "3"]),
    "--alpha1": st.sampled_from(["0.2", "0.4"]), "--delta-min": st.sampled_from(["1e-3", "1e-2"]),
    "--step": st.sampled_from(["0.01", "0.05"]), "--solver": st.sampled_from(["cvode", "rk4", "dop853"]),
    "--relative-tolerance": st.sampled_from(["1e-6", "1e-8"]),
    "--loop": st.sampled_from(["auto", "python"]), "--plant": st.sampled_from(["Kinematic_CS2.fmu", "Kinematic_ME3.fmu"]),
}
_DIXON_GAINS = ("--k", "--alpha0", "--alpha1", "--delta-min")


@st.composite
def _valid_run_argv(draw) -> list[str]:
    argv = ["run", "--stop-time", "0.1", "--no-plots", "--quiet"]
    controller = draw(st.sampled_from(["dixon", "dixon", "aicardi", "teel"]))   # the Dixon gains are its own
    options = sorted(o for o in _VALID_RUN_OPTIONS if controller == "dixon" or o not in _DIXON_GAINS)
    argv += ["--controller", controller]
    for opt in draw(st.lists(st.sampled_from(options), max_size=4, unique=True)):
        argv += [opt, draw(_VALID_RUN_OPTIONS[opt])]
    return argv


@pytest.mark.usefixtures("built_fmus")
@settings(max_examples=8, **_CLI)
@given(argv=_valid_run_argv())
def test_valid_run_arguments_run_and_write_the_result(argv, tmp_path_factory):
    """The counterpart of the hostile-argument property: with only valid values ``run`` exits 0 and
    writes a completed result (a CLI refusing everything would pass the property above)."""
    import json

    out = tmp_path_factory.mktemp("valid-run") / "out"
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = main(argv + ["--out", str(out)])
    assert rc == 0, (argv, err.getvalue())
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["rows"] >= 3, (argv, summary)
    assert (out / "result.csv").read_text().count("\n") == summary["rows"] + 1
