"""The pieces of ``compare --engines`` that judge: the record comparison fed data that must fail, the
tube's arithmetic, and JacobiHold's command sequence against the sampled law stepped by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from orchestrate.controllers.dixon.gains import DixonGains
from orchestrate.controllers.dixon.regulator import DixonRegulator
from orchestrate.studies import engine_runners, engines as E


def _run(name, t, **sig):
    values = {s: np.asarray(sig.get(s, np.zeros(len(t))), dtype=float) for s in E.SIGNALS}
    return E.EngineRun(name, np.asarray(t, dtype=float), values)


def test_compare_runs_on_shared_times_only():
    ref = _run("ref", [0.0, 0.1, 0.2, 0.3], x=[0, 1, 2, 3])
    other = _run("other", [0.1, 0.2, 0.3], x=[1, 2.5, 3])
    assert E.compare_runs(ref, other)["x"] == 0.5
    assert E.compare_runs(ref, other)["y"] == 0.0


def test_compare_runs_refuses_what_cannot_be_compared():
    ref = _run("ref", [0.0, 0.1, 0.2])
    with pytest.raises(E.EngineError, match="share no time"):
        E.compare_runs(ref, _run("late", [5.0, 5.1]))
    with pytest.raises(E.EngineError, match="fewer than two rows"):
        E.compare_runs(_run("one", [0.0]), ref)
    with pytest.raises(E.EngineError, match="fewer than two rows"):
        E.compare_runs(_run("none", []), ref)
    short = _run("short", [0.0, 0.1, 0.2])
    short.values["v"] = short.values["v"][:2]
    with pytest.raises(E.EngineError, match="signal v"):
        E.compare_runs(ref, short)
    missing = _run("missing", [0.0, 0.1, 0.2])
    del missing.values["omega"]
    with pytest.raises(E.EngineError, match="signal omega"):
        E.compare_runs(ref, missing)


@pytest.mark.parametrize("times, why", [
    ([0.3], "fewer than two rows"),                                  # one row
    ([], "fewer than two rows"),                                     # empty
    ([0.1, math.nan, 0.3], "time is not finite"),                    # a NaN time
    ([0.1, 0.2], "ends at t=0.2 s, ref at 0.3 s: truncated"),        # stopped a step early
    ([0.3, 0.4], "a row at t=0.4 s"),                                # shares only its first row
    ([0.2, 0.3], "starts at t=0.2 s, 2 rows after ref"),             # shares the end, starts late
    ([0.1, 0.3], "lacks rows of ref between t=0.1 and 0.3 s"),       # a gap
    ([0.1, 0.15, 0.3], "a row at t=0.15 s"),                         # off the reference's grid
    ([0.1, 0.3, 0.2], "not strictly increasing"),
])
def test_compare_runs_refuses_a_record_that_does_not_cover_the_span(times, why):
    """Each record here would share some rows with the reference; the old comparison took the
    shared ones (down to one row) as the whole run."""
    ref = _run("ref", [0.0, 0.1, 0.2, 0.3])
    with pytest.raises(E.EngineError, match=why) as info:
        E.compare_runs(ref, _run("other", times))
    assert "\n" not in str(info.value)
    with pytest.raises(E.EngineError):         # and the other way round: a truncated reference
        E.compare_runs(_run("ref", times), _run("full", [0.1, 0.2, 0.3]))


def test_compare_runs_matches_times_off_by_rounding_to_either_side():
    """An engine's grid ``start + h * i`` against the master's accumulated times: a time a rounding
    above a reference time matches it (the insertion point is the next one)."""
    ref = _run("ref", [0.0, 0.1, 0.2, 0.3], x=[0, 1, 2, 3])
    other = _run("other", [0.1 + 1e-15, 0.2 - 1e-15, 0.3 + 1e-15], x=[1.75, 2, 3.5])
    assert E.compare_runs(ref, other)["x"] == 0.75                  # the row at 0.1 + 1e-15 is compared
    assert E.compare_runs(ref, _run("late", [0.2, 0.3]), skip=2)["x"] == 3.0


def test_a_non_finite_value_is_an_infinite_deviation_and_fails_the_tube():
    ref = _run("master", [0.0, 0.1, 0.2], x=[0.0, 0.1, 0.2])
    bad = _run("libcosim", [0.1, 0.2], x=[0.1, math.nan])
    dev = E.compare_runs(ref, bad)
    assert dev["x"] == math.inf
    assert not dev["x"] <= E.tube_of(ref, bad, 0.1)["x"]


def test_tube_is_steps_times_the_largest_rate_plus_the_startup_displacement():
    t = [0.0, 0.1, 0.2, 0.3]
    master = _run("master", t, x=[0, 0.1, 0.3, 0.4], v=[1.0, 2.0, 1.0, 1.0], omega=[0.5, 0.5, 0.5, 0.5])
    run = _run("fmpy", t[1:], v=[4.0, 1.0, 1.0], omega=[-0.5, 0.5, 0.5])
    tube = E.tube_of(master, run, 0.1)
    assert tube["x"] == pytest.approx(3 * 0.1 * 2.0)            # largest |dx/dt| = 0.2 / 0.1
    assert tube["v"] == pytest.approx(3 * 0.1 * 10.0)           # largest |dv/dt| = 1 / 0.1
    start = E.tube_of(master, run, 0.1, E.Coupling("fmpy", (0.0, 0.0), (0.0, 0.0, 0.0), 2))
    # zero command over [t0, t1] (error |v_0| = 1) and the recorded first command (|4 - 2| = 2)
    assert start["x"] - tube["x"] == pytest.approx(0.1 * (1.0 + 2.0))
    assert start["theta"] - tube["theta"] == pytest.approx(0.1 * (0.5 + 1.0))
    assert start["v"] == tube["v"]
    with pytest.raises(E.EngineError, match="too few"):
        E.tube_of(_run("master", [0.0, 0.1]), run, 0.1, E.Coupling("fmpy", (0.0, 0.0), (0.0, 0.0, 0.0), 2))
    # libcosim with a controller that samples at its initialization: no start-up allowance
    assert E.tube_of(master, run, 0.1, E.Coupling("libcosim", None, None, 1)) == tube
    # ... and with one whose first output is (0.25, 0.5): |0.25 - 1| for x, y and |0.5 - 0.5| for theta
    late = E.tube_of(master, run, 0.1, E.Coupling("libcosim", (0.25, 0.5), None, 1))
    assert late["x"] - tube["x"] == pytest.approx(0.1 * 0.75) and late["theta"] == tube["theta"]


def test_checked_deviation_skips_the_startup_commands_not_the_pose():
    master = _run("master", [0.0, 0.1, 0.2, 0.3])
    run = _run("fmpy", [0.1, 0.2, 0.3], x=[0.5, 0, 0], v=[9.0, 0.25, 0])
    dev = E.checked_deviation(master, run, startup=2)
    assert dev["x"] == 0.5 and dev["v"] == 0.25
    assert E.checked_deviation(master, run, startup=0)["v"] == 9.0


@pytest.mark.parametrize("zero_start", [False, True])
@pytest.mark.parametrize("first_command", [None, (0.0, 0.0), (0.3, -0.2)])
def test_jacobi_hold_is_the_law_one_sample_late(zero_start, first_command):
    """Against the sampled law stepped by hand: the command over [t_i, t_i+1] is the law's sample of
    t_i-1 (its phase advanced with the pose of t_i-2 held); over [t_0, t_1] the coupling's first command
    (None: the sample of t_0); the first sample of p_0 or, fmpy's, of the pose (0, 0, 0)."""
    gains = DixonGains(k=1.0, alpha0=3.0, alpha1=0.4, phase0=0.3)
    h, poses = 0.05, [np.array([-1.0 + 0.1 * i, -0.8 + 0.05 * i, 1.2 - 0.1 * i]) for i in range(6)]
    coupling = E.Coupling("e", first_command, (0.0, 0.0, 0.0) if zero_start else None, 2 if zero_start else 1)
    block = E.JacobiHold(DixonRegulator(gains), coupling)
    xc = block.initial_state()
    got = []
    for i, p in enumerate(poses):
        got.append(block.signals(i * h, p, xc)[:2].copy())
        xc = block.advance(i * h, h, p, xc)
    law = DixonRegulator(gains)
    samples = [np.zeros(3) if zero_start else poses[0]] + poses[1:]   # what the controller sampled at t_i
    phi, want = law.initial_state(), []
    for i, p in enumerate(samples):
        want.append(law.signals(i * h, p, phi)[:2].copy())
        phi = law.advance(i * h, h, p, phi)
    first = want[0] if first_command is None else np.array(first_command)
    expected = [first] + want[:-1]
    np.testing.assert_allclose(np.array(got), np.array(expected), rtol=0, atol=1e-15)
    with pytest.raises(E.EngineError, match="sampled"):
        block.derivative(0.0, poses[0], xc)


