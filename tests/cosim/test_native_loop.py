"""The native master loop (orchestrate.cosim.native_loop) against the Python loop it transcribes.

The claim is bit-identity: the same FMI calls in the same order and the same arithmetic, so every
record entry must be equal (tolerance 0), on FMI 2 and FMI 3, Co-Simulation and Model Exchange,
SI and unit-scaled plants. Failures must give the Python loop's exception, message and kept rows.
"""

from __future__ import annotations

import ctypes
import math
from ctypes import POINTER, c_bool, c_double, c_int, c_void_p

import numpy as np
import pytest

from orchestrate.cosim import native_loop
from orchestrate.controllers.dixon.regulator import DixonRegulator
from orchestrate.controllers.dixon.compiled import CompiledDixonRegulator
from orchestrate.controllers.dixon.gains import DixonGains
from orchestrate.native_build import python_include
from orchestrate.cosim.master import SimulationError, SimulationInterrupted
from orchestrate.cosim.master import simulate as _simulate
from orchestrate.plant.adapter import Plant, open_plant

from foreign_fmus import foreign_fmu  # noqa: F401  (fixture: the kinematic plant in degrees, other names)

pytestmark = pytest.mark.skipif(python_include() is None, reason="no Python.h: the native loop cannot be built")


def simulate(plant, controller, **kw):
    """The master with the native loop's integrator of Model Exchange plants, rk4 (one fixed step of h),
    unless a test names another: the C loop transcribes the Python loop's RK4, nothing else."""
    if kw.get("mode") != "continuous" and "integrator" not in kw:
        kw.setdefault("solver", "rk4")
    return _simulate(plant, controller, **kw)

GAINS = DixonGains(k=1.0, alpha0=3.0, alpha1=0.4)
START = (-1.0, -1.0, math.pi / 2)


def _ctrl(sample_time=1e-3):
    return CompiledDixonRegulator(GAINS, (0.2, -0.1, 0.3), sample_time=sample_time)


def _pair(path, *, kind="auto", step=1e-3, stop=2.0, start=START, ctrl=_ctrl, **kw):
    """The same run on the Python loop and on the native loop."""
    out = {}
    for loop in ("python", "native"):
        plant = open_plant(path, interface_type=kind)
        out[loop] = simulate(plant, ctrl(), stop_time=stop, step=step, initial_pose=start, loop=loop, **kw)
    return out["python"], out["native"]


@pytest.mark.parametrize("variant", ["ME3", "ME2", "CS3", "CS2"])
def test_native_record_is_bit_identical_to_the_python_loop(built_fmus, variant):
    py, nat = _pair(built_fmus["Kinematic"][variant], kind=variant[:2], stop=5.0)
    assert py.meta["loop"] == "python" and nat.meta["loop"] == "native"
    assert nat.names == py.names and nat.data.shape == py.data.shape == (5001, len(py.names))
    assert np.array_equal(nat.data, py.data)            # tolerance 0: a transcription, not an approximation
    assert nat.status == py.status == "completed"
    assert nat.errors()["position_err"][-1] < nat.errors()["position_err"][0] / 3   # it did regulate


def test_sample_time_other_than_the_step_and_a_coarse_step_stay_identical(built_fmus):
    # sample_time None: the Python kernel learns h at the first advance; the native loop always uses h.
    py, nat = _pair(built_fmus["Kinematic"]["CS3"], step=0.02, stop=10.0, ctrl=lambda: _ctrl(sample_time=None))
    assert np.array_equal(nat.data, py.data)


def test_unit_scaled_foreign_plant_is_identical(foreign_fmu):
    py, nat = _pair(foreign_fmu, step=0.01, stop=5.0)   # heading in degrees: the scaling runs in C
    assert np.array_equal(nat.data, py.data)


