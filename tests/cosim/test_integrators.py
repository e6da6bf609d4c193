"""The integrators of ``orchestrate.cosim.integrators`` against references the project did not make.

References and why they are independent:

* the analytic bouncing ball (impact times in closed form) and the analytic stair (a piecewise-linear
  integral with time events) -- the C FMUs of ``tests/plant/fmus_c`` were hand-written for the tests
  and are built with gcc against fmpy's FMI headers, not by the project's compiler;
* fmpy's own ``simulate_fmu`` (its CVode driver, its event loop), at the same tolerance: the project's
  CVode run must locate the ball's impacts no worse than fmpy does;
* scipy's ``solve_ivp`` (Radau) at rtol 1e-12 over the FMU's derivatives called through fmpy's
  ``FMU3Model`` directly (not the project's adapter): the motor-driven plant's armature (0.93 ms)
  makes it stiff at the output intervals used here;
* the unicycle's exact solution for commands held over a step (a circle arc).
"""

from __future__ import annotations

import math
import shutil

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi3 import FMU3Model

from c_fmus import c_fmus  # noqa: F401  (fixture)
from orchestrate.cosim.integrators import DEFAULT_RTOL, SOLVERS, SolverError, default_tolerance, resolve_tolerance, solver_name
from orchestrate.cosim.integrators.factory import make_integrator
from orchestrate.cosim.master import SimulationConfigError, SimulationError, simulate
from orchestrate.cosim.open_loop import InputTable, generic_plant, simulate_fmu
from orchestrate.plant.adapter import open_plant
from orchestrate.plant.errors import FMICallError

G, E = 9.81, 0.8


def impact_times(n: int) -> np.ndarray:
    """The first ``n`` impacts of the ball dropped from 1 m at rest (restitution E)."""
    t1 = math.sqrt(2.0 / G)
    times, up = [t1], E * G * t1
    for _ in range(n - 1):
        times.append(times[-1] + 2 * up / G)
        up *= E
    return np.array(times)


def ball_height(t: float) -> float:
    """The ball's exact height at ``t`` (between impacts a parabola)."""
    imp = impact_times(40)
    if t < imp[0]:
        return 1.0 - 0.5 * G * t * t
    k = int(np.searchsorted(imp, t, side="right")) - 1
    up = E ** (k + 1) * G * imp[0]
    tau = t - imp[k]
    return up * tau - 0.5 * G * tau * tau


def recorded_impacts(time: np.ndarray, bounces: np.ndarray) -> np.ndarray:
    """The times of the rows at which the bounce counter went up (the event row)."""
    return time[1:][np.diff(bounces) > 0]


# -- names and tolerances ---------------------------------------------------------------------------

def test_solver_names_are_checked_and_fmpy_spellings_accepted():
    assert [solver_name(s) for s in ("CVode", "cvode", " RK4", "Euler", "DOP853")] == \
        ["cvode", "cvode", "rk4", "euler", "dop853"]
    for bad in ("radau", "", "cvode2", None):
        with pytest.raises(SolverError, match="solver must be one of"):
            solver_name(bad)
    assert set(SOLVERS) == {"cvode", "rk4", "dop853", "euler"}


@pytest.mark.parametrize("bad", [0.0, -1e-6, 1.0, 2.0, math.nan, math.inf, True, "1e-6"])
def test_a_relative_tolerance_outside_0_1_is_refused(bad):
    with pytest.raises(SolverError, match="relative tolerance"):
        resolve_tolerance(None, bad)


def test_the_default_tolerance_is_the_fmus_default_experiment_else_fmpys(c_fmus, built_fmus):
    ball = read_model_description(str(c_fmus["bouncing_ball"]))
    assert default_tolerance(ball) is None                     # the C FMU declares none
    assert resolve_tolerance(ball, None) == DEFAULT_RTOL == 1e-5   # fmpy's default
    assert resolve_tolerance(ball, 1e-9) == 1e-9
    md = read_model_description(str(built_fmus["MotorDriven"]["ME3"]))
    declared = default_tolerance(md)
    if declared is not None:                                    # the project's FMUs declare one
        assert resolve_tolerance(md, None) == declared
        res = simulate_fmu(built_fmus["MotorDriven"]["ME3"], stop_time=0.01, output_interval=0.005)
        assert res.meta["relative_tolerance"] == declared


