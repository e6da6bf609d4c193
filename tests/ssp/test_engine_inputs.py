"""What the engines' runners read, and how often: the archive's ``SystemStructure.ssd`` parsed once
per fmpy run, the FMUs' model descriptions taken from the loop that read them, and the master's
record read where the plant also outputs its commands.

References: fmpy's own ``read_ssd`` and ``read_model_description`` (counted or made to fail), and the
scenario's project FMUs (``fmus/Kinematic_CS2.fmu``, ``fmus/DixonController_CS2.fmu``)."""

from __future__ import annotations

import dataclasses

import pytest

from engine_fmus import kinematic_cs2  # noqa: F401  (fixture)
from orchestrate.scenario.project import ensure_project_fmu
from orchestrate.scenario.scenario import default_scenario, PROJECT_FMU_DIR
from orchestrate.ssp.export import CONTROLLER_FMU, loop_of_scenario, write_ssp
from orchestrate.studies import engines as E


@pytest.fixture
def short_loop(kinematic_cs2):
    ensure_project_fmu(PROJECT_FMU_DIR / CONTROLLER_FMU)
    sc = dataclasses.replace(default_scenario(), step=0.01, stop_time=0.2)
    return sc, loop_of_scenario(sc)


def test_fmpy_runs_on_one_reading_of_the_archive(short_loop, tmp_path, monkeypatch):
    """Both components' .ssv values come from one read_ssd (fmpy's simulate_ssp reads it once more
    itself, through its own module's name, which is not counted here)."""
    import fmpy.ssp.simulation  # noqa: F401  (imported first: it keeps its own binding of read_ssd)
    import fmpy.ssp.ssd
    sc, loop = short_loop
    ssp = write_ssp(loop, tmp_path / "loop.ssp")
    calls = []
    real = fmpy.ssp.ssd.read_ssd
    monkeypatch.setattr(fmpy.ssp.ssd, "read_ssd", lambda *a, **k: calls.append(a) or real(*a, **k))
    run = E.run_fmpy(ssp)
    assert len(calls) == 1, calls
    assert len(run.time) == 20 and run.time[-1] == pytest.approx(0.2)