class HeldVoltages:
    """Fixed commands (V_R, V_L) for the motor-driven plant: the Python side of run_fixed_inputs."""

    measured_roles = ("x", "y", "theta")
    command_names = ("V_R", "V_L")
    signal_names = ("V_R", "V_L")
    n_states = 0

    def __init__(self, u):
        self.u = np.array(u, dtype=float)

    def initial_state(self):
        return np.zeros(0)

    def signals(self, t, measured, xc, out=None):
        out = np.empty(2) if out is None else out
        out[:] = self.u
        return out

    def advance(self, t, h, measured, xc):
        return xc


@pytest.mark.parametrize("variant", ["ME3", "ME2", "CS2"])
def test_fixed_inputs_loop_on_a_plant_with_algebraic_outputs(built_fmus, variant):
    """MotorDriven: 7 states, wheel speeds are not states (SetTime/SetContinuousStates/SetFloat64/GetFloat64
    per output row on ME), FMI 2 doStep on CS2."""
    u = (3.0, 2.0)   # V
    path = built_fmus["MotorDriven"][variant]
    py = simulate(open_plant(path), HeldVoltages(u), stop_time=0.5, step=1e-3, loop="python")
    plant = open_plant(path)
    plant.initialize()
    data = np.full((501, 1 + len(plant.output_roles)), np.nan)
    try:
        rows = native_loop.run_fixed_inputs(plant, data, 1e-3, 500, u0=np.array(u))
    finally:
        plant.close()
    assert rows == 501
    n = 1 + len(plant.output_roles)
    # Row 0 of the Python ME loop reads the outputs with the inputs still at zero (no command yet);
    # this plant has no direct feedthrough, so even that row agrees.
    assert np.array_equal(data, py.data[:, :n])
    assert py["v"][-1] > 0.1      # the robot moved: the voltages went in


def test_compiled_engine_uses_the_native_loop_and_matches_stepping_from_python(built_fmus, monkeypatch):
    from orchestrate.scenario.scenario import Scenario
    from orchestrate.studies.toolchain import run_closed_loop_fmu

    sc = Scenario(initial=START, stop_time=3.0, step=1e-3, controller={"type": "dixon", "k": 1.0, "alpha0": 3.0,
                                                                       "alpha1": 0.4})
    nat = run_closed_loop_fmu(sc, variant="CS3")
    from orchestrate.scenario import closed_loop

    calls = []
    monkeypatch.setattr(closed_loop, "native_support", lambda plant, ctrl, *a: calls.append(1) or "forced off by the test")
    py = run_closed_loop_fmu(sc, variant="CS3")
    assert calls, "the Python stepping path did not run"
    assert np.array_equal(nat.data, py.data) and nat.status == py.status == "completed"


# -- selection -------------------------------------------------------------------------------------

def test_auto_picks_native_only_for_the_compiled_regulator(built_fmus):
    path = built_fmus["Kinematic"]["CS3"]
    runs = {name: simulate(open_plant(path), c, stop_time=0.1, step=1e-2, initial_pose=START)
            for name, c in (("compiled", _ctrl()), ("python", DixonRegulator(GAINS, (0.2, -0.1, 0.3))))}
    assert runs["compiled"].meta["loop"] == "native" and runs["python"].meta["loop"] == "python"
    me = simulate(open_plant(built_fmus["Kinematic"]["ME3"]), _ctrl(), stop_time=0.1, step=1e-2, integrator="dop853")
    assert me.meta["loop"] == "python"     # DOP853 is not in C
    me = _simulate(open_plant(built_fmus["Kinematic"]["ME3"]), _ctrl(), stop_time=0.1, step=1e-2)
    assert me.meta["loop"] == "python" and me.meta["solver"] == "cvode"    # the default solver, nor CVode
    with pytest.raises(ValueError, match="rk4 only, not cvode"):
        _simulate(open_plant(built_fmus["Kinematic"]["ME3"]), _ctrl(), stop_time=0.1, step=1e-2, loop="native")