# -- CVode on the C FMUs: events -----------------------------------------------------------------------

@pytest.mark.parametrize("v", ["", "3"])
def test_cvode_locates_the_impacts_to_its_tolerance(c_fmus, v):
    """At rtol 1e-10 every impact time is within 1e-7 s of the closed form and the height at every row
    within 1e-7 m (CVode's root finding is to roundoff; what remains is the integration error carried
    over the bounces). Without the root function (events unlocated) the impacts would be off by up to
    a whole output interval (10 ms)."""
    res = simulate_fmu(c_fmus[f"bouncing_ball{v}"], stop_time=3.0, output_interval=0.01, solver="cvode",
                       relative_tolerance=1e-10, output=["h", "bounces"])
    assert res.status == "completed" and res.meta["solver"] == "cvode"
    exact = impact_times(6)
    rows = recorded_impacts(res["time"], res["bounces"])
    assert len(rows) == 6
    # an impact is recorded at the first row after it
    assert np.all(rows - exact >= -1e-9) and np.all(rows - exact < 0.01 + 1e-9)
    heights = np.array([ball_height(t) for t in res["time"]])
    assert np.max(np.abs(res["h"] - heights)) < 1e-7


@pytest.mark.parametrize("v", ["", "3"])
def test_cvode_impacts_no_worse_than_fmpys_at_the_same_tolerance(c_fmus, v, tmp_path):
    """The same FMU under fmpy's simulate_fmu (CVode, its default rtol 1e-5) and under the project's
    CVode at the same tolerance: the project's height error after six bounces is not larger than fmpy's
    (measured 2.0e-5 m against fmpy's 3.4e-5 m at t = 3 s)."""
    path = c_fmus[f"bouncing_ball{v}"]
    ref = fmpy.simulate_fmu(str(path), stop_time=3.0, output_interval=0.01, output=["h"])
    ours = simulate_fmu(path, stop_time=3.0, output_interval=0.01, output=["h"])
    assert ours.meta["relative_tolerance"] == 1e-5
    exact = ball_height(3.0)
    assert ours["time"][-1] == pytest.approx(3.0) and ref["time"][-1] == pytest.approx(3.0)
    assert abs(ours["h"][-1] - exact) <= abs(ref["h"][-1] - exact)


@pytest.mark.parametrize("v", ["", "3"])
def test_the_tolerance_reaches_cvode(c_fmus, v):
    """The error of the ball's height at 3 s falls as the tolerance is tightened: by more than 10x per
    two decades of rtol. A tolerance that did not reach the solver would give the same error each time."""
    errors = []
    for rtol in (1e-4, 1e-6, 1e-8, 1e-10):
        res = simulate_fmu(c_fmus[f"bouncing_ball{v}"], stop_time=3.0, output_interval=0.05, solver="cvode",
                           relative_tolerance=rtol, output=["h"])
        errors.append(abs(res["h"][-1] - ball_height(3.0)))
    assert all(b < a / 10 for a, b in zip(errors, errors[1:])), errors


@pytest.mark.parametrize("v", ["", "3"])
def test_cvode_on_time_events_and_a_step_event(c_fmus, v):
    """The stair: level + 1 at every whole second (time events), s' = 0.5 level, latched at the first
    completed integrator step with s >= 1 (a step event; exactly at t = 2.5). CVode in one-step mode
    tells the FMU after every internal step, so the latch comes within one internal step of 2.5 s."""
    res = simulate_fmu(c_fmus[f"stair{v}"], stop_time=4.0, output_interval=0.1, solver="cvode",
                       relative_tolerance=1e-10)
    t = res["time"]
    n = np.floor(t + 1e-9)
    exact = 0.5 * (n * (n - 1) / 2 + n * (t - n))
    assert np.max(np.abs(res["s"] - exact)) < 1e-8
    latched = t[np.asarray(res["latched"]) > 0.5]
    assert latched[0] == pytest.approx(2.5, abs=0.1 + 1e-9)


