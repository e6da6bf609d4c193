"""What every command says while it works (issue 23): bars and messages on stderr only, ``--quiet``
silences them, ``--verbose`` adds the debug messages, ``--progress`` draws the bars into a pipe.

References: the bytes a pseudo-terminal and a pipe receive from the command run as a user runs it
(a subprocess), and the ``logging`` module's own state read back after an in-process command."""

from __future__ import annotations

import inspect
import logging
import re
import subprocess

import pytest

from orchestrate.cli import main
from orchestrate.cli.progress import (LOGGER, Feedback, add_feedback_arguments, configure, entry_point,
                                      restores_logging)
from orchestrate.errors import ArgumentParser, UsageError
from terminal import CLI, run_on_terminal

#: A benchmark short enough for a test: one scenario, two laws (the default scenarios take ~10 s).
SCENARIO = "[[scenario]]\nname = 'near'\ninitial = [-0.3, 0.2, 0.4]\nstop_time = 3.0\nstep = 0.05\n"


def _in_a_pipe(argv: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run(CLI + argv, capture_output=True, text=True, timeout=300, stdin=subprocess.DEVNULL)


@pytest.fixture
def bench(tmp_path, built_fmus):
    f = tmp_path / "s.toml"
    f.write_text(SCENARIO)
    return ["benchmark-controllers", "--scenarios", str(f), "--controllers", "dixon,aicardi", "--no-plots",
            "--out", str(tmp_path / "b")]


def test_the_benchmark_draws_its_bar_on_a_terminal_and_its_conclusions_on_stdout(bench):
    term = run_on_terminal(bench)
    rc, err, out = term.rc, term.stderr, term.stdout
    assert rc == 0, err
    assert re.search(r"benchmark: .*\d/2 \[.*run/s\]", err), err          # tqdm's "benchmark: 1/2 [..run/s]"
    assert "\r" not in out and "run/s" not in out and out.startswith("benchmark: 2 law(s) x 1 scenario(s)"), out


def test_in_a_pipe_no_bar_unless_asked(bench):
    r = _in_a_pipe(bench)
    assert r.returncode == 0 and "\r" not in r.stderr and "benchmark:" not in r.stderr, r.stderr
    r = _in_a_pipe(bench + ["--progress"])
    assert r.returncode == 0 and re.search(r"benchmark: .*\d/2 \[", r.stderr), r.stderr
    assert "\r" not in r.stdout and "run/s" not in r.stdout           # the bar never reaches stdout


def test_quiet_leaves_the_result_only(bench):
    r = _in_a_pipe(bench + ["--quiet", "--progress"])             # --quiet wins over --progress
    assert r.returncode == 0 and r.stderr == "", r.stderr
    assert r.stdout.startswith("benchmark:")


def test_the_tuning_counts_its_runs_and_says_its_rounds_on_stderr(bench):
    r = _in_a_pipe(bench + ["--tune", "--budget", "4", "--workers", "0", "--limits", "0.5", "1.5", "--progress"])
    assert r.returncode == 0, r.stderr
    # 2 laws x 4 points x 1 scenario = 8 runs, counted as they end; the round lines are messages
    assert re.search(r"tuning: .*\d/8 \[", r.stderr) and "wmr-cosim: global round" in r.stderr, r.stderr
    assert "wmr-cosim: tuning 2 law(s): 4 points x 1 scenario(s) each, 8 runs" in r.stderr
    assert "global round" not in r.stdout and "\r" not in r.stdout
    assert r.stderr.count("wmr-cosim: warning: tuning budget: ") == 2        # budget 4 is too small for both
    q = _in_a_pipe(bench + ["--tune", "--budget", "4", "--workers", "0", "--quiet"])
    assert q.returncode == 0 and "global round" not in q.stderr and "tuning:" not in q.stderr
    assert q.stderr.count("wmr-cosim: warning: tuning budget: ") == 2        # a warning stays under --quiet


def test_motor_analysis_says_each_stage_before_it_runs(built_fmus, tmp_path):
    r = _in_a_pipe(["motor-analysis", "--no-plots", "--no-fmu-checks", "--out", str(tmp_path / "m")])
    assert r.returncode == 0, r.stderr
    lines = r.stderr.splitlines()
    assert [ln.split("]")[0] for ln in lines] == [f"wmr-cosim: motor-analysis [{i}/3" for i in (1, 2, 3)], lines
    assert r.stdout.startswith(f"{tmp_path / 'm'}/report.md: Kp = ") and "linearization" in r.stdout
    q = _in_a_pipe(["motor-analysis", "--no-plots", "--no-fmu-checks", "--out", str(tmp_path / "m"), "--quiet"])
    assert q.returncode == 0 and q.stderr == "", q.stderr


def test_motor_analysis_says_it_is_working_before_it_loads_python_control(built_fmus, tmp_path):
    # python-control's import takes seconds: the terminal is told first, and the line is gone at the end
    term = run_on_terminal(["motor-analysis", "--no-plots", "--no-fmu-checks", "--out", str(tmp_path / "m")])
    rc, err, out = term.rc, term.stderr, term.stdout
    assert rc == 0 and err.lstrip("\r").startswith("motor-analysis: working ..."), err
    assert err.index("working") < err.index("[1/3]") and err.rstrip(" ").endswith("\r"), err   # cleared at the end
    assert "working" not in out


def test_run_with_progress_draws_its_bar_into_a_pipe_and_verbose_says_what_runs(built_fmus, tmp_path):
    r = _in_a_pipe(["run", "--stop-time", "60", "--no-plots", "--out", str(tmp_path / "r"), "--progress", "--verbose"])
    assert r.returncode == 0, r.stderr
    assert re.search(r"run: .*t=\d+\.\d\d/60\.00 s", r.stderr), r.stderr
    assert "wmr-cosim: run: Kinematic_ME3.fmu (ME, FMI 3.0) under DixonRegulator" in r.stderr
    assert "\r" not in r.stdout and "run:" not in r.stdout


def test_build_counts_models_on_a_terminal_and_says_nothing_quiet(built_fmus):
    term = run_on_terminal(["build", "--model", "Kinematic"])
    rc, err, out = term.rc, term.stderr, term.stdout
    assert rc == 0 and "wmr-cosim: Kinematic up to date" in err and "Kinematic_ME3.fmu" in out, err
    r = _in_a_pipe(["build", "--model", "Kinematic", "--quiet"])
    assert r.returncode == 0 and r.stderr == "" and "Kinematic_ME3.fmu" in r.stdout


@pytest.mark.parametrize("command", ["build", "run", "sweep", "robustness", "benchmark-controllers", "motor-analysis",
                                     "compare-cascades", "simulate", "inspect", "compare"])
def test_every_command_takes_the_feedback_flags(command, capsys):
    assert main([command, "--help"]) == 0
    text = capsys.readouterr().out
    assert all(flag in text for flag in ("--quiet", "--verbose", "--progress")), text


def test_quiet_and_verbose_together_are_a_usage_error(capsys):
    assert main(["run", "--quiet", "--verbose"]) == 2
    assert "not allowed with argument" in capsys.readouterr().err


def test_configure_sets_the_levels_and_a_command_leaves_logging_as_it_found_it(capsys):
    logger = logging.getLogger(LOGGER)
    before = (list(logger.handlers), logger.level, logger.propagate)

    @restores_logging
    def command(**flags) -> Feedback:
        fb = configure(**flags)
        logging.getLogger("orchestrate.studies.x").info("info line")
        logging.getLogger("orchestrate.studies.x").debug("debug line")
        logging.getLogger("orchestrate.studies.x").warning("warning line")
        return fb

    assert command(quiet=True).disable is True
    err = capsys.readouterr()
    assert err.err == "wmr-cosim: warning: warning line\n" and err.out == ""
    assert command().disable is None                          # a terminal decides
    assert capsys.readouterr().err == "wmr-cosim: info line\nwmr-cosim: warning: warning line\n"
    assert command(verbose=True, force=True).disable is False
    assert "wmr-cosim: debug line" in capsys.readouterr().err
    assert (list(logger.handlers), logger.level, logger.propagate) == before
    # configured twice: one handler, not two (one line per message)
    p = ArgumentParser()
    add_feedback_arguments(p)
    configure(p.parse_args([]))
    configure(p.parse_args(["--verbose"]))
    try:
        logging.getLogger("orchestrate.y").info("once")
        assert capsys.readouterr().err == "wmr-cosim: once\n"
    finally:
        logger.handlers[:], logger.level, logger.propagate = before[0], before[1], before[2]


def test_an_entry_point_parses_configures_reports_and_leaves_logging_as_it_found_it(capsys):
    """What entry_point does before and around a command's body: the project's parser with the feedback
    flags, --help 0 and a usage error 2 (one line), the flags configured, a WmrCosimError one line and 2,
    the logger put back in every case; a command without feedback flags leaves logging alone."""
    logger = logging.getLogger(LOGGER)
    before = (list(logger.handlers), logger.level, logger.propagate)
    seen = []

    def arguments(p):
        p.add_argument("--n", type=int, required=True)

    def body(args, feedback):
        """``wmr-cosim demo --n N``: N."""
        seen.append((args.n, feedback.quiet, logger.level, list(logger.handlers)))
        if args.n < 0:
            raise UsageError("n must be >= 0")
        return args.n

    demo = entry_point("demo", "A demo command.", arguments)(body)
    assert demo.__name__ == "body" and demo.__doc__ == body.__doc__
    assert list(inspect.signature(demo).parameters) == ["argv"]
    assert demo(["--n", "3", "--quiet"]) == 3 and seen[-1][:3] == (3, True, logging.WARNING)
    assert (list(logger.handlers), logger.level, logger.propagate) == before
    assert demo(["--n", "-1"]) == 2 and capsys.readouterr().err == "wmr-cosim: error: n must be >= 0\n"
    assert (list(logger.handlers), logger.level, logger.propagate) == before
    assert demo(["--n", "x"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("wmr-cosim demo: error: ") and "--help" in err, err
    assert demo(["--help"]) == 0 and "A demo command." in capsys.readouterr().out and len(seen) == 2
    assert (list(logger.handlers), logger.level, logger.propagate) == before
    quiet_free = entry_point("demo", "A demo command.", arguments, feedback=False)(body)
    assert quiet_free(["--n", "1"]) == 1 and seen[-1] == (1, False, before[1], before[0])
    assert quiet_free(["--n", "1", "--quiet"]) == 2 and "unrecognized arguments: --quiet" in capsys.readouterr().err
