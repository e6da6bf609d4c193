"""The adapter on Model Exchange FMUs with events that this project did not generate: the C FMUs
of ``tests/plant/fmus_c`` (built at test time with gcc and fmpy's FMI headers, each as FMI 2.0 and
as FMI 3.0 -- parameter ``v``: "" or "3"), run open loop
through the project's master, each compared with its analytic solution and with fmpy's
``simulate_fmu`` (CVode, which handles events) within issue 13's target (2 % of each signal's
range at >= 98 % of the output points).

Tolerances against the analytic solutions: where a test names ``solver="rk4"`` (or dop853) the
master integrates with a method that is exact for the ball's quadratic flight and the stair's
piecewise-linear integral, so what remains is the event location by bisection (bracket
EVENT_TOLERANCE = 1e-10 s times a speed of at most 4.5 m/s, carried over six bounces) and rounding:
1e-8. The default solver, CVode (root finding of its own), is held to the same answers in
``tests/cosim/test_integrators.py``.
"""

from __future__ import annotations

import math

import fmpy
import numpy as np
import pytest

from agreement import assert_agree
from c_fmus import c_fmus  # noqa: F401  (fixture)
from orchestrate.cosim.master import SimulationError, simulate
from orchestrate.cosim.native_loop import native_support
from orchestrate.cosim.open_loop import generic_plant, simulate_fmu
from orchestrate.plant.errors import FMICallError
from orchestrate.plant.events import EVENT_TOLERANCE

G, E, H0 = 9.81, 0.8, 1.0