@pytest.mark.parametrize("v", ["", "3"])
def test_cvode_on_a_model_without_states(c_fmus, v):
    """discrete_io has no continuous state: CVode runs a dummy state and the FMU's functions for states
    are never called; its outputs follow the inputs table at every row (as under the fixed-step solvers)."""
    path = c_fmus[f"discrete_io{v}"]
    plant = generic_plant(path)
    table = {n: ([0.0, 0.5], [0.0, 1.0]) for n in plant.input_roles}
    plant.release()
    ours = simulate_fmu(path, stop_time=1.0, output_interval=0.1, input=table, solver="cvode")
    rk4 = simulate_fmu(path, stop_time=1.0, output_interval=0.1, input=table, solver="rk4")
    assert ours.names == rk4.names
    assert np.array_equal(ours.data, rk4.data)


def test_an_fmi_error_inside_cvodes_callback_is_raised_with_its_function(c_fmus):
    """The ball's derivatives return fmi2Error after fail_time: the error raised inside CVode's
    right-hand side comes out as the FMI call's error (not as a CVode failure), the rows before kept."""
    with pytest.raises(SimulationError, match="GetContinuousStateDerivatives failed") as info:
        simulate_fmu(c_fmus["bouncing_ball"], stop_time=1.0, output_interval=0.1, solver="cvode",
                     start_values={"fail_time": 0.25})
    assert isinstance(info.value.__cause__, FMICallError)
    assert 2 <= len(info.value.result) <= 4      # rows at 0, 0.1, 0.2 (the step from 0.2 fails)


def test_ctrl_c_inside_cvodes_callback_ends_the_advance(c_fmus):
    """A KeyboardInterrupt raised in the right-hand side (Ctrl-C arrives while CVode runs Python) is not
    swallowed by the C callback: advance raises it."""
    plant = generic_plant(c_fmus["bouncing_ball"])
    plant.initialize({})
    calls = {"n": 0}
    original = plant.state_derivatives_into      # what CVode's right-hand side calls

    def interrupted(t, x, dx):
        calls["n"] += 1
        if calls["n"] > 5:
            raise KeyboardInterrupt
        return original(t, x, dx)
    plant.state_derivatives_into = interrupted
    integ = make_integrator("cvode", plant, 1e-8)
    with pytest.raises(KeyboardInterrupt):
        integ.advance(0.0, 0.1, plant.states())
    integ.free()
    plant.release()


# -- stiff: the motor-driven plant against scipy's Radau --------------------------------------------

def _radau_reference(fmu_path, voltages: dict[str, float], times: np.ndarray, names: list[str], tmp_path):
    """solve_ivp Radau (rtol 1e-12, atol 1e-14) over the ME3 FMU's derivatives through fmpy's FMU3Model."""
    from scipy.integrate import solve_ivp

    md = read_model_description(str(fmu_path))
    unzip = tmp_path / "ref_unzip"
    shutil.unpack_archive(str(fmu_path), str(unzip), "zip")
    fmu = FMU3Model(guid=md.instantiationToken, unzipDirectory=str(unzip),
                    modelIdentifier=md.modelExchange.modelIdentifier, instanceName="ref")
    fmu.instantiate()
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu.enterInitializationMode(startTime=0.0)
    fmu.setFloat64([vr[n] for n in voltages], list(voltages.values()))
    fmu.exitInitializationMode()
    fmu.updateDiscreteStates()
    fmu.enterContinuousTimeMode()
    nx = md.numberOfContinuousStates
    buf = (fmpy.fmi3.fmi3Float64 * nx)()
    fmu.getContinuousStates(buf, nx)
    x0 = np.array(buf[:])
    dx = (fmpy.fmi3.fmi3Float64 * nx)()

    def f(t, x):
        fmu.setTime(t)
        fmu.setContinuousStates((fmpy.fmi3.fmi3Float64 * nx)(*x), nx)
        fmu.getContinuousStateDerivatives(dx, nx)
        return np.array(dx[:])
    sol = solve_ivp(f, (times[0], times[-1]), x0, method="Radau", t_eval=times, rtol=1e-12, atol=1e-14)
    assert sol.success
    out = {}
    for name in names:
        col = []
        for k in range(len(times)):
            fmu.setTime(times[k])
            fmu.setContinuousStates((fmpy.fmi3.fmi3Float64 * nx)(*sol.y[:, k]), nx)
            col.append(fmu.getFloat64([vr[name]])[0])
        out[name] = np.array(col)
    fmu.terminate()
    fmu.freeInstance()
    return out


