"""The CLI imports what a subcommand needs (issue 22's start-up; the figures are in
``benchmarks/bench_startup.py``): ``wmr-cosim --help`` loads nothing but the parser's own modules;
``run`` of built FMUs without plots loads neither the compiler, nor matplotlib, nor scipy, nor tqdm
(~0.2 s, 0.6 s, 0.3 s and 0.05 s of CPU), nor another subcommand's modules; ``simulate --no-plots``
loads no matplotlib; a progress bar's tqdm is imported only once the run has lasted its delay."""

from __future__ import annotations

import io
import json
import subprocess
import sys
import time
import types

import pytest

from c_fmus import c_fmus  # noqa: F401  (fixture)

PROBE = """
import json, sys
from orchestrate.cli import main
rc = main(sys.argv[1:])
print(json.dumps([rc, sorted(sys.modules)]))
"""

#: Packages no start-up of ``run`` or ``simulate --no-plots`` may load: plots, ODE solvers and
#: optimizers, the cluster, the Modelica compiler, linearization.
HEAVY = ("matplotlib", "PIL", "scipy", "dask", "distributed", "casadi", "pymoca", "control", "pandas")


def _loaded(*argv: str) -> tuple[int, list[str]]:
    out = subprocess.run([sys.executable, "-c", PROBE, *argv], capture_output=True, text=True, timeout=300, check=True)
    rc, modules = json.loads(out.stdout.strip().splitlines()[-1])
    return rc, modules


def _packages(modules: list[str]) -> set[str]:
    return {m.split(".")[0] for m in modules}


def _project(modules: list[str], *prefixes: str) -> list[str]:
    return [m for m in modules if m.startswith(prefixes)]


def test_top_level_help_loads_only_the_parser():
    rc, modules = _loaded("--help")
    assert rc == 0
    assert not _packages(modules) & {*HEAVY, "numpy", "fmpy", "lxml", "attrs", "tqdm", "tomli_w"}
    # what it achieved: the package root, the CLI and the error module (ArgumentParser), no subcommand
    assert _project(modules, "orchestrate") == ["orchestrate", "orchestrate.cli", "orchestrate.errors"]


def test_run_without_plots_loads_no_compiler_plots_or_ode_solver(built_fmus, tmp_path):
    rc, modules = _loaded("run", "--compiled", "--stop-time", "2", "--no-plots", "--quiet", "--out", str(tmp_path / "o"))
    assert rc == 0
    assert not _packages(modules) & {*HEAVY, "tqdm"}
    assert _project(modules, "orchestrate.compiler", "orchestrate.studies", "orchestrate.cli.") == \
        ["orchestrate.cli.progress", "orchestrate.cli.run"]      # progress: stdlib only, tqdm at a bar


def test_default_run_with_its_progress_bar_but_no_plots_loads_neither_tqdm_nor_matplotlib(built_fmus, tmp_path):
    # not --quiet: the progress bar is asked for; the run ends before its 2 s delay, so tqdm is never imported
    rc, modules = _loaded("run", "--stop-time", "2", "--no-plots", "--out", str(tmp_path / "o"))
    assert rc == 0
    assert not _packages(modules) & {*HEAVY, "tqdm"}
    assert _project(modules, "orchestrate.compiler", "orchestrate.studies", "orchestrate.cli.") == \
        ["orchestrate.cli.progress", "orchestrate.cli.run"]      # progress: stdlib only, tqdm at a bar


def test_plots_load_matplotlib_only_when_drawn(built_fmus, tmp_path):
    rc, modules = _loaded("run", "--stop-time", "2", "--quiet", "--out", str(tmp_path / "o"))
    assert rc == 0 and "matplotlib" in _packages(modules)
    assert not _project(modules, "orchestrate.compiler", "scipy.integrate")


