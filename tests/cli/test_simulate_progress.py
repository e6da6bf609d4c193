"""``wmr-cosim simulate --progress`` draws one bar for an FMU and for an SSP system (review: the SSP's
open loop drew none). Reference: what a terminal receives -- the command runs on a pseudo-terminal
(``tests/terminal.py``) and its stderr bytes are read back; ``--quiet`` leaves no bar."""

from __future__ import annotations

import re

import pytest

from orchestrate.cli import main, progress
from orchestrate.scenario.scenario import PROJECT_FMU_DIR
from terminal import run_on_terminal


@pytest.fixture
def targets(built_fmus, tmp_path):
    ssp = tmp_path / "loop.ssp"
    assert main(["export-ssp", "--out", str(ssp)]) == 0     # Kinematic_CS2 + DixonController_CS2
    return {"fmu": PROJECT_FMU_DIR / "Kinematic_CS2.fmu", "ssp": ssp}


@pytest.mark.parametrize("kind", ["fmu", "ssp"])
def test_simulate_feeds_its_time_bar_up_to_the_stop_time(kind, targets, tmp_path, monkeypatch, capsys):
    # In-process, so that what reaches the bar does not depend on the machine's speed: the bar waits
    # BAR_DELAY (0.5 s) before its first draw and tqdm redraws at most every 0.1 s, which an idle machine
    # running these 20000 steps in 0.3 s never reaches (a pseudo-terminal test passed only under load).
    # The bar is drawn at once (delay 0) and every time it is given is recorded.
    monkeypatch.setattr(progress, "BAR_DELAY", 0.0)
    seen: list[float] = []
    call = progress.TimeBar.__call__
    monkeypatch.setattr(progress.TimeBar, "__call__", lambda self, t: (seen.append(t), call(self, t))[1])
    argv = ["simulate", str(targets[kind]), "--stop-time", "200", "--output-interval", "0.01", "--no-plots",
            "--out", str(tmp_path / kind)]
    assert main(argv + ["--progress"]) == 0
    err = capsys.readouterr().err
    assert re.search(r"simulate: +\d+%\|.*\| t=\d+\.\d\d/200\.00 s", err), err     # the bar itself, on stderr
    assert len(seen) > 1 and seen == sorted(seen) and seen[-1] == pytest.approx(200.0), seen[-5:]
    seen.clear()
    assert main(argv + ["--progress", "--quiet"]) == 0
    assert "simulate:" not in capsys.readouterr().err


def test_simulate_draws_its_bar_on_a_terminal(targets, tmp_path):
    """On a pseudo-terminal (no --progress; the master's own bar): a run long enough for the bar's 0.5 s
    delay (100000 steps, about 2 s idle) shows it on stderr, none of it on stdout."""
    argv = ["simulate", str(targets["ssp"]), "--stop-time", "1000", "--output-interval", "0.01", "--no-plots",
            "--out", str(tmp_path / "t")]
    run = run_on_terminal(argv, timeout=240)
    assert run.rc == 0, run.stderr
    assert re.search(r"\d+%\|.*\| t=\d+\.\d\d/1000\.00 s", run.stderr), run.stderr
    assert "%|" not in run.stdout