def test_cvode_on_the_stiff_motor_plant_matches_radau(built_fmus, tmp_path):
    """MotorDriven (armature 0.93 ms) with 2 V / 1 V on its motors for 0.2 s at a 20 ms output interval:
    CVode at rtol 1e-10 within 1e-7 of each signal's range of Radau at rtol 1e-12 (ten times the
    tolerance: CVode's global error is a small multiple of its local tolerance over 10 restarts);
    RK4 at the same interval (h / tau = 21, outside its stability region) is off by more than the
    signals' range or diverges."""
    path = built_fmus["MotorDriven"]["ME3"]
    times = np.linspace(0.0, 0.2, 11)
    names = ["x", "theta", "v", "omega", "i_R", "i_L"]
    voltages = {"V_R": 2.0, "V_L": 1.0}
    ref = _radau_reference(path, voltages, times, names, tmp_path)
    table = {k: ([0.0], [val]) for k, val in voltages.items()}
    ours = simulate_fmu(path, stop_time=0.2, output_interval=0.02, input=table, output=names, solver="cvode",
                        relative_tolerance=1e-10)
    assert np.allclose(ours["time"], times)
    for n in names:
        span = np.ptp(ref[n]) or 1.0
        assert np.max(np.abs(ours[n] - ref[n])) < 1e-7 * span, n
    try:
        rk4 = simulate_fmu(path, stop_time=0.2, output_interval=0.02, input=table, output=names, solver="rk4")
        assert np.max(np.abs(rk4["i_R"] - ref["i_R"])) > np.ptp(ref["i_R"])
    except SimulationError as exc:
        assert "rk4" in str(exc) and "gains" not in str(exc)


# -- the communication grid -----------------------------------------------------------------------

def test_an_output_interval_that_does_not_divide_the_span_ends_with_a_shorter_step(c_fmus):
    """fmpy's rule: rows at t0 + i h, the last one at the stop time; the values there are those of an
    uninterrupted run (the ball's height against the closed form)."""
    h = 10.0 / 499
    res = simulate_fmu(c_fmus["bouncing_ball"], stop_time=1.0, output_interval=h, solver="cvode",
                       relative_tolerance=1e-10, output=["h"])
    t = res["time"]
    assert t[-1] == 1.0 and len(t) == math.ceil(1.0 / h) + 1
    assert np.allclose(np.diff(t[:-1]), h) and 0 < t[-1] - t[-2] < h
    assert abs(res["h"][-1] - ball_height(1.0)) < 1e-8
    ref = fmpy.simulate_fmu(str(c_fmus["bouncing_ball"]), stop_time=1.0, output_interval=h, output=["h"])
    assert ref["time"][-1] == pytest.approx(1.0)


def test_the_row_at_termination_has_the_values_after_the_event(c_fmus):
    """The ball terminates the simulation at its 3rd impact (max_bounces = 3): the last row is at that
    impact time with bounces = 3 (the event's new value) and the status says so. (fmpy's ME loop
    stops without a row there: its last row is the output point before, bounces = 2.)"""
    res = simulate_fmu(c_fmus["bouncing_ball"], stop_time=3.0, output_interval=0.01, solver="cvode",
                       relative_tolerance=1e-10, start_values={"max_bounces": 3}, output=["h", "bounces"])
    assert res.status.startswith("terminated by the FMU")
    t3 = impact_times(3)[-1]
    assert res["time"][-1] == pytest.approx(t3, abs=1e-7)
    assert res["bounces"][-1] == 3 and res["bounces"][-2] == 2
    assert res["time"][-2] < res["time"][-1]
    assert abs(res["h"][-1]) < 1e-7                 # on the ground, at the impact


# -- closed loop ----------------------------------------------------------------------------------

