"""libcosim runs in a child process (:func:`orchestrate.studies.engine_runners.run_libcosim`): a crash
inside libcosim or an FMU it loads, an ``exit()`` or an error ends the engine comparison with one line
naming it, and the study's process goes on. The child's work is replaced here by one that dies the way
a broken FMU makes libcosim die (a fatal signal sent to itself, ``os._exit``); the real libcosim path
through the child is the one tests/ssp/test_engines.py compares with fmpy's SSP runner and the master.
"""

from __future__ import annotations

import multiprocessing
import os
import signal

import pytest

from engine_fmus import kinematic_cs2  # noqa: F401  (fixture)
from orchestrate.cli import main
from orchestrate.studies import engine_runners
from orchestrate.studies.engine_checks import EngineError

pytestmark = pytest.mark.slow


def _segfault(ssp):
    os.kill(os.getpid(), signal.SIGSEGV)


def _exit(ssp):
    os._exit(3)


def _refuse(ssp):
    raise EngineError("libcosim could not load loop.ssp (its log above says why)")


def _boom(ssp):
    raise RuntimeError("bad_alloc\nsecond line")


@pytest.mark.parametrize("work, message", [
    (_segfault, r"^libcosim ended on loop\.ssp without a result: killed by SIGSEGV \(a crash inside libcosim or an FMU\)$"),
    (_exit, r"^libcosim ended on loop\.ssp without a result: exit code 3 \(an FMU called exit\(\)\?\)$"),
    (_refuse, r"^libcosim could not load loop\.ssp \(its log above says why\)$"),
    (_boom, r"^libcosim failed: bad_alloc$"),
], ids=["segfault", "exit", "engine-error", "other-error"])
def test_the_child_ends_in_one_line_and_this_process_goes_on(monkeypatch, tmp_path, work, message):
    monkeypatch.setattr(engine_runners, "_libcosim_rows", work)
    with pytest.raises(EngineError, match=message):
        engine_runners.run_libcosim(tmp_path / "loop.ssp")
    assert not multiprocessing.active_children()          # the child was reaped


def test_compare_engines_exits_2_naming_the_crash(monkeypatch, tmp_path, capfd, kinematic_cs2):
    """The command: exit code 2, one line of its own on stderr (beside the progress lines and what the
    child's fault handler writes), no result set committed (nothing half-written)."""
    monkeypatch.setattr(engine_runners, "_libcosim_rows", _segfault)
    out = tmp_path / "out"
    assert main(["compare", "--engines", "--out", str(out)]) == 2
    err = [line for line in capfd.readouterr().err.splitlines() if line.startswith("wmr-cosim")]
    assert err == ["wmr-cosim: error: libcosim ended on loop.ssp without a result: killed by SIGSEGV (a crash "
                   "inside libcosim or an FMU)"], err
    assert not (out / "engines.json").exists()
