"""``wmr-cosim simulate --progress`` draws one bar for an FMU and for an SSP system (review: the SSP's
open loop drew none). Reference: what a terminal receives -- the command runs on a pseudo-terminal
(``tests/terminal.py``) and its stderr bytes are read back; ``--quiet`` leaves no bar."""

from __future__ import annotations

import re

import pytest

from orchestrate.cli import main
from orchestrate.scenario.scenario import PROJECT_FMU_DIR
from terminal import run_on_terminal


@pytest.fixture
def targets(built_fmus, tmp_path):
    ssp = tmp_path / "loop.ssp"
    assert main(["export-ssp", "--out", str(ssp)]) == 0     # Kinematic_CS2 + DixonController_CS2
    return {"fmu": PROJECT_FMU_DIR / "Kinematic_CS2.fmu", "ssp": ssp}


@pytest.mark.parametrize("kind", ["fmu", "ssp"])
def test_simulate_draws_its_time_bar_on_a_terminal(kind, targets, tmp_path):
    # 20000 steps: long enough (about a second or more) for the bar's 0.5 s delay (BAR_DELAY) to pass
    argv = ["simulate", str(targets[kind]), "--stop-time", "200", "--output-interval", "0.01", "--no-plots",
            "--out", str(tmp_path / kind)]
    run = run_on_terminal(argv + ["--progress"], timeout=120)
    assert run.rc == 0, run.stderr
    # tqdm's "simulate: 100%|####| t=200.00/200.00 s [...]", redrawn with \r; the last draw reaches the stop
    assert re.search(r"simulate: +\d+%\|.*\| t=200\.00/200\.00 s", run.stderr), run.stderr
    assert "simulate:" not in run.stdout
    quiet = run_on_terminal(argv + ["--progress", "--quiet"], timeout=120)
    assert quiet.rc == 0 and "simulate:" not in quiet.stderr, quiet.stderr