def test_native_refused_with_one_line_reason(built_fmus):
    path = built_fmus["Kinematic"]["ME3"]
    with pytest.raises(ValueError, match="compiled Dixon regulator only .--compiled., not DixonRegulator") as err:
        simulate(open_plant(path), DixonRegulator(GAINS), stop_time=1.0, step=0.1, loop="native")
    assert "\n" not in str(err.value)
    with pytest.raises(ValueError, match="sampled mode only"):
        simulate(open_plant(path), _ctrl(), stop_time=1.0, step=0.1, mode="continuous", loop="native")
    with pytest.raises(ValueError, match="loop must be one of"):
        simulate(open_plant(path), _ctrl(), stop_time=1.0, step=0.1, loop="fast")


def test_a_native_build_failure_sends_auto_to_the_python_loop(built_fmus, monkeypatch):
    def broken():
        raise native_loop.NativeBuildError("cannot build the native master loop: gcc failed: x.c:1: error: boom")
    monkeypatch.setattr(native_loop, "_load", broken)
    path = built_fmus["Kinematic"]["CS3"]
    res = simulate(open_plant(path), _ctrl(), stop_time=0.1, step=1e-2, initial_pose=START)
    assert res.meta["loop"] == "python" and res.status == "completed"
    with pytest.raises(ValueError, match="loop 'native' is not available: cannot build the native master loop"):
        simulate(open_plant(path), _ctrl(), stop_time=0.1, step=1e-2, loop="native")


# -- failures: the Python loop's exception, message and rows -----------------------------------------

def _failure(path, loop, **kw):
    with pytest.raises(SimulationError) as err:
        simulate(open_plant(path), _ctrl(), loop=loop, **kw)
    return err.value


@pytest.mark.parametrize("variant", ["ME3", "CS3"])
def test_overflowing_signals_fail_alike(built_fmus, variant):
    # w grows with the square of the error: a start 1e160 m away overflows V at row 0
    kw = dict(stop_time=1.0, step=0.01, initial_pose=(1e160, -1e160, 0.3))
    e = {loop: _failure(built_fmus["Kinematic"][variant], loop, **kw) for loop in ("python", "native")}
    assert str(e["native"]) == str(e["python"]) and "non-finite value in" in str(e["native"])
    assert type(e["native"].__cause__) is type(e["python"].__cause__)
    assert e["native"].result.data.shape == e["python"].result.data.shape


def test_ctrl_c_keeps_the_rows_of_the_completed_chunks(built_fmus, tmp_path):
    path = built_fmus["Kinematic"]["CS3"]
    calls = []

    def progress(t):
        calls.append(t)
        if len(calls) == 2:
            raise KeyboardInterrupt

    with pytest.raises(SimulationInterrupted) as err:
        simulate(open_plant(path), _ctrl(), stop_time=5.0, step=1e-3, initial_pose=START, loop="native",
                 progress=progress)
    kept = err.value.result
    assert len(kept.data) == 2 * native_loop.CHUNK_ROWS               # two chunks done when Ctrl-C arrived
    full = simulate(open_plant(path), _ctrl(), stop_time=5.0, step=1e-3, initial_pose=START, loop="python")
    assert np.array_equal(kept.data, full.data[:len(kept.data)])


@pytest.fixture
def failing_do_step(monkeypatch):
    """Inject an fmi3DoStep that fails (or asks to terminate) from t >= 0.25 s, into both loops."""
    proto = ctypes.CFUNCTYPE(c_int, c_void_p, c_double, c_double, c_bool, POINTER(c_bool), POINTER(c_bool),
                             POINTER(c_bool), POINTER(c_double))
    keep = []

    def install(how: str):
        orig_bind, orig_handles = Plant._bind_hot_calls, Plant.native_handles

        def wrap(real):
            def do_step(inst, t, h, no_set, event, terminate, early, last):
                if t >= 0.25 - 1e-12 and how == "error":
                    return 3
                status = real(inst, t, h, no_set, event, terminate, early, last)
                if t >= 0.25 - 1e-12:
                    terminate[0] = True
                return status
            cb = proto(do_step)
            keep.append(cb)
            return cb

        def bind(self, fmu, v3):
            orig_bind(self, fmu, v3)
            self._raw_step = wrap(self._raw_step)

        def handles(self):
            out = orig_handles(self)
            out["functions"]["do_step"] = self._raw_step
            return out

        monkeypatch.setattr(Plant, "_bind_hot_calls", bind)
        monkeypatch.setattr(Plant, "native_handles", handles)
    return install