def ball(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Analytic height, speed and number of bounces of the ball dropped from H0 at rest."""
    t1 = math.sqrt(2 * H0 / G)
    h, v, n = np.empty(len(t)), np.empty(len(t)), np.zeros(len(t))
    for k, tt in enumerate(t):
        if tt < t1:
            h[k], v[k] = H0 - 0.5 * G * tt ** 2, -G * tt
            continue
        tk, vk, bounces = t1, E * G * t1, 1
        while tt >= tk + 2 * vk / G:
            tk, vk, bounces = tk + 2 * vk / G, vk * E, bounces + 1
        h[k], v[k], n[k] = vk * (tt - tk) - 0.5 * G * (tt - tk) ** 2, vk - G * (tt - tk), bounces
    return h, v, n


def impact_times(n: int) -> list[float]:
    t1 = math.sqrt(2 * H0 / G)
    times, v = [t1], E * G * t1
    for _ in range(n - 1):
        times.append(times[-1] + 2 * v / G)
        v *= E
    return times


def _agree(res, ref, names):
    assert_agree(res.time, res, ref, names)


FMI = pytest.mark.parametrize("v", ["", "3"], ids=["fmi2", "fmi3"])


@FMI
@pytest.mark.parametrize("integrator", ["rk4", "dop853"])
def test_bouncing_ball_state_events_match_the_analytic_bounces_and_fmpy(c_fmus, integrator, v):
    res = simulate_fmu(c_fmus["bouncing_ball" + v], output_interval=1e-3, integrator=integrator)
    assert res.status == "completed" and res.time[-1] == pytest.approx(3.0)
    h, speed, n = ball(res.time)
    assert np.max(np.abs(res["h"] - h)) < 1e-8 and np.max(np.abs(res["v"] - speed)) < 1e-8
    assert np.min(res["h"]) > -1e-8                        # never through the floor
    assert np.array_equal(res["bounces"], n)               # Integer output (fmi2GetInteger / fmi3GetInt32)
    assert np.array_equal(res["falling"], (speed < 0).astype(float))   # Boolean output, 0/1
    if v == "3":       # Float32 output (fmi3GetFloat32): h to single precision
        assert np.max(np.abs(res["h_f32"] - res["h"])) <= 1e-7 and not np.array_equal(res["h_f32"], res["h"])
    ref = fmpy.simulate_fmu(str(c_fmus["bouncing_ball" + v]), output_interval=1e-3)
    _agree(res, ref, ["h", "v", "bounces"])


@FMI
def test_a_state_event_is_located_to_the_stated_tolerance(c_fmus, v):
    """With a 10 ms step, the first impact (t1 = 0.4515 s) lies inside a step: located by bisection,
    the rebound speed and hence the second impact time follow from it."""
    res = simulate_fmu(c_fmus["bouncing_ball" + v], output_interval=1e-2, solver="rk4")
    t = impact_times(2)
    k = int(np.argmax(res["bounces"] >= 2))
    assert res.time[k - 1] < t[1] <= res.time[k]
    h, _, _ = ball(res.time)
    assert np.max(np.abs(res["h"] - h)) < 1e-8 + 10 * EVENT_TOLERANCE * G * t[0]


@FMI
def test_time_events_and_a_step_event_on_the_stair(c_fmus, v):
    res = simulate_fmu(c_fmus["stair" + v], output_interval=1e-2)
    t = res.time
    level = np.floor(t + 1e-9)
    assert np.array_equal(res["level"], level)                          # time events at 1, 2, 3, 4 s
    assert np.array_equal(res["odd"], level % 2)
    assert np.max(np.abs(res["s"] - 0.5 * (level * (level - 1) / 2 + level * (t - level)))) < 1e-9
    # the step event: latched at the first completed step with s >= 1 (s = 1 at t = 2.5 s)
    first = t[np.argmax(res["latched"] > 0)]
    assert 2.5 - 1e-9 <= first <= 2.51 + 1e-9
    ref = fmpy.simulate_fmu(str(c_fmus["stair" + v]), output_interval=1e-2)
    _agree(res, ref, ["s", "y", "level", "odd", "latched"])


def test_without_time_events_the_stair_would_stay_at_level_0(c_fmus, monkeypatch):
    """The stair test can fail: if the adapter ignored nextEventTime, the level would never rise."""
    from orchestrate.plant.adapter import Plant

    orig = Plant._event_iteration

    def no_time_events(self, t):
        changed = orig(self, t)
        self.next_event_time = math.inf
        return changed
    monkeypatch.setattr(Plant, "_event_iteration", no_time_events)
    res = simulate_fmu(c_fmus["stair"], output_interval=1e-2)
    assert np.all(res["level"] == 0)


@FMI
def test_a_model_without_states_and_discrete_inputs_set_in_event_mode(c_fmus, v):
    """nx = 0 (GetContinuousStates is not called with nx = 0: the FMU refuses it), Integer/Boolean
    inputs written only in event mode (the FMU refuses them in continuous-time mode), an enumeration
    output (FMI 3: Int64), and in FMI 3 a Float32 input k."""
    table = {"n_in": ([0, 1, 1, 2.5, 2.5], [0, 0, 3, 3, -2]), "on": ([0, 2, 2], [0, 0, 1]),
             "k": ([0, 4], [1, 3])}
    res = simulate_fmu(c_fmus["discrete_io" + v], input=table)
    t = res.time
    n_in = np.where(t < 1, 0, np.where(t < 2.5, 3, -2))
    on = (t >= 2).astype(float)
    k = 1 + 0.5 * t
    assert res.status == "completed" and len(t) == 401
    assert np.array_equal(res["doubled"], 2 * n_in)
    assert np.array_equal(res["flag"], on)
    assert np.array_equal(res["mode"], 1 + on)
    if v == "3":
        k = k.astype(np.float32).astype(float)             # written through fmi3SetFloat32
    assert np.max(np.abs(res["y"] - (k * n_in + on * np.sin(t)))) < 1e-12
    sig = np.array([(0, 0, 1, False), (1, 0, 1.5, False), (1, 3, 1.5, False), (2, 3, 2, False), (2, 3, 2, True),
                    (2.5, 3, 2.25, True), (2.5, -2, 2.25, True), (4, -2, 3, True)],
                   dtype=[("time", float), ("n_in", np.int32), ("k", np.float32 if v else float), ("on", np.bool_)])
    ref = fmpy.simulate_fmu(str(c_fmus["discrete_io" + v]), input=sig, output_interval=1e-2)
    _agree(res, ref, ["y", "doubled", "mode", "flag"])


@FMI
def test_a_discrete_float64_input_is_written_in_event_mode_only(c_fmus, v):
    """A Real/Float64 input of variability discrete (the C FMU discrete_gain, not made by this project)
    may change only in event mode (FMI 2.0.4 section 3.2.3, FMI 3.0 section 3.2.1): the FMU refuses a
    write in continuous-time mode (an error status) and takes g only at events. The output is the input
    as a step function (closed form, exact: a copy of the written double)."""
    table = {"g": ([0, 1, 1, 2.5, 2.5], [1, 1, 3, 3, -2])}
    res = simulate_fmu(c_fmus["discrete_gain" + v], input=table)
    t = res.time
    assert res.status == "completed" and len(t) == 401
    assert np.array_equal(res["y"], np.where(t < 1, 1.0, np.where(t < 2.5, 3.0, -2.0)))


@FMI
def test_terminate_simulation_ends_the_run_at_the_third_impact(c_fmus, v):
    """The last row is at the third impact itself (located to EVENT_TOLERANCE), with the count after it."""
    res = simulate_fmu(c_fmus["bouncing_ball" + v], output_interval=1e-3, start_values={"max_bounces": 3},
                       solver="rk4")
    t3 = impact_times(3)[2]
    assert res.status == f"terminated by the FMU at t = {t3:.6g} s"
    assert abs(res.time[-1] - t3) <= 2 * EVENT_TOLERANCE and res["bounces"][-1] == 3
    assert res.time[-2] < t3 <= res.time[-2] + 1e-3 and res["bounces"][-2] == 2


@FMI
def test_an_error_status_of_get_derivatives_stops_the_run(c_fmus, v):
    """Mutation of issue 13: an ignored error status of GetContinuousStateDerivatives survived."""
    plant = generic_plant(c_fmus["bouncing_ball" + v], ["h"])
    plant.initialize({"fail_time": 0.5})
    x = plant.states()
    assert plant.state_derivatives(0.4, x).tolist() == [0.0, -9.81]
    with pytest.raises(FMICallError, match="GetContinuousStateDerivatives failed with status 3"):
        plant.state_derivatives(0.6, x)
    plant.close()
    with pytest.raises(SimulationError, match="GetContinuousStateDerivatives failed") as err:
        simulate_fmu(c_fmus["bouncing_ball" + v], output_interval=1e-2, start_values={"fail_time": 0.5})
    assert err.value.result.time[-1] == pytest.approx(0.5)


def test_event_fmus_stay_on_the_python_loop(c_fmus):
    plant = generic_plant(c_fmus["bouncing_ball"], ["h"])
    assert "events" in native_support(plant, None)
    assert plant.nz == 1 and plant.has_events


@FMI
def test_continuous_mode_handles_state_time_and_step_events(c_fmus, v):
    """The continuous mode (DOP853 over the whole run, restarted at every event) on the ball and the
    stair: the same analytic answers, to the solver's tolerance (rtol 1e-10) instead of RK4's exactness."""
    from orchestrate.cosim.open_loop import InputTable

    res = simulate(generic_plant(c_fmus["bouncing_ball" + v], ["h", "bounces"]), InputTable((), {}, {}, {}),
                   stop_time=3.0, step=1e-3, mode="continuous")
    h, _, n = ball(res.time)
    assert res.status == "completed" and np.max(np.abs(res["h"] - h)) < 1e-7
    assert np.array_equal(res["bounces"], n)
    res = simulate(generic_plant(c_fmus["stair" + v], ["s", "level", "latched"]), InputTable((), {}, {}, {}),
                   stop_time=4.5, step=1e-2, mode="continuous")
    t, level = res.time, np.floor(res.time + 1e-9)
    assert np.array_equal(res["level"], level)
    assert np.max(np.abs(res["s"] - 0.5 * (level * (level - 1) / 2 + level * (t - level)))) < 1e-9
    assert np.all(res["latched"][t >= 3.0] == 1) and np.all(res["latched"][t < 2.5 - 1e-9] == 0)


def test_continuous_mode_refuses_discrete_inputs_in_one_line(c_fmus):
    from orchestrate.cosim.open_loop import InputTable

    plant = generic_plant(c_fmus["discrete_io"], ["y"])
    block = InputTable(plant.input_roles, {}, {}, {"k": 1.0, "n_in": 0.0, "on": 0.0})
    with pytest.raises(ValueError, match="continuous mode cannot drive discrete inputs"):
        simulate(plant, block, stop_time=1.0, step=0.1, mode="continuous")


def test_an_fmu_without_inputs_gets_the_closed_loop_hint_only_if_it_has_a_pose(c_fmus):
    """Issue 13: the '(a closed-loop model? --engine compiled ...)' hint was printed for any FMU
    without inputs; the stair has none and no pose: it is pointed to `simulate` instead."""
    from orchestrate.plant.adapter import PlantError, open_plant

    with pytest.raises(PlantError) as err:
        open_plant(c_fmus["stair"])
    assert "has no input variables" in str(err.value) and "closed-loop" not in str(err.value)
    assert "`wmr-cosim simulate` runs it open loop" in str(err.value)


def test_the_regulator_on_a_robot_with_state_events(c_fmus, built_fmus, monkeypatch):
    """The Dixon regulator on a C kinematic robot whose event indicator x - wall counts the crossings
    of a line (the motion is the unicycle's): the master locates and handles every crossing in the
    closed loop and the run follows the project's Kinematic plant; the native loop, which does not
    handle events, leaves such a plant to the Python loop ('auto', meta['loop_note']) or refuses it."""
    from orchestrate.controllers.dixon.compiled import CompiledDixonRegulator
    from orchestrate.controllers.dixon.gains import DixonGains
    from orchestrate.plant.adapter import Plant, open_plant

    gains, goal, start = DixonGains(k=1.0, alpha0=3.0, alpha1=0.4), (0.5, -0.3, 0.2), (-1.0, 0.7, 2.5)
    events = []
    orig = Plant.handle_event

    def counting(self, t, x):
        events.append(t)
        return orig(self, t, x)
    monkeypatch.setattr(Plant, "handle_event", counting)
    kw = dict(stop_time=15.0, step=0.01, initial_pose=start, solver="rk4")
    res = simulate(open_plant(c_fmus["wall_robot"]), CompiledDixonRegulator(gains, goal), **kw)
    assert res.meta["loop"] == "python" and res.meta["loop_note"] == "the FMU has events (the native loop does not handle them)"
    crossings = int(np.sum(np.diff(np.sign(res["x"] + 0.5)) != 0))
    assert crossings >= 1 and len(events) == crossings
    ref = simulate(open_plant(built_fmus["Kinematic"]["ME2"]), CompiledDixonRegulator(gains, goal), loop="python", **kw)
    for c in ("x", "y", "theta", "v", "omega"):
        assert np.max(np.abs(res[c] - ref[c])) < 1e-6, c     # RK4 steps split at the crossings
    with pytest.raises(ValueError, match="loop 'native' is not available: the FMU has events"):
        simulate(open_plant(c_fmus["wall_robot"]), CompiledDixonRegulator(gains, goal), loop="native", **kw)


def _stair_stop(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Analytic counter and s of stair_stop.c on the record's times, the values after each event:
    counter = floor(t) + 1 (10 from the terminating event at t = 9 s on), s = n (n + 1) / 2 + (n + 1) (t - n)."""
    n = np.floor(t + 1e-9)
    return np.minimum(n + 1, 10), n * (n + 1) / 2 + (n + 1) * (t - n)


@FMI
def test_the_record_ends_at_the_terminating_event_with_the_values_after_it(c_fmus, v):
    """stair_stop.c (issue 22, the Reference FMUs' Stair): terminateSimulation in the event iteration at
    t = 9 s, where counter becomes 10. The record's last row is t = 9 s with counter 10 and s = 45.

    Against fmpy's simulate_fmu (CVode, rtol 1e-10): the same grid up to and including t = 9 s, the same
    s everywhere and the same counter before 9 s. At t = 9 s fmpy 0.3.32's ME loop records the values
    *before* the event (it samples before the event iteration, and terminateSimulation ends its loop
    without a sample after it), so its last counter is 9; the values after the event are the analytic ones."""
    fmu = c_fmus["stair_stop" + v]
    res = simulate_fmu(fmu, output_interval=0.02, solver="rk4")
    assert res.status == "terminated by the FMU at t = 9 s"
    assert res.time[-1] == pytest.approx(9.0, abs=1e-12)
    assert (res["counter"][-1], res["s"][-1]) == (10, pytest.approx(45.0, abs=1e-9))
    counter, s = _stair_stop(res.time)
    assert np.array_equal(res["counter"], counter)
    assert np.max(np.abs(res["s"] - s)) < 1e-9           # RK4 is exact on a piecewise-constant rate
    ref = fmpy.simulate_fmu(str(fmu), output_interval=0.02, relative_tolerance=1e-10)
    keep = np.r_[ref["time"][1:] != ref["time"][:-1], True]      # the after-event row at an event time
    np.testing.assert_allclose(ref["time"][keep], res.time, atol=1e-9)
    assert np.max(np.abs(ref["s"][keep] - res["s"])) < 1e-6
    assert np.array_equal(ref["counter"][keep][:-1], res["counter"][:-1]) and ref["counter"][-1] == 9


