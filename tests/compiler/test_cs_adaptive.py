"""The Co-Simulation FMUs' own integrator (issue 22): Dormand-Prince 5(4) with error control in doStep.

The project's CS FMUs (``wmr-cosim build``: ``<Plant>_CS3.fmu``, ``<Plant>_CS2.fmu``) integrate inside
``doStep`` with the error-controlled explicit pair of ``orchestrate/compiler/c/wmr_dopri5.h``, to the
tolerance the importer passes at initialization, else their ``DefaultExperiment`` tolerance.

Reference, and why it is independent: fmpy's ``simulate_fmu`` on the plant's ME3 FMU with SUNDIALS
CVode (variable-order BDF with Newton iterations, its own step control and its own root finding on
the FMU's event indicators) at relative tolerance 1e-12. It shares with the CS FMU only the model
equations (the compiled ME FMU), which are what the CS FMU integrates, not what is tested here
(tests/compiler/test_pipeline_plants.py and tests/plant/test_friction_plant.py hold them to
independent numpy models). Measured floor of the reference: the CS FMUs at tolerance 1e-10 and 1e-12
agree with it within 3e-11 of every signal's range, so it resolves the 1e-8 target with two and a half
decades to spare. (scipy's DOP853 over the ME FMU's derivatives is the reference of the synthetic
models in test_cosim_wrap.py; here CVode also brings event location for the friction plant.)

Inputs: piecewise-constant motor voltages that jump at multiples of every communication step used,
given to fmpy as an input table. fmpy's CS loop sets them at a step's start and records after it, so
the CS row at a jump time holds the old voltage; fmpy's ME loop makes each jump a time event and
records a row before and after it: the row before is the one compared.
"""

from __future__ import annotations

import math
import re
import tempfile
import time
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.simulation import instantiate_fmu

from fmu_testing import open_fmu, restore_fmpy_logger
from orchestrate.compiler.fmu_writer import DEFAULT_TOLERANCE
from orchestrate.compiler.pipeline import COSIM_STEP, VARIANTS

CS = ("CS3", "CS2")
#: (V_R, V_L) from each time on; the jumps fall on every communication step's grid.
PHASES = {
    # MotorDriven: both motors driven, then opposite and unequal voltages (a turn), then equal ones
    "MotorDriven": (((0.0, 6.0, 3.0), (0.3, -4.0, 8.0), (0.6, 2.0, 2.0)), 1.0),
    # MotorDrivenFriction: tests/plant/test_friction_plant.py's phases -- the right wheel breaks away
    # while the left is held, both saturate at 12 V, the right reverses while the left sticks, both stick
    "MotorDrivenFriction": (((0.0, 3.0, 0.0), (1.0, 20.0, 15.0), (2.0, -2.0, 0.2), (3.0, 0.0, 0.0)), 4.0),
}
TARGET = 1e-8              # the bound, of each output's range
COMMUNICATION_STEPS = (1e-3, 1e-2, 1e-1)
REFERENCE_RTOL = 1e-12


def _signal(phases, stop: float) -> np.ndarray:
    """fmpy's input table: each phase's value from its start, a repeated time at each jump."""
    rows = []
    for k, (t0, vr, vl) in enumerate(phases):
        t1 = phases[k + 1][0] if k + 1 < len(phases) else stop
        rows += [(t0, vr, vl), (t1, vr, vl)]
    return np.array(rows, dtype=[("time", float), ("V_R", float), ("V_L", float)])


def _outputs(path) -> list[str]:
    return [v.name for v in read_model_description(str(path)).modelVariables if v.causality == "output"]


def _before_events(res: np.ndarray) -> np.ndarray:
    """One row per time: the first where fmpy recorded an event twice (the values before it)."""
    return res[np.r_[True, res["time"][1:] != res["time"][:-1]]]


class Log:
    """The messages an FMU logs (fmpy's ``logger``: FMI 3 and, through fmpy's proxy, FMI 2)."""

    def __init__(self):
        self.messages: list[str] = []

    def __call__(self, *args):
        message = args[-1]
        self.messages.append(message.decode() if isinstance(message, bytes) else str(message))

    def totals(self) -> dict[str, int]:
        """The counts since initialization in the last ``doStep`` message."""
        text = next(m for m in reversed(self.messages) if "since initialization" in m)
        found = re.search(r"since initialization: (\d+) steps, (\d+) rejected, (\d+) evaluations, (\d+) events", text)
        return dict(zip(("steps", "rejected", "evaluations", "events"), map(int, found.groups())))