@pytest.mark.parametrize("fmu", ["bouncing_ball", "bouncing_ball3"])
def test_simulate_without_plots_loads_no_matplotlib_compiler_or_cluster(c_fmus, tmp_path, fmu):
    rc, modules = _loaded("simulate", str(c_fmus[fmu]), "--no-plots", "--out", str(tmp_path / "o"))
    assert rc == 0 and (tmp_path / "o" / "result.csv").is_file()
    assert not _packages(modules) & {*HEAVY, "tqdm"}       # CVode is fmpy's SUNDIALS, not scipy
    # the run did integrate with CVode: it ran in the simulation process (issue 26), which imported
    # fmpy.sundials there, so the proof is its record: the bytes of an explicit --solver cvode run,
    # not those of rk4 (which differ: the comparison can fail)
    def csv(solver: str) -> bytes:
        assert _loaded("simulate", str(c_fmus[fmu]), "--no-plots", "--solver", solver, "--out", str(tmp_path / solver))[0] == 0
        return (tmp_path / solver / "result.csv").read_bytes()
    got = (tmp_path / "o" / "result.csv").read_bytes()
    assert got == csv("cvode") and got != csv("rk4")
    assert _project(modules, "orchestrate.compiler", "orchestrate.studies", "orchestrate.cli.") == \
        ["orchestrate.cli.progress", "orchestrate.cli.simulate"]


def test_simulate_with_plots_draws_outputs_png_with_matplotlib(c_fmus, tmp_path):
    rc, modules = _loaded("simulate", str(c_fmus["bouncing_ball"]), "--out", str(tmp_path / "o"))
    assert rc == 0 and "matplotlib" in _packages(modules)
    assert (tmp_path / "o" / "outputs.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


class _Terminal(io.StringIO):
    """A stderr that says it is a terminal (tqdm draws no bar on anything else)."""

    def isatty(self) -> bool:
        return True


def _run_with_bar(fmu, monkeypatch, delay: float, stop_time: float) -> list[str]:
    """The lines a progress bar drew on a terminal during a run of ``stop_time`` s (3000 steps take ~0.2 s),
    the master's clock 100 s behind tqdm's (so the elapsed time shows which clock the bar counts from).

    The master's clock advances 10 ms per reading (it reads it once at the start and once per row until
    the bar appears), not with the wall clock: on a loaded machine the plant's initialization alone
    took over 50 ms, so a wall clock drew the bar at t = 0 and the test failed for the machine's load."""
    import itertools

    from orchestrate import DixonGains, DixonRegulator, open_plant
    from orchestrate.cosim import master

    origin, readings = time.time() - 100.0, itertools.count()
    monkeypatch.setattr(master, "PROGRESS_DELAY", delay)
    monkeypatch.setattr(master, "time", types.SimpleNamespace(time=lambda: origin + 0.01 * next(readings)))
    term = _Terminal()
    monkeypatch.setattr(sys, "stderr", term)
    plant = open_plant(fmu)
    try:
        master.simulate(plant, DixonRegulator(DixonGains(), setpoint=(0.0, 0.0, 0.0)), stop_time=stop_time,
                        step=0.01, initial_pose=(-1.0, -1.0, 1.57), solver="rk4", progress=True)
    finally:
        plant.close()
    return [line for line in term.getvalue().split("\r") if line.strip()]


def test_the_progress_bar_appears_once_the_run_has_lasted_its_delay(built_fmus, monkeypatch):
    lines = _run_with_bar(built_fmus["Kinematic"]["ME3"], monkeypatch, 0.05, 30.0)
    # tqdm's bar (the master's bar_format), total = the stop time, first drawn after the delay: already
    # past t = 0 (no empty bar first), its elapsed time counted from the run's start by the master's clock
    assert lines and all("/30.00 s [" in line for line in lines)
    first = float(lines[0].split("t=")[1].split("/")[0])
    assert 0 < first < 30
    assert lines[0].split("[")[1].startswith("01:4")         # [elapsed<remaining], 100 s and a little


def test_no_progress_bar_on_a_run_shorter_than_its_delay(built_fmus, monkeypatch):
    assert _run_with_bar(built_fmus["Kinematic"]["ME3"], monkeypatch, 3600.0, 5.0) == []
