"""``wmr-cosim simulate --progress`` draws one bar for an FMU and for an SSP system (review: the SSP's
open loop drew none). Reference: what a terminal receives -- the command runs on a pseudo-terminal
(``tests/terminal.py``) and its stderr bytes are read back; ``--quiet`` leaves no bar."""

from __future__ import annotations

import re
import zipfile
from pathlib import Path
from xml.etree import ElementTree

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


def _with_stop_time(fmu: Path, out: Path, stop: str) -> Path:
    """A copy of ``fmu`` whose ``<DefaultExperiment>`` also says ``stopTime=stop`` (the project's FMUs
    give none)."""
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "modelDescription.xml":
                text, n = re.subn(r"<DefaultExperiment", f'<DefaultExperiment stopTime="{stop}"', data.decode(), 1)
                assert n == 1
                data = text.encode()
            dst.writestr(info, data)
    return out


@pytest.mark.parametrize("kind", ["fmu", "ssp"])
def test_simulate_bar_without_stop_time_runs_to_the_default_experiment(kind, targets, tmp_path, monkeypatch, capsys):
    """Without --stop-time the bar's total is the stop time the run takes from the default experiment
    (review: it was drawn with total 0). Reference: the ``stopTime`` attribute of the archive's own XML,
    read here by ElementTree -- for the FMU a value this test writes into a copy's modelDescription.xml,
    for the SSP the one ``export-ssp`` wrote into SystemStructure.ssd -- not through the project's readers."""
    if kind == "fmu":
        path = _with_stop_time(targets["fmu"], tmp_path / "Kinematic_CS2.fmu", "3.5")
        with zipfile.ZipFile(path) as zf:
            node = ElementTree.fromstring(zf.read("modelDescription.xml")).find("DefaultExperiment")
    else:
        path = targets["ssp"]
        with zipfile.ZipFile(path) as zf:
            node = ElementTree.fromstring(zf.read("SystemStructure.ssd")).find(
                "{http://ssp-standard.org/SSP1/SystemStructureDescription}DefaultExperiment")
    stop = float(node.get("stopTime"))
    assert stop > 1.0          # not the 1 s fallback: the default experiment is what the bar shows
    monkeypatch.setattr(progress, "BAR_DELAY", 0.0)
    seen: list[float] = []
    call = progress.TimeBar.__call__
    monkeypatch.setattr(progress.TimeBar, "__call__", lambda self, t: (seen.append(t), call(self, t))[1])
    assert main(["simulate", str(path), "--no-plots", "--progress", "--out", str(tmp_path / "o")]) == 0
    err = capsys.readouterr().err
    # tqdm redraws at most every 0.1 s, so only the first draw is sure to be there: its total is checked
    assert re.search(rf"simulate: +\d+%\|.*\| t=\d+\.\d\d/{stop:.2f} s", err), err
    assert seen and seen[-1] == pytest.approx(stop), seen[-5:]