def _simulate_logged(path, log: Log | None, **kw) -> np.ndarray:
    """fmpy's ``simulate_fmu``, with the FMU's logging to ``log`` when given (fmpy's FMI 2 logger
    proxy pointed back at its default right after: see ``fmu_testing.restore_fmpy_logger``)."""
    if log is None:
        return simulate_fmu(str(path), **kw)
    try:
        return simulate_fmu(str(path), debug_logging=True, logger=log, **kw)
    finally:
        restore_fmpy_logger()


def _cs_run(path, plant: str, step: float, tolerance: float | None = None, log: Log | None = None) -> np.ndarray:
    phases, stop = PHASES[plant]
    res = _simulate_logged(path, log, stop_time=stop, output_interval=step, input=_signal(phases, stop),
                           relative_tolerance=tolerance, output=_outputs(path))
    assert res["time"][-1] == pytest.approx(stop)
    return res


@pytest.fixture(scope="module")
def references(built_fmus) -> dict[str, np.ndarray]:
    """``{plant: fmpy CVode run of its ME3 FMU at rtol 1e-12}``, every 1 ms, rows before events."""
    out = {}
    for plant, (phases, stop) in PHASES.items():
        path = built_fmus[plant]["ME3"]
        res = simulate_fmu(str(path), stop_time=stop, output_interval=1e-3, input=_signal(phases, stop),
                           relative_tolerance=REFERENCE_RTOL, output=_outputs(path))
        out[plant] = _before_events(res)
    return out


def _deviation(res: np.ndarray, ref: np.ndarray) -> dict[str, float]:
    """``{output: max |CS - reference| / reference's range}`` at the CS run's communication points."""
    rows = np.searchsorted(ref["time"], res["time"] - 1e-9)
    np.testing.assert_allclose(ref["time"][rows], res["time"], rtol=0, atol=1e-9)
    names = [n for n in res.dtype.names if n != "time"]
    return {n: float(np.abs(res[n] - ref[n][rows]).max() / max(np.ptp(ref[n]), 1e-300)) for n in names}


# -- every FMU says its tolerance ------------------------------------------------------------------
#: The ``experiment`` annotations of the project's models (modelica/WMR): ``KinematicClosedLoop.mo`` has
#: ``experiment(StartTime=0, StopTime=40, Tolerance=1e-9, Interval=0.01)``; the others have none.
EXPERIMENTS = {"KinematicClosedLoop": {"startTime": "0.0", "stopTime": "40.0", "stepSize": "0.01"}}


def test_every_project_fmu_has_a_default_experiment_tolerance(built_fmus):
    for plant, paths in built_fmus.items():
        for variant in VARIANTS:
            with zipfile.ZipFile(paths[variant]) as archive:
                root = ET.fromstring(archive.read("modelDescription.xml"))
            experiment = root.find("DefaultExperiment")
            assert float(experiment.get("tolerance")) == DEFAULT_TOLERANCE, (plant, variant)
            # the model's experiment where it has one; else the CS FMUs suggest a communication step and
            # the ME FMUs leave the output interval to the importer
            own = EXPERIMENTS.get(plant, {})
            step = own.get("stepSize", repr(COSIM_STEP) if variant.startswith("CS") else None)
            assert experiment.get("stepSize") == step, (plant, variant)
            assert {k: experiment.get(k) for k in ("startTime", "stopTime")} == {
                k: own.get(k) for k in ("startTime", "stopTime")}, (plant, variant)
            cs = root.find("CoSimulation")
            assert cs is None or cs.get("fixedInternalStepSize") is None     # the steps follow the error control


# -- against the reference -------------------------------------------------------------------------
@pytest.mark.parametrize("step", COMMUNICATION_STEPS)
@pytest.mark.parametrize("variant", CS)
@pytest.mark.parametrize("plant", list(PHASES))
def test_cs_agrees_with_cvode_within_1e_8_of_each_range(built_fmus, references, plant, variant, step):
    """At the FMUs' default tolerance (none passed), every output -- states, speeds, currents and, on
    the friction plant, the applied voltages, friction torques and stuck flags -- within 1e-8 of its
    range. Measured at DEFAULT_TOLERANCE = 1e-9: 2.7e-9 (the friction plant's holding torque tau_f_L
    at 10 ms, an output computed from the currents and the other wheel's acceleration), 1.5e-10 on the
    states; the same run at 1e-8 gives 2.2e-8 for that torque. The 0.1 s case is 100 armature time
    constants (0.93 ms) per doStep: the stiff one."""
    res = _cs_run(built_fmus[plant][variant], plant, step)
    dev = _deviation(res, references[plant])
    worst = max(dev, key=dev.get)
    assert dev[worst] <= TARGET, (worst, dev[worst], dev)
    assert np.ptp(res["i_R"]) > 1.0 and np.ptp(res["x"]) > 0.01          # the run has teeth: it moves