def test_an_fmpy_failure_is_one_line(tmp_path, monkeypatch):
    """fmpy's runner raises a plain exception when an FMU call fails: it reaches the user as EngineError."""
    import zipfile

    import fmpy.ssp.simulation

    def fails(*a, **k):
        raise Exception("fmi2DoStep failed with status 3 (error).\nmore detail")
    monkeypatch.setattr(fmpy.ssp.simulation, "simulate_ssp", fails)
    ssp = tmp_path / "loop.ssp"
    with zipfile.ZipFile(ssp, "w") as zf:
        zf.writestr("SystemStructure.ssd", '<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/'
                    'SystemStructureDescription" xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
                    'xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations" version="1.0" name="n">'
                    '<ssd:System name="n"/><ssd:DefaultExperiment startTime="0" stopTime="1"><ssd:Annotations>'
                    '<ssc:Annotation type="com.opensimulationplatform"><osp:Algorithm><osp:FixedStepAlgorithm '
                    'baseStepSize="0.1"/></osp:Algorithm></ssc:Annotation></ssd:Annotations></ssd:DefaultExperiment>'
                    '</ssd:SystemStructureDescription>')
    monkeypatch.setattr(engine_runners, "_read_ssd", lambda ssp: None)
    monkeypatch.setattr(engine_runners, "_ssv_values", lambda ssd, comp, ssp: {})
    with pytest.raises(E.EngineError, match="fmpy's SSP runner failed on loop.ssp: fmi2DoStep failed") as info:
        E.run_fmpy(ssp)
    assert "\n" not in str(info.value)
