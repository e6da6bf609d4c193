"""``wmr-cosim compare --engines``: the project's master against two engines it did not make, libcosim
(the Open Simulation Platform's C++ engine) and fmpy's SSP runner, on the exported archive.

References and why they are independent: libcosim and fmpy read the archive with their own SSP
parsers, instantiate and step the FMUs with their own FMI 2 code and move the values along the
connections themselves; the project's master reads no SSP at all. The controller in the archive is
the project's ``DixonController_CS2.fmu`` (``WMR.Control.DixonController``) in the command's test,
else the pythonfmu stand-in (``engine_fmus.py``: the Python law, sampling also at its initialization,
so libcosim's other start is covered); a pythonfmu plant replaces the project's in one test.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from engine_fmus import kinematic_cs2, ssp_fmus  # noqa: F401  (fixtures)
from orchestrate.cli import main
from orchestrate.scenario.scenario import default_scenario
from orchestrate.ssp.export import Connection, loop_of_scenario, write_ssp
from orchestrate.studies import engines as E

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def report(tmp_path_factory, kinematic_cs2):
    out = tmp_path_factory.mktemp("engines")
    assert main(["compare", "--engines", "--out", str(out)]) == 0    # the project's plant and controller FMUs
    return out


def test_the_three_agree_on_the_default_scenario_within_the_stated_tube(report):
    data = json.loads((report / "engines.json").read_text())
    assert data["passed"] is True
    for e in ("libcosim", "fmpy"):
        for s in E.SIGNALS:
            assert data["checked_deviation"][e][s] <= data["tube"][e][s], (e, s)
            # each engine's difference is its coupling: the master with it gives that engine's record
            assert data["explained"][e][s] <= E.EXPLAINED_TOL, (e, s)
    # the project's master on the archive (its reader, the controller FMU) is the Python law's run
    assert max(data["master_vs_python_law"].values()) <= E.EXPLAINED_TOL
    # the differences are real (a one-step delay at h = 10 ms), not zero: the tube is not vacuous
    assert data["max_deviation"]["libcosim"]["theta"] > 1e-4
    assert {p.name for p in report.iterdir() if not p.name.startswith(".")} == {
        "loop.ssp", "engines.json", "engines.md", *(f"engines_{s}.png" for s in E.SIGNALS)}
    assert data["fmus"] == {"plant": "Kinematic_CS2.fmu", "controller": "DixonController_CS2.fmu"}
    # WMR.Control.DixonController takes no sample in its initialization: libcosim's first command is 0
    assert data["couplings"]["libcosim"]["first_command"] == [0.0, 0.0]
    md = (report / "engines.md").read_text()
    assert "| libcosim: tube |" in md and "theta [rad]" in md


def _runs(h: float, stop: float, controller, plant=None):
    sc = dataclasses.replace(default_scenario(), step=h, stop_time=stop)
    loop = loop_of_scenario(sc, controller=controller, plant=plant)
    return sc, loop


def test_libcosim_and_fmpy_are_the_masters_law_behind_their_coupling(tmp_path, ssp_fmus):
    """libcosim's and fmpy's records as references for the master with each one's coupling (JacobiHold):
    the same plant FMU under the same doStep sequence and the same law, so only rounding is left
    (measured 4e-15; EXPLAINED_TOL 1e-9 is the plant's own integrator tolerance)."""
    sc, loop = _runs(0.01, 5.0, ssp_fmus["controller"])
    ssp = write_ssp(loop, tmp_path / "loop.ssp")
    coupled = E.couplings(loop, sc.initial)
    master = E.run_master(sc, loop)
    for engine, run in (("libcosim", E.run_libcosim(ssp)), ("fmpy", E.run_fmpy(ssp))):
        assert len(run.time) == 500 and run.time[0] == pytest.approx(0.01) and run.time[-1] == pytest.approx(5.0)
        held = E.run_master(sc, loop, coupling=coupled[engine])
        if engine == "libcosim":                 # the stand-in samples in its initialization: L(p_0)
            assert coupled[engine].first_command == pytest.approx(tuple(master.values[c][0] for c in E.COMMANDS),
                                                                  rel=1e-12)
        assert max(E.compare_runs(held, run).values()) <= E.EXPLAINED_TOL, engine
        # and the master's own coupling is measurably different from it
        assert max(E.compare_runs(master, run).values()) > 1e-3, engine


def test_the_engines_differences_are_first_order_in_the_step(tmp_path, ssp_fmus):
    """The tube's reason: a one-step delay is an O(h) perturbation of an exponentially stable loop.
    Halving h must halve each pose deviation (ratio 2 within 15 %; measured 1.99-2.04)."""
    dev = {}
    for h in (0.01, 0.005):
        sc, loop = _runs(h, 10.0, ssp_fmus["controller"])
        ssp = write_ssp(loop, tmp_path / f"loop_{h}.ssp")
        master = E.run_master(sc, loop)
        dev[h] = {"libcosim": E.compare_runs(master, E.run_libcosim(ssp)),
                  "fmpy": E.checked_deviation(master, E.run_fmpy(ssp), 2)}
    for e in ("libcosim", "fmpy"):
        for s in E.POSE:
            assert 1.7 <= dev[0.01][e][s] / dev[0.005][e][s] <= 2.3, (e, s, dev[0.01][e][s], dev[0.005][e][s])


def test_a_pythonfmu_plant_in_place_of_the_projects(tmp_path, ssp_fmus):
    """The plant of the archive written with pythonfmu (RK4 on 1 ms sub-steps, no units declared):
    the three engines agree within the tube and each engine is still the master behind its coupling."""
    sc = dataclasses.replace(default_scenario(), stop_time=10.0)
    rep = E.compare_engines(sc, tmp_path / "out", plant=ssp_fmus["plant"], controller=ssp_fmus["controller"],
                            plots=False)
    assert rep.passed, rep.summary_line()
    assert max(max(d.values()) for d in rep.explained.values()) <= E.EXPLAINED_TOL
    assert json.loads((tmp_path / "out" / "engines.json").read_text())["fmus"]["plant"] == "ForeignKinematic2.fmu"


def test_a_swapped_connection_is_caught(tmp_path, ssp_fmus):
    """plant.x wired to controller.y and plant.y to controller.x: libcosim then runs another loop, and the
    comparison says so (far outside the tube and far from the master behind libcosim's coupling)."""
    sc, loop = _runs(0.01, 5.0, ssp_fmus["controller"])
    swapped = tuple(Connection("plant", {"x": "y", "y": "x"}.get(c.start_connector, c.start_connector),
                               c.end_element, c.end_connector) if c.start_element == "plant" else c
                    for c in loop.connections)
    ssp = write_ssp(dataclasses.replace(loop, connections=swapped), tmp_path / "swapped.ssp")
    run = E.run_libcosim(ssp)
    master = E.run_master(sc, loop)
    dev = E.compare_runs(master, run)
    tube = E.tube_of(master, run, 0.01)
    assert any(dev[s] > tube[s] for s in E.SIGNALS)
    held = E.run_master(sc, loop, coupling=E.couplings(loop, sc.initial)["libcosim"])
    assert max(E.compare_runs(held, run).values()) > 1e3 * E.EXPLAINED_TOL


def test_overlay_axes_carry_units(report, ssp_fmus):
    t = np.linspace(0, 1, 11)
    runs = {n: E.EngineRun(n, t, {s: t * (k + 1) for s in E.SIGNALS}) for k, n in enumerate(E.ENGINES)}
    tubes = {e: {s: 0.1 for s in E.SIGNALS} for e in ("libcosim", "fmpy")}
    for s in E.SIGNALS:
        fig = E.overlay_figure(s, runs, tubes)
        top, bottom = fig.axes
        assert top.get_ylabel() == f"{s} [{E.UNITS[s]}]"
        assert bottom.get_ylabel() == f"deviation [{E.UNITS[s]}]" and bottom.get_xlabel() == "time t [s]"


def test_where_the_delay_is_no_small_perturbation_the_verdict_is_fail(kinematic_cs2):
    """An aggressive loop (2.5 m off, k = 0.6, h = 20 ms: |omega| up to 14 rad/s in the transient): the
    one-step delay of the Jacobi engines moves theta by about a radian, far outside the O(h) tube, and
    the command says so, while each engine is still the master behind its coupling."""
    sc = dataclasses.replace(default_scenario(), initial=(1.0, 2.0, -1.0), setpoint=(0.5, -0.5, 0.3),
                             stop_time=10.0, step=0.02,
                             controller={"type": "dixon", "k": 0.6, "alpha0": 2.0, "alpha1": 0.2, "phase0": 0.4})
    rep = E.compare_engines(sc, None, plots=False)
    assert not rep.passed
    assert rep.checked["libcosim"]["theta"] > rep.tube["libcosim"]["theta"]
    assert max(max(d.values()) for d in rep.explained.values()) <= E.EXPLAINED_TOL