@pytest.mark.parametrize("variant", CS)
def test_a_tighter_tolerance_gives_a_smaller_error(built_fmus, references, variant):
    """The tolerance passed at initialization (FMI 3 ``fmi3EnterInitializationMode``, FMI 2
    ``fmi2SetupExperiment``; fmpy's ``relative_tolerance``) reaches the integrator: each hundredfold
    tighter tolerance brings the run at least tenfold closer to the reference, down to its floor;
    none passed is DEFAULT_TOLERANCE bit for bit. Measured (MotorDriven, 10 ms): 3.3e-7, 2.0e-9, 1.5e-11."""
    plant = "MotorDriven"
    path = built_fmus[plant][variant]
    worst = {}
    for tol in (1e-6, 1e-8, 1e-10):
        worst[tol] = max(_deviation(_cs_run(path, plant, 1e-2, tol), references[plant]).values())
    assert worst[1e-6] > 10 * worst[1e-8] > 100 * worst[1e-10], worst
    assert worst[1e-10] < 1e-10, worst
    default, explicit = _cs_run(path, plant, 1e-2), _cs_run(path, plant, 1e-2, DEFAULT_TOLERANCE)
    for name in default.dtype.names:
        np.testing.assert_array_equal(default[name], explicit[name])


@pytest.mark.parametrize("variant", CS)
def test_the_projects_importer_hands_its_relative_tolerance_to_the_cs_fmu(built_fmus, variant):
    """The same plumbing through the project's own importer: ``orchestrate.cosim.open_loop.simulate_fmu``
    (the adapter and the master, the path of ``wmr-cosim simulate`` and ``run --relative-tolerance``)
    on the CS FMU, constant voltages (6 V, 3 V: a turn) for 1 s at 10 ms, against fmpy's CVode on the
    ME3 FMU at rtol 1e-12 (independent as above). Each hundredfold tighter tolerance brings the run
    at least tenfold closer; no tolerance passed is the FMU's DefaultExperiment tolerance bit for bit.
    Measured: 5.1e-7, 3.3e-9, 1.7e-11 of the worst output's range at 1e-6, 1e-8, 1e-10."""
    from orchestrate.cosim.open_loop import simulate_fmu as project_simulate_fmu

    plant, stop, step = "MotorDriven", 1.0, 1e-2
    volts = {"V_R": 6.0, "V_L": 3.0}
    me = built_fmus[plant]["ME3"]
    outputs = _outputs(me)
    ref = simulate_fmu(str(me), stop_time=stop, output_interval=1e-3, start_values=volts,
                       relative_tolerance=REFERENCE_RTOL, output=outputs)

    def run(tol):
        res = project_simulate_fmu(built_fmus[plant][variant], fmi_type="CoSimulation", stop_time=stop,
                                   output_interval=step, start_values=volts, output=outputs,
                                   relative_tolerance=tol)
        assert res.status == "completed" and res["time"][-1] == pytest.approx(stop)
        return res

    def worst(res) -> float:
        rows = np.searchsorted(ref["time"], res["time"] - 1e-9)
        np.testing.assert_allclose(ref["time"][rows], res["time"], rtol=0, atol=1e-9)
        return max(float(np.abs(res[n] - ref[n][rows]).max() / np.ptp(ref[n])) for n in outputs)

    errors = {tol: worst(run(tol)) for tol in (1e-6, 1e-8, 1e-10)}
    assert errors[1e-6] > 10 * errors[1e-8] > 100 * errors[1e-10], errors
    assert errors[1e-10] < 1e-10, errors
    assert np.ptp(ref["i_R"]) > 1.0 and np.ptp(ref["omega"]) > 0.1            # the run has teeth
    np.testing.assert_array_equal(run(None).data, run(DEFAULT_TOLERANCE).data)


@pytest.mark.parametrize("variant", CS)
def test_the_step_count_follows_the_tolerance(built_fmus, variant):
    """The FMU's own counts (logged by each doStep with loggingOn): more steps at a tighter tolerance,
    and every step is 6 evaluations (first same as last) plus at most one per doStep.
    Measured (MotorDriven, 1 s at 0.1 s): 1978 steps at 1e-12, 507 at 1e-8, 397 at 1e-6 -- at a loose
    tolerance the armature's stability limit, not the error, sets the step."""
    plant = "MotorDriven"
    counts = {}
    for tol in (1e-6, 1e-8, 1e-12):
        log = Log()
        _cs_run(built_fmus[plant][variant], plant, 0.1, tol, log)
        counts[tol] = log.totals()
    assert counts[1e-12]["steps"] > 2 * counts[1e-8]["steps"], counts
    assert counts[1e-8]["steps"] > counts[1e-6]["steps"], counts
    for c in counts.values():    # 6 per step tried, the first stage of each of the 10 doSteps, the initial step's 1
        assert c["evaluations"] == 6 * (c["steps"] + c["rejected"]) + 10 + 1, c