def test_rk4_on_the_kinematic_plant_is_the_arc_of_held_commands(built_fmus):
    """One RK4 step of the unicycle with (v, omega) held is the arc x = sin(omega h) v/omega ...: at
    h = 10 ms, omega = 2 rad/s RK4 is within (v/omega) (omega h)^5 / 120 = 1.3e-11 m of it (measured
    5.6e-13), which is why the default scenario keeps rk4 for this plant; CVode at rtol 1e-8 is within
    1e-7 m, DOP853 at 1e-12 within 1e-11 m."""
    plant = open_plant(built_fmus["Kinematic"]["ME3"])
    plant.initialize({"x": 0.0, "y": 0.0, "theta": 0.0})
    plant.set_inputs(np.array([1.0, 2.0]))
    h, v, w = 0.01, 1.0, 2.0
    arc = np.array([v / w * math.sin(w * h), v / w * (1 - math.cos(w * h)), w * h])
    for solver, bound in (("rk4", 0.5 * (w * h) ** 5 / 120), ("cvode", 1e-7), ("dop853", 1e-11)):
        integ = make_integrator(solver, plant, 1e-8 if solver == "cvode" else 1e-12)
        x = integ.advance(0.0, h, np.zeros(3))
        assert np.max(np.abs(x - arc)) < bound, solver
        getattr(integ, "free", lambda: None)()
    plant.release()


def test_rk4_converges_at_fourth_order_as_the_step_shrinks(built_fmus):
    """A result that depends on the step converges: RK4's error on the unicycle arc at h, h/2, h/4
    falls by ~2^5 = 32 per halving of a single step (local error O(h^5))."""
    plant = open_plant(built_fmus["Kinematic"]["ME3"])
    plant.initialize({"x": 0.0, "y": 0.0, "theta": 0.0})
    plant.set_inputs(np.array([1.0, 2.0]))
    errors = []
    for h in (0.4, 0.2, 0.1):
        arc = np.array([0.5 * math.sin(2 * h), 0.5 * (1 - math.cos(2 * h)), 2 * h])
        x = make_integrator("rk4", plant).advance(0.0, h, np.zeros(3))
        errors.append(np.max(np.abs(x - arc)))
    ratios = [a / b for a, b in zip(errors, errors[1:])]
    assert all(25 < r < 40 for r in ratios), ratios
    plant.release()


def test_continuous_mode_refuses_another_solver(built_fmus):
    from orchestrate import DixonGains, DixonRegulator

    plant = open_plant(built_fmus["Kinematic"]["ME3"])
    ctrl = DixonRegulator(DixonGains(), setpoint=(0.0, 0.0, 0.0))
    with pytest.raises(SimulationConfigError, match="continuous mode integrates"):
        simulate(plant, ctrl, stop_time=1.0, step=0.1, mode="continuous", solver="cvode")


def test_the_closed_loop_on_the_motor_plant_runs_on_cvode_by_default(built_fmus):
    """The master's default solver for a Model Exchange plant is CVode; on the stiff motor-driven plant
    at h = 20 ms (21 armature time constants) the voltage law runs where RK4 at the same step cannot."""
    from orchestrate.scenario.registry import make_controller

    plant = open_plant(built_fmus["MotorDriven"]["ME3"])
    ctrl = make_controller({"type": "backstepping-voltage", "sample_time": 0.02}, (0.0, 0.0, 0.0), plant, {})
    res = simulate(plant, ctrl, stop_time=2.0, step=0.02, initial_pose=(-0.3, -0.2, 0.5), loop="python")
    assert res.meta["solver"] == "cvode" and res.meta["error_controlled"] is True
    assert np.all(np.isfinite(res.data))
    plant = open_plant(built_fmus["MotorDriven"]["ME3"])
    ctrl = make_controller({"type": "backstepping-voltage", "sample_time": 0.02}, (0.0, 0.0, 0.0), plant, {})
    with pytest.raises(SimulationError, match="fixed-step rk4"):
        simulate(plant, ctrl, stop_time=2.0, step=0.02, initial_pose=(-0.3, -0.2, 0.5), solver="rk4")


