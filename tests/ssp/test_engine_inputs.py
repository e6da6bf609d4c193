"""What the engines' runners read, and how often: the archive's ``SystemStructure.ssd`` parsed once
per fmpy run, the FMUs' model descriptions taken from the loop that read them, and the master's
record read where the plant also outputs its commands.

References: fmpy's own ``read_ssd`` and ``read_model_description`` (counted or made to fail), and the
scenario's project FMUs (``fmus/Kinematic_CS2.fmu``, ``fmus/DixonController_CS2.fmu``)."""

from __future__ import annotations

import copy
import dataclasses
import zipfile

import numpy as np
import pytest

from engine_fmus import echo_plant, kinematic_cs2  # noqa: F401  (fixtures)
from orchestrate.scenario.project import ensure_project_fmu
from orchestrate.scenario.scenario import default_scenario, PROJECT_FMU_DIR
from orchestrate.ssp.export import CONTROLLER_FMU, SspExportError, loop_of_scenario, write_ssp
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


def test_the_engines_take_the_model_descriptions_the_loop_read(short_loop, monkeypatch):
    """loop_of_scenario read both FMUs' model descriptions: the FMI-2-CS check and libcosim's probe of
    the controller's first output use those, with fmpy's reader made to fail meanwhile."""
    import fmpy
    sc, loop = short_loop
    probed = E.controller_initial_outputs(loop, sc.initial)

    def no_second_reading(*a, **k):
        raise AssertionError(f"model description read again: {a}")
    monkeypatch.setattr(fmpy, "read_model_description", no_second_reading)
    E.check_fmi2_cs(loop)
    # WMR.Control.DixonController takes no sample in its initialization (docs/engines.md): 0, 0
    assert E.controller_initial_outputs(loop, sc.initial) == probed == (0.0, 0.0)


def test_the_fmi_check_reads_the_loops_description(short_loop):
    """The description carried by the loop is the one judged: an FMI 3.0 one is refused in one line."""
    sc, loop = short_loop
    plant = loop.components[0]
    fmi3 = copy.copy(plant.model_description)
    fmi3.fmiVersion = "3.0"
    other = dataclasses.replace(loop, components=(dataclasses.replace(plant, model_description=fmi3),
                                                  *loop.components[1:]))
    with pytest.raises(E.EngineError, match="plant FMU Kinematic_CS2.fmu is FMI 3.0"):
        E.check_fmi2_cs(other)
    E.check_fmi2_cs(dataclasses.replace(loop, components=tuple(
        dataclasses.replace(c, model_description=None) for c in loop.components)))   # read from the files


def test_a_component_read_from_its_file_is_checked_first(short_loop, tmp_path):
    """A component without the loop's description reads its FMU as the loop does: the archive checked
    before fmpy reads it (fmpy itself reads this one: its description is well formed), so an entry that
    escapes the archive is refused in one line. Reference: an archive written here with ``zipfile``."""
    _sc, loop = short_loop
    bad = tmp_path / "Escapes.fmu"
    with zipfile.ZipFile(loop.components[0].fmu) as zf:
        description = zf.read("modelDescription.xml")
    with zipfile.ZipFile(bad, "w") as zf:
        zf.writestr("modelDescription.xml", description)
        zf.writestr("../escape.txt", "x")
    comp = dataclasses.replace(loop.components[0], fmu=bad, model_description=None)
    with pytest.raises(SspExportError, match=r"cannot read the plant FMU: .*'\.\.' path component"):
        comp.read_model_description()


def test_the_masters_record_holds_the_commands_where_the_plant_outputs_v_omega(echo_plant, tmp_path):
    """A plant that outputs its own ``v``, ``omega`` makes the master record the controller's commands
    as ``v_cmd``, ``omega_cmd`` (cosim.master's layout): run_master must take those, the commands
    the plant held. Reference: the project's master on the archive, whose plant component has only
    the pose as outputs, with the controller FMU (an implementation of the law the master's Python
    run does not share): the two records agree to EXPLAINED_TOL, as in compare --engines."""
    ensure_project_fmu(PROJECT_FMU_DIR / CONTROLLER_FMU)
    fmu, iface = echo_plant
    sc = dataclasses.replace(default_scenario(), plant=str(fmu), interface=str(iface), step=0.01, stop_time=2.0)
    loop = loop_of_scenario(sc)
    python_law = E.run_master(sc, loop)
    on_ssp = E.run_master_ssp(write_ssp(loop, tmp_path / "loop.ssp"), loop)
    assert max(E.compare_runs(on_ssp, python_law, skip=0).values()) <= E.EXPLAINED_TOL
    # the plant's own v (half the command) is a different signal: taking it would be seen
    assert float(np.max(np.abs(python_law.values["v"]))) > 0.1