def test_the_step_carries_over_between_do_steps(built_fmus):
    """On the kinematic plant with constant commands the error allows steps far longer than 1 ms: after
    the first doSteps each one takes a single step with the proposal carried over (cut at the
    communication point): 7 evaluations, the first stage and 6 more. Choosing the step afresh at each
    doStep would cost the initial-step heuristic's evaluation every time (8) and drop the PI
    controller's memory."""
    path = built_fmus["Kinematic"]["CS3"]
    log = Log()
    res = _simulate_logged(path, log, stop_time=1.0, output_interval=1e-3, start_values={"v": 0.8, "omega": -1.3})
    assert res["x"][-1] != 0.0
    per_call = [re.search(r": (\d+) steps, (\d+) rejected, (\d+) evaluations", m).groups()
                for m in log.messages if "doStep from" in m]
    assert len(per_call) == 1000
    assert per_call[0][2] == str(6 * int(per_call[0][0]) + 1 + 1)       # the initial step's evaluation
    assert all(c == ("1", "0", "7") for c in per_call[10:]), per_call[:20]


# -- stiff -----------------------------------------------------------------------------------------
@pytest.mark.parametrize("variant", CS)
def test_a_stiff_plant_at_a_large_communication_step_stays_bounded(built_fmus, variant):
    """MotorDriven at 0.1 s per doStep (the armature's time constant L_a/R_a = 0.93 ms: 107 of them in
    one step, where an explicit method with one step per doStep -- RK4 or DP5 -- multiplies the
    armature error by |R(-107)| ~ 1e6 and blows up): 12 V on both motors for 3 s. The error control
    rejects the unstable steps and keeps the step near the explicit stability limit (|h lambda| <= 3.3,
    h <= 3 ms), so the currents stay within the stall current V/R_a and reach the steady state the
    closed form gives: V = R_a i + k N w (both wheels at the same speed, no turn)."""
    path = built_fmus["MotorDriven"][variant]
    md = read_model_description(str(path))
    p = {v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter"}
    volts, log = 12.0, Log()
    res = _simulate_logged(path, log, stop_time=3.0, output_interval=0.1, start_values={"V_R": volts, "V_L": volts},
                           output=["i_R", "i_L", "w_R", "w_L", "v", "omega"])
    assert res["time"][-1] == pytest.approx(3.0)
    for name in res.dtype.names:
        assert np.all(np.isfinite(res[name])), name
    stall = volts / p["R_a"]
    assert np.abs(res["i_R"]).max() <= stall * (1 + 1e-9) and np.abs(res["i_L"]).max() <= stall * (1 + 1e-9)
    np.testing.assert_allclose(res["i_R"], res["i_L"], rtol=1e-12)            # symmetric
    assert abs(res["omega"][-1]) < 1e-12
    # the steady state: the back EMF takes the voltage but R_a i (3 s = many mechanical time constants)
    assert res["i_R"][-1] > 0.0
    assert volts == pytest.approx(p["R_a"] * res["i_R"][-1] + p["k"] * p["N"] * res["w_R"][-1], rel=1e-7)
    totals = log.totals()
    assert totals["rejected"] > 0                                                    # unstable steps refused
    assert totals["steps"] >= 30 * 0.1 / (3.4 * p["L_a"] / p["R_a"]) * 0.9           # ~3 ms steps, not 0.1 s


# -- errors, never a hang ------------------------------------------------------------------------
def _slave(path, log: Log):
    """An instantiated FMU2Slave/FMU3Slave of ``path`` (extracted to a fresh folder) logging to ``log``
    (its callbacks live as long as the instance; tests/conftest.py points fmpy's FMI 2 logger proxy
    back at its default after the test)."""
    fmu = open_fmu(path, Path(tempfile.mkdtemp(prefix="wmr-cs-")))
    return fmu, instantiate_fmu(str(fmu.unzipdir), fmu.md, fmi_type="CoSimulation", logger=log)


def _initialize(slave, fmi3: bool, tolerance=None) -> None:
    if fmi3:
        slave.enterInitializationMode(tolerance=tolerance)
    else:
        slave.setupExperiment(tolerance=tolerance)
        slave.enterInitializationMode()
    slave.exitInitializationMode()


@pytest.mark.parametrize("variant", CS)
@pytest.mark.parametrize("tolerance", [0.0, -1e-8, math.nan, math.inf])
def test_a_tolerance_that_is_not_positive_and_finite_is_refused(built_fmus, variant, tolerance):
    log = Log()
    fmu, slave = _slave(built_fmus["MotorDriven"][variant], log)
    try:
        with pytest.raises(FMICallException):
            _initialize(slave, variant == "CS3", tolerance)
    finally:
        slave.freeInstance()
    assert any("tolerance must be a positive finite number" in m for m in log.messages), log.messages


@pytest.mark.parametrize("variant", CS)
@pytest.mark.parametrize("value", [math.nan, math.inf])
def test_a_non_finite_input_is_an_error_status(built_fmus, variant, value):
    log = Log()
    fmu, slave = _slave(built_fmus["MotorDriven"][variant], log)
    fmi3 = variant == "CS3"
    try:
        _initialize(slave, fmi3)
        slave.doStep(0.0, 1e-3)                                        # a finite step is fine
        (slave.setFloat64 if fmi3 else slave.setReal)([fmu.vr["V_R"]], [value])
        with pytest.raises(FMICallException):
            slave.doStep(1e-3, 1e-3)
    finally:
        slave.freeInstance()
    assert any("not finite at t = 0.001" in m for m in log.messages), log.messages


@pytest.mark.parametrize("variant", CS)
def test_a_do_step_that_needs_too_many_steps_returns_an_error(built_fmus, variant):
    """A doStep of 1000 s on MotorDriven needs ~3e5 steps at the armature's stability limit: the FMU
    gives up after 100000 (~0.5 s of computing) with fmi2Error/fmi3Error and a message naming the
    cause; it never hangs. The instance is then in error, so the test does not go on with it."""
    log = Log()
    fmu, slave = _slave(built_fmus["MotorDriven"][variant], log)
    fmi3 = variant == "CS3"
    try:
        (slave.setFloat64 if fmi3 else slave.setReal)([fmu.vr["V_R"], fmu.vr["V_L"]], [12.0, 12.0])
        _initialize(slave, fmi3)
        start = time.perf_counter()
        with pytest.raises(FMICallException):
            slave.doStep(0.0, 1000.0)
        assert time.perf_counter() - start < 60.0                       # it returned
    finally:
        slave.freeInstance()
    assert any("more than 100000 steps in doStep from t = 0 by 1000 s" in m for m in log.messages), log.messages


def test_a_do_step_before_initialization_is_an_error(built_fmus):
    log = Log()
    fmu, slave = _slave(built_fmus["MotorDriven"]["CS3"], log)
    try:
        with pytest.raises(FMICallException):
            slave.doStep(0.0, 1e-3)
    finally:
        slave.freeInstance()
    assert any("before the instance was initialized" in m for m in log.messages), log.messages


_AFTER_A_LOGGED_RUN = """
import gc, sys
sys.path.insert(0, sys.argv[2])
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmu_testing import restore_fmpy_logger
path = sys.argv[1]
simulate_fmu(path, stop_time=0.01, debug_logging=True, logger=lambda *a: None)   # an FMI 2 run with its own logger
restore_fmpy_logger()
gc.collect()                                                                     # that logger is gone
md = read_model_description(path)
slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier)
slave.instantiate()                                                              # fmpy's default callbacks
try:
    slave.setupExperiment(tolerance=-1.0)                                        # the FMU logs an error
except Exception as exc:
    print("refused:", exc)
"""


def test_an_fmi2_error_logged_after_a_run_with_its_own_logger(built_fmus):
    """The CS2 FMUs log their errors; through fmpy's default FMI 2 callbacks that reaches fmpy's C
    proxy, which calls the last Python logger it wrapped -- a test's own, freed, unless
    ``restore_fmpy_logger`` pointed it back (without it this script ends in a segmentation fault).
    In a fresh interpreter, so a crash fails the test instead of the session."""
    import subprocess
    import sys

    tests = Path(__file__).resolve().parents[1]
    run = subprocess.run([sys.executable, "-c", _AFTER_A_LOGGED_RUN, str(built_fmus["MotorDriven"]["CS2"]), str(tests)],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr[-2000:]
    assert "the tolerance must be a positive finite number, not -1" in run.stdout
    assert "refused: fmi2SetupExperiment failed" in run.stdout