def test_fmi_failure_mid_run_fails_alike(built_fmus, failing_do_step):
    failing_do_step("error")
    kw = dict(stop_time=1.0, step=0.01, initial_pose=START)
    e = {loop: _failure(built_fmus["Kinematic"]["CS3"], loop, **kw) for loop in ("python", "native")}
    assert "DoStep failed with status 3 (error)." in str(e["native"]) and str(e["native"]) == str(e["python"])
    assert len(e["native"].result.data) == len(e["python"].result.data) == 26    # rows at t = 0 .. 0.25 s
    assert np.array_equal(e["native"].result.data, e["python"].result.data)


def test_terminate_simulation_ends_both_loops_alike(built_fmus, failing_do_step):
    """terminateSimulation is the FMU ending the run, not a failure (issue 13): both loops return the
    rows up to the step that asked for it and a last row at the time it ended (issue 22), with the
    status naming the time."""
    failing_do_step("terminate")
    kw = dict(stop_time=1.0, step=0.01, initial_pose=START)
    r = {loop: simulate(open_plant(built_fmus["Kinematic"]["CS3"]), _ctrl(), loop=loop, **kw)
         for loop in ("python", "native")}
    assert r["python"].status == r["native"].status == "terminated by the FMU at t = 0.26 s"
    assert len(r["native"].data) == len(r["python"].data) == 27    # rows at t = 0 .. 0.25 s, and 0.26 s
    assert r["python"].data[-1, 0] == 0.26
    assert np.array_equal(r["native"].data, r["python"].data)


def test_completed_integrator_step_is_called_alike(built_fmus, monkeypatch):
    """A plant that needs fmi3CompletedIntegratorStep (the project's FMUs do not: forced here) gets it
    after every RK4 step in both loops; the record stays identical, and its failure reads the same."""
    path = built_fmus["Kinematic"]["ME3"]

    def run(loop, p=path):
        plant = open_plant(p)
        plant.needs_completed_step = True
        return simulate(plant, _ctrl(), stop_time=1.0, step=1e-2, initial_pose=START, loop=loop)
    assert np.array_equal(run("native").data, run("python").data)
    me2 = built_fmus["Kinematic"]["ME2"]          # and fmi2CompletedIntegratorStep (int flags, not bool)
    assert np.array_equal(run("native", me2).data, run("python", me2).data)

    proto = ctypes.CFUNCTYPE(c_int, c_void_p, c_bool, POINTER(c_bool), POINTER(c_bool))
    failing = proto(lambda inst, no_set, enter, terminate: 3)
    orig_init = Plant.initialize

    def init(self, *a, **k):
        orig_init(self, *a, **k)
        self._fmu._functions["fmi3CompletedIntegratorStep"] = failing   # fmpy's wrapper looks it up here
        fmu = self._fmu
        self._completed = lambda: fmu._call("fmi3CompletedIntegratorStep", self._fmu.component, True,
                                            ctypes.byref(c_bool()), ctypes.byref(c_bool()))

    monkeypatch.setattr(Plant, "initialize", init)
    errors = {}
    for loop in ("python", "native"):
        with pytest.raises(SimulationError) as err:
            run(loop)
        errors[loop] = err.value
    assert str(errors["native"]) == str(errors["python"]) == "fmi3CompletedIntegratorStep failed with status 3 (error)."
    assert len(errors["native"].result) == len(errors["python"].result) == 1