def test_input_table_is_a_block_without_measurements():
    block = InputTable(("u",), {"u": ([0.0, 1.0], [0.0, 2.0])}, {"u": False}, {})
    assert block.signals(0.5, np.zeros(0), np.zeros(0))[0] == pytest.approx(1.0)


# -- the friction plant open loop: the case -------------------------------------------------

def test_friction_plant_open_loop_under_cvode_matches_fmpy_and_rk4_fails_in_one_open_loop_line(
        built_fmus, tmp_path, capsys):
    """MotorDrivenFriction_ME3 with 1 V on each motor (issue 22): at a 20 ms output interval RK4 is
    unstable on the 0.93 ms armature and the run ends with exit 2 and one line naming the fixed-step
    solver (not a controller's gains), no numpy warning, the rows before it in the CSV; CVode (the
    default) runs, and at a 3 ms interval its armature currents agree with fmpy's CVode (rtol 1e-10, an
    independent event loop over the same FMU) within 1e-6 of their range."""
    from orchestrate.cli import main

    path = built_fmus["MotorDrivenFriction"]["ME3"]
    table = tmp_path / "in.csv"
    table.write_text("time,V_R,V_L\n0,1,1\n10,1,1\n")
    out = tmp_path / "rk4"
    rc = main(["simulate", str(path), "--input-file", str(table), "--solver", "rk4", "--stop-time", "10",
               "--out", str(out), "--no-plots"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1, err
    assert "fixed-step rk4" in err[0] and "--solver cvode" in err[0] and "gains" not in err[0]
    assert "Warning" not in err[0]
    kept = np.genfromtxt(out / "result.csv", delimiter=",", names=True)
    assert len(kept) > 10 and np.all(np.isfinite(kept["i_R"]))
    assert main(["simulate", str(path), "--input-file", str(table), "--stop-time", "10",
                 "--out", str(tmp_path / "cv"), "--no-plots"]) == 0
    capsys.readouterr()
    names = ["i_R", "i_L", "x"]
    ours = simulate_fmu(path, stop_time=1.0, output_interval=0.003, input={"V_R": ([0.0], [1.0]),
                        "V_L": ([0.0], [1.0])}, output=names, relative_tolerance=1e-10)
    sig = np.array([(0.0, 1.0, 1.0), (1.0, 1.0, 1.0)], dtype=[("time", float), ("V_R", float), ("V_L", float)])
    ref = fmpy.simulate_fmu(str(path), stop_time=1.0, output_interval=0.003, input=sig, output=names,
                            relative_tolerance=1e-10)
    # fmpy records event rows too (record_events): keep its last row at each of our output times
    at = [int(np.nonzero(np.abs(ref["time"] - t) < 1e-9)[0][-1]) for t in ours["time"]]
    for n in names:
        span = np.ptp(ref[n][at]) or 1.0
        assert np.max(np.abs(ours[n] - ref[n][at])) < 1e-6 * span, n


@pytest.mark.parametrize("solver", ["cvode", "rk4"])
def test_an_input_that_moves_a_relation_is_an_event_at_its_output_point(built_fmus, solver):
    """The friction plant's amplifier clips V_L to V_max (12 V) through the relation V_L > V_max, which
    depends on the input only: when the held input jumps from 13 V to 11.5 V at t = 0.5 s the indicator
    changes sign at that output point, not inside a step. The row at 0.5 s and every one after must show
    the applied voltage min(V_L, V_max) = 11.5 V (the amplifier's closed form); without the event at the
    output point the FMU keeps its clipped branch (12 V) until some later event."""
    path = built_fmus["MotorDrivenFriction"]["ME3"]
    table = {"V_R": ([0.0], [1.0]), "V_L": ([0.0, 0.5, 0.5, 1.0], [13.0, 13.0, 11.5, 11.5])}
    res = simulate_fmu(path, stop_time=1.0, output_interval=0.01, input=table, solver=solver,
                       output=["V_L_applied", "V_R_applied"], relative_tolerance=1e-8)
    t = res["time"]
    expected = np.where(t < 0.5 - 1e-9, 12.0, 11.5)
    assert np.max(np.abs(res["V_L_applied"] - expected)) < 1e-12
    assert np.max(np.abs(res["V_R_applied"] - 1.0)) < 1e-12
