"""WMR.Plants.MotorDrivenFriction (issue 17): its four FMUs against an independent reference, breakaway,
the amplifier limit, the energy balance, and a closed loop through ``wmr-cosim run``.

References and why they are independent of the model and the compiler:

* ``tests/friction_reference.py``: the same robot in numpy, integrated by ``scipy.integrate.solve_ivp``
  (DOP853, rtol 1e-10) with event functions for the mode switches -- body coordinates instead of the
  model's wheel speeds, the holding torques as Lagrange multipliers of a linear solve instead of the
  model's closed form, and the modes decided by enumerating the complementarity problem;
* fmpy's ``simulate_fmu`` with CVode and its own event handling (the Model Exchange FMUs) and its
  Co-Simulation loop (the CS FMUs, their own error-controlled integrator with the events located
  inside its steps);
* closed forms: the breakaway time of a held wheel and the amplifier's ``min(max(V, -V_max), V_max)``.

Tolerance "2 % of the range" (issue 17's target): every continuous signal (pose, speeds, currents)
within 2 % of the reference's peak-to-peak at every output point; the signals that jump at events
(friction torques, stuck flags, applied voltages) at >= 98 % of the points (``agreement``), since a
point next to an event may fall on the other side of it in a run whose event time differs by less
than an output interval.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from fmpy import simulate_fmu
from scipy.integrate import cumulative_trapezoid

from agreement import MIN_FRACTION_OF_POINTS, RANGE_FRACTION, fraction_agreeing
from friction_reference import FrictionRobot, parameters_of_fmu, simulate_reference
from orchestrate.cli import main

VARIANTS = ("ME3", "ME2", "CS3", "CS2")
CONTINUOUS = ("x", "y", "theta", "v", "omega", "w_R", "w_L", "i_R", "i_L")
JUMPING = ("V_R_applied", "V_L_applied", "tau_f_R", "tau_f_L", "stuck_R", "stuck_L")
OUTPUT_INTERVAL = 1e-3        # the CS FMUs' communication step (their DefaultExperiment stepSize)
#: "At rest" in fmpy's CVode runs: its Newton corrections solve a linear system that mixes rounding of
#: the moving currents into the held wheels' states (1.2e-20 rad/s measured over 0.2 s); the CS FMUs'
#: explicit Runge-Kutta steps add zeros, so there a held wheel is exactly 0.0.
AT_REST = {"ME3": 1e-15, "CS3": 0.0}

#: Piecewise-constant commands (V_R, V_L) from each time on: the right wheel breaks away while the left
#: one is held by its share of the coupling; both saturate at 12 V; the right wheel reverses through
#: zero while the left stops and sticks (0.2 V holds it below tau_S); both stop and stick.
PHASES = ((0.0, 3.0, 0.0), (1.0, 20.0, 15.0), (2.0, -2.0, 0.2), (3.0, 0.0, 0.0))
STOP = 4.0


@pytest.fixture(scope="module")
def fmus(built_fmus):
    return built_fmus["MotorDrivenFriction"]


@pytest.fixture(scope="module")
def params(fmus):
    return parameters_of_fmu(fmus["ME3"])


def _command(phases):
    times = np.array([p[0] for p in phases])

    def v_cmd(t: float) -> np.ndarray:
        k = int(np.searchsorted(times, t, side="right")) - 1
        return np.array(phases[max(k, 0)][1:], dtype=float)

    return v_cmd


def _signal(phases, stop: float) -> np.ndarray:
    """fmpy's input table: each phase's value from its start, a repeated time at each jump."""
    rows = []
    for k, (t0, vr, vl) in enumerate(phases):
        t1 = phases[k + 1][0] if k + 1 < len(phases) else stop
        rows += [(t0, vr, vl), (t1, vr, vl)]
    return np.array(rows, dtype=[("time", float), ("V_R", float), ("V_L", float)])


#: fmpy's wall-clock limit per run [s]: a model that chatters (e.g. a wheel that never sticks again
#: oscillating through zero) ends early, short of the stop time, and fails, instead of hanging; the
#: runs here take 0.01-0.5 s.
FMPY_TIMEOUT = 60.0


def _fmpy_run(fmu, phases, stop: float, output_interval: float = OUTPUT_INTERVAL, **kw) -> np.ndarray:
    res = simulate_fmu(str(fmu), stop_time=stop, output_interval=output_interval, input=_signal(phases, stop),
                       output=list(CONTINUOUS + JUMPING), timeout=FMPY_TIMEOUT, **kw)
    assert res["time"][-1] == pytest.approx(stop), f"{fmu}: stopped at t = {res['time'][-1]} (fmpy timeout)"
    return res


def _after_events(res) -> dict[str, np.ndarray]:
    """One row per time: the after-event row where fmpy recorded an event twice."""
    keep = np.r_[res["time"][1:] != res["time"][:-1], True]
    return {name: res[name][keep] for name in res.dtype.names}


def _on_grid(res: dict, h: float = OUTPUT_INTERVAL) -> dict[str, np.ndarray]:
    """One row per point of the output grid: the last one at or (by rounding) just after it.

    fmpy adds a row at every event in a Model Exchange run; between two grid points a reference on
    the grid would be interpolated across a fast transient of the currents.
    """
    t = res["time"]
    grid = np.arange(0.0, t[-1] + h / 2, h)
    rows = np.searchsorted(t, grid + 1e-9, side="right") - 1
    return {name: values[rows] for name, values in res.items()}


def _deviation(t, ours: dict, t_ref, ref: dict) -> dict[str, float]:
    """Largest |ours - ref| over ref's range (continuous signals), and the fraction of agreeing points (jumping ones)."""
    out = {}
    for name in CONTINUOUS:
        r = np.interp(t, t_ref, ref[name])
        out[name] = float(np.abs(ours[name] - r).max() / max(np.ptp(ref[name]), 1e-12))
    for name in JUMPING:
        out[name] = fraction_agreeing(t, ours[name], t_ref, ref[name])
    return out


def _assert_agrees(dev: dict[str, float], what: str) -> None:
    for name in CONTINUOUS:
        assert dev[name] <= RANGE_FRACTION, (what, name, dev[name])
    for name in JUMPING:
        assert dev[name] >= MIN_FRACTION_OF_POINTS, (what, name, dev[name])


@pytest.fixture(scope="module")
def reference(params):
    t = np.arange(0.0, STOP + OUTPUT_INTERVAL / 2, OUTPUT_INTERVAL)
    return t, simulate_reference(params, _command(PHASES), t, breaks=[p[0] for p in PHASES])


@pytest.fixture(scope="module")
def reference_on(params):
    """``get(phases, t)``: :func:`simulate_reference` of a constant-from-``t = 0`` command at the times ``t``,
    solved once per (phases, t) and shared: the mirror run of the held-right-wheel test is the held-left-wheel
    test's reference (same grid on CS3, and on ME3 the same mirrored event rows), and the two variants of the
    breaking-loose test ask for the same fixed grid."""
    cache: dict[tuple, dict[str, np.ndarray]] = {}

    def get(phases, t: np.ndarray) -> dict[str, np.ndarray]:
        t = np.asarray(t, dtype=float)
        key = (tuple(phases), t.tobytes())
        if key not in cache:
            cache[key] = simulate_reference(params, _command(phases), t)
        return cache[key]

    return get


@pytest.fixture(scope="module")
def phase_runs(fmus):
    """``get(variant)``: fmpy's run of the FMU through :data:`PHASES` (CVode at rtol 1e-8 for ME, the CS
    FMUs' own integrator), on the output grid; run once per variant and shared by the tests against the
    reference and against the ME3 run (they ran the same four runs, ME3 twice)."""
    cache: dict[str, dict[str, np.ndarray]] = {}

    def get(variant: str) -> dict[str, np.ndarray]:
        if variant not in cache:
            kw = {"relative_tolerance": 1e-8} if variant.startswith("ME") else {}
            cache[variant] = _on_grid(_after_events(_fmpy_run(fmus[variant], PHASES, STOP, **kw)))
        return cache[variant]

    return get


@pytest.fixture(scope="module")
def me_run(phase_runs):
    return phase_runs("ME3")


# -- agreement ------------------------------------------------------------------------------------
def test_reference_passes_through_every_mode(reference):
    # the scenario has teeth: both wheels stick, slide both ways and saturate
    _, ref = reference
    for side in ("R", "L"):
        assert ref[f"stuck_{side}"].min() == 0 and ref[f"stuck_{side}"].max() == 1
        assert np.abs(ref[f"V_{side}_applied"]).max() == 12.0
    assert ref["w_R"].min() < -1 and ref["w_R"].max() > 1 and ref["w_L"].max() > 1
    assert len(ref["events"]) >= 5


@pytest.mark.parametrize("variant", VARIANTS)
def test_fmus_agree_with_the_solve_ivp_reference(phase_runs, reference, variant):
    t_ref, ref = reference
    res = phase_runs(variant)
    assert res["time"].size == t_ref.size
    dev = _deviation(res["time"], res, t_ref, ref)
    _assert_agrees(dev, variant)
    # all event-located: CVode at rtol 1e-8 (ME), the CS FMUs' own integrator at their default
    # tolerance, DOP853 at 1e-10 (the reference): 5.4e-6 of the range measured for all four (the
    # currents, the same for each: the reference's own error); 1e-4 still tells a mode switch misplaced
    # by a tenth of a millisecond
    assert max(dev[name] for name in CONTINUOUS) <= 1e-4, dev


@pytest.mark.parametrize("variant", ("ME2", "CS3", "CS2"))
def test_variants_agree_with_fmpys_me_run(phase_runs, me_run, variant):
    # issue 17's target: the ME and CS variants within 2 % of each signal's range of fmpy's ME3 run
    res = phase_runs(variant)
    _assert_agrees(_deviation(res["time"], res, me_run["time"], me_run), variant)


# -- breakaway ------------------------------------------------------------------------------------
def _threshold_voltage(p) -> float:
    """Armature voltage whose stall current gives the static friction torque at the wheel: tau_S R_a/(eta N k)."""
    return p["tau_S"] * p["R_a"] / (p["eta"] * p["N"] * p["k"])


@pytest.mark.parametrize("variant", ("ME3", "CS3"))
def test_a_wheel_below_the_static_torque_stays_at_rest(fmus, params, variant):
    # both wheels at 98 % of the threshold: the current settles at V/R_a (the rotor never turns, so no
    # back EMF), the holding torque eta N k i stays below tau_S, and nothing moves -- exactly
    V = 0.98 * _threshold_voltage(params)
    res = _fmpy_run(fmus[variant], ((0.0, V, V),), 0.2)
    for name in ("x", "y", "theta", "v", "omega", "w_R", "w_L"):
        assert np.abs(res[name]).max() <= AT_REST[variant], name
    assert np.all(res["stuck_R"] == 1.0) and np.all(res["stuck_L"] == 1.0)
    assert res["i_R"][-1] == pytest.approx(V / params["R_a"], rel=1e-6)       # 200 time constants
    # the friction holds exactly what the motor delivers (no other torque at rest)
    tau_m = params["eta"] * params["N"] * params["k"] * res["i_R"]
    np.testing.assert_allclose(res["tau_f_R"], tau_m, rtol=1e-12, atol=1e-15)
    assert res["tau_f_R"].max() < params["tau_S"]


def test_the_static_friction_default_is_the_stated_one(fmus):
    """Every other test reads tau_S from the FMU, so its default is pinned here against its stated sources:
    docs/plants.md's "±`tau_S` (0.3 N·m)" and breakaway voltage "= 0.30 V", and the parameter's own description
    in modelDescription.xml ("estimate: 1.5 tau_C", with tau_C = 0.2 N·m, the sliding torque docs/plants.md states).
    Exact: 0.3 is a literal of the model, carried through as a double."""
    import re
    from pathlib import Path

    from fmpy import read_model_description

    readme = (Path(__file__).resolve().parents[2] / "docs" / "plants.md").read_text(encoding="utf-8")
    stated = re.search(r"±`tau_S` \(([0-9.]+) N·m\)", readme)
    assert stated is not None, "docs/plants.md no longer states tau_S"
    volts = re.search(r"`tau_S R_a/\(eta N k\)` = ([0-9.]+) V", readme)
    assert volts is not None, "docs/plants.md no longer states the breakaway voltage"
    for variant in VARIANTS:
        md = read_model_description(str(fmus[variant]))
        var = {v.name: v for v in md.modelVariables}
        p = parameters_of_fmu(fmus[variant])
        assert p["tau_S"] == float(stated.group(1)), variant
        factor = re.search(r"estimate: ([0-9.]+) tau_C", var["tau_S"].description)
        assert factor is not None and p["tau_S"] == pytest.approx(float(factor.group(1)) * p["tau_C"], rel=1e-15)
        assert _threshold_voltage(p) == pytest.approx(float(volts.group(1)), abs=0.005)   # stated to 2 digits


@pytest.mark.parametrize("variant", ("ME3", "CS3"))
def test_the_static_friction_parameter_sets_the_breakaway(fmus, params, variant):
    # tau_S is used, not only declared: at 102 % of the default threshold the wheels break away with the
    # default (test below) but stay at rest, exactly, when the FMU is given tau_S 10 % higher
    V = 1.02 * _threshold_voltage(params)
    res = _fmpy_run(fmus[variant], ((0.0, V, V),), 0.2, start_values={"tau_S": 1.1 * params["tau_S"]})
    for name in ("x", "v", "w_R", "w_L"):
        assert np.abs(res[name]).max() <= AT_REST[variant], name
    assert np.all(res["stuck_R"] == 1.0) and np.all(res["stuck_L"] == 1.0)


@pytest.mark.parametrize("variant", ("ME3", "CS3"))
def test_a_wheel_above_the_static_torque_breaks_away_when_the_current_reaches_it(fmus, params, variant):
    # 102 % of the threshold: i(t) = V/R_a (1 - exp(-t R_a/L_a)) while held, so the holding torque
    # reaches tau_S at t* = -(L_a/R_a) ln(1 - tau_S R_a/(eta N k V)) = 3.6 ms; then both wheels slide
    p = params
    V = 1.02 * _threshold_voltage(p)
    t_star = -(p["L_a"] / p["R_a"]) * math.log(1.0 - p["tau_S"] * p["R_a"] / (p["eta"] * p["N"] * p["k"] * V))
    # ME3: t* (3.6 ms) resolved at 10 us over the first 20 ms, and every check again over the whole 0.5 s at
    # the 1 ms grid (one run at 10 us over 0.5 s, 50000 rows, was 3.5 s of fmpy's per-row loop; the
    # sliding after 20 ms is checked at every row of the coarse run either way); CS3 at its 1 ms step
    runs = [(1e-5, 0.02), (OUTPUT_INTERVAL, 0.5)] if variant == "ME3" else [(OUTPUT_INTERVAL, 0.5)]
    for dt, stop in runs:
        res = _after_events(_fmpy_run(fmus[variant], ((0.0, V, V),), stop, output_interval=dt))
        t = res["time"]
        before, after = t < t_star - dt, t > t_star + dt
        assert before.any() and after.any(), (dt, stop)
        assert np.abs(res["w_R"][before]).max() <= AT_REST[variant] and np.all(res["stuck_R"][before] == 1.0)
        assert np.all(res["w_R"][after] > 0.0) and np.all(res["stuck_R"][after] == 0.0)
        assert res["x"][-1] > 0.0
        np.testing.assert_allclose(res["w_R"], res["w_L"], rtol=1e-12, atol=AT_REST[variant])   # symmetric: no turning
        # sliding: the friction is the Coulomb torque plus the viscous one
        np.testing.assert_allclose(res["tau_f_R"][after], p["tau_C"] + p["c_w"] * res["w_R"][after], rtol=1e-12)


@pytest.mark.parametrize("variant", ("ME3", "CS3"))
def test_the_held_wheel_takes_its_share_of_the_other_wheels_acceleration(fmus, reference_on, variant):
    # 3 V on the right wheel only: it breaks away after 0.1 ms; the left wheel stays at exactly zero,
    # its friction holding -M_c der(w_R) (the mass matrix's coupling), which the reference computes as
    # the Lagrange multiplier of its constraint
    phases = ((0.0, 3.0, 0.0),)
    res = _after_events(_fmpy_run(fmus[variant], phases, 0.5))
    t = res["time"]
    ref = reference_on(phases, t)
    assert np.abs(res["w_L"]).max() <= AT_REST[variant] and np.all(res["stuck_L"][1:] == 1.0)
    assert np.all(res["w_R"][t > 2e-3] > 0.0)
    late = t > 0.01
    hold = ref["tau_f_L"][late]
    assert np.abs(hold).max() > 1e-3                                   # a torque is really held
    np.testing.assert_allclose(res["tau_f_L"][late], hold, atol=RANGE_FRACTION * np.ptp(hold))


@pytest.mark.parametrize("variant", ("ME3", "CS3"))
def test_the_held_right_wheel_takes_its_share_of_the_left_wheels_acceleration(fmus, reference_on, variant):
    # The mirror of the test above: 3 V on the left wheel only, the right one held. Its recorded friction
    # torque tau_f_R = u_R - M_c der(w_L) is checked against the reference's Lagrange multiplier (the KKT
    # solve of friction_reference, which never writes the coupling term out), so a wrong sign of the
    # coupling in the right wheel's holding torque shows: the coupling is the whole of it here (u_R = 0
    # but for the body's small viscous terms), so a flipped sign flips the torque.
    phases = ((0.0, 0.0, 3.0),)
    res = _after_events(_fmpy_run(fmus[variant], phases, 0.5))
    t = res["time"]
    ref = reference_on(phases, t)
    assert np.abs(res["w_R"]).max() <= AT_REST[variant] and np.all(res["stuck_R"][1:] == 1.0)
    assert np.all(res["w_L"][t > 2e-3] > 0.0)
    late = t > 0.01
    hold = ref["tau_f_R"][late]
    assert np.abs(hold).max() > 1e-3                                   # a torque is really held
    np.testing.assert_allclose(res["tau_f_R"][late], hold, atol=RANGE_FRACTION * np.ptp(hold))
    # and it is the mirror image of the left wheel's when the right one drives (the robot is symmetric);
    # two separate reference integrations (DOP853, rtol 1e-10, breakaway events located separately): they
    # differ by 4e-8 N.m (1e-6 of the range), so 1e-4 of the range
    mirror = reference_on(((0.0, 3.0, 0.0),), t)
    np.testing.assert_allclose(hold, mirror["tau_f_L"][late], atol=1e-4 * np.ptp(hold))


@pytest.mark.parametrize("variant", ("ME3", "CS3"))
def test_the_other_wheels_start_can_break_a_wheel_loose(fmus, params, reference_on, variant):
    # 12 V on the right wheel accelerates it at ~200 rad/s^2; through the mass matrix's coupling
    # (M_c < 0 with these parameters) that pulls the left wheel forward by -M_c der(w_R) ~ 0.27 N.m.
    # With 0.3 of the threshold voltage on the left (its own torque 0.09 N.m, a third of tau_S) the
    # holding torque passes tau_S and the left wheel breaks away (1.7 ms in the reference); with -0.3
    # the two partly cancel and it stays. A stuck test on the wheel's own torque would hold it in both.
    p = params
    dt, stop = 1e-4, 0.02
    t = np.arange(0.0, stop + dt / 2, dt)
    broke = {}
    for fraction in (0.3, -0.3):
        phases = ((0.0, 12.0, fraction * _threshold_voltage(p)),)
        ref = reference_on(phases, t)
        res = _on_grid(_after_events(_fmpy_run(fmus[variant], phases, stop, output_interval=dt)), dt)
        assert fraction_agreeing(t, res["stuck_L"], t, ref["stuck_L"]) >= MIN_FRACTION_OF_POINTS
        scale = max(np.ptp(ref["w_L"]), np.ptp(ref["w_R"]))
        assert np.abs(res["w_L"] - ref["w_L"]).max() <= RANGE_FRACTION * scale
        broke[fraction] = bool(res["stuck_L"][-1] == 0.0 and res["w_L"][-1] > 0.0)
    assert broke == {0.3: True, -0.3: False}


# -- amplifier limit ------------------------------------------------------------------------------
@pytest.mark.parametrize("variant", VARIANTS)
def test_the_amplifier_limits_the_voltage(fmus, params, variant):
    # a ramp from -40 V to +40 V on the right, +-50 V steps on the left: the applied voltage is the
    # command clipped to +-V_max, exactly (min/max of doubles), and never beyond it
    stop = 1.0
    sig = np.array([(0.0, -40.0, 50.0), (0.5, 0.0, 50.0), (0.5, 0.0, -50.0), (1.0, 40.0, -50.0)],
                   dtype=[("time", float), ("V_R", float), ("V_L", float)])
    # ME: fmpy's CVode at its own default 1e-5 -- at 1e-7 or tighter (the FMUs' DefaultExperiment says
    # 1e-9) it stalls (mxstep) where the ramp leaves the limit at 0.35 s: fmpy applies the input only
    # between its steps, so the relation on it jumps there (the FMUs of before the tolerance did the same)
    kw = {"relative_tolerance": 1e-5} if variant.startswith("ME") else {}
    res = _after_events(simulate_fmu(str(fmus[variant]), stop_time=stop, output_interval=OUTPUT_INTERVAL, input=sig,
                                     output=["V_R_applied", "V_L_applied", "i_R", "w_R"], **kw))
    t, vm = res["time"], params["V_max"]
    assert np.abs(res["V_R_applied"]).max() == vm and np.abs(res["V_L_applied"]).max() == vm
    # fmpy's CS loop sets the inputs at t, steps to t + h and records there: the output holds the
    # command of the step's start
    lag = 0.0 if variant.startswith("ME") else OUTPUT_INTERVAL
    v_cmd = np.interp(t - lag, sig["time"][[0, 1, 3]], sig["V_R"][[0, 1, 3]])
    np.testing.assert_allclose(res["V_R_applied"], np.clip(v_cmd, -vm, vm), rtol=0, atol=1e-12)
    assert np.all(res["V_L_applied"][t < 0.5] == vm) and np.all(res["V_L_applied"][t > 0.5 + lag] == -vm)
    # the motors saw 12 V, not 40-50 V: the stall current is V_max/R_a at most, ~17 A
    assert np.abs(res["i_R"]).max() <= vm / params["R_a"] * (1 + 1e-6)


# -- energy ---------------------------------------------------------------------------------------
def test_energy_balance(fmus, params):
    """Electrical energy in = copper losses + gear, viscous and wheel-friction dissipation + the change
    of kinetic and magnetic energy, at every instant of the four phases, on the ME3 FMU (CVode rtol 1e-10).

    The powers are integrated from the outputs by the cumulative trapezoidal rule at 0.2 ms; its error
    is about dt^2/12 |P''| per unit time, largest with the currents' 0.93 ms time constant after each
    jump of the command and at the friction's kinks: measured 2.2e-5 of the input energy at 0.1 ms and
    6.9e-5 at 0.2 ms (near second order, as the rule), so 2e-4 bounds the integration error threefold,
    while a missing term cannot hide in it: the smallest, the body's viscous loss, is 5e-3 of the input
    (25 times the bound) and the kinetic energy peaks at 0.3 of it (at t = 2 s). 0.2 ms rather than 0.1 ms:
    half the output rows of fmpy's run (1.4 of 2.9 CPU-s), the bound and what it must catch unchanged.
    """
    p = params
    dt = 2e-4
    res = _after_events(_fmpy_run(fmus["ME3"], PHASES, STOP, output_interval=dt, relative_tolerance=1e-10))
    M = FrictionRobot(p).M
    t = res["time"]
    i = np.stack([res["i_R"], res["i_L"]])
    w = np.stack([res["w_R"], res["w_L"]])
    V = np.stack([res["V_R_applied"], res["V_L_applied"]])
    tau_f = np.stack([res["tau_f_R"], res["tau_f_L"]])
    p_in = (V * i).sum(0)
    p_copper = p["R_a"] * (i ** 2).sum(0)
    p_gear = (1 - p["eta"]) * p["k"] * p["N"] * (w * i).sum(0)        # eta applied both ways (as MotorDriven)
    p_body = p["f_v"] * res["v"] ** 2 + p["f_omega"] * res["omega"] ** 2
    p_wheels = (tau_f * w).sum(0)                                        # Coulomb, viscous; ~0 while stuck
    e_kin = 0.5 * (M[0, 0] * res["v"] ** 2 + M[1, 1] * res["omega"] ** 2)
    e_mag = 0.5 * p["L_a"] * (i ** 2).sum(0)
    e_in = cumulative_trapezoid(p_in, t, initial=0.0)
    lost = cumulative_trapezoid(p_copper + p_gear + p_body + p_wheels, t, initial=0.0)
    stored = (e_kin - e_kin[0]) + (e_mag - e_mag[0])
    assert e_in[-1] > 20.0                                               # the run does work (J)
    assert np.trapezoid(p_wheels, t) > 0.1 * e_in[-1]                    # friction takes its share
    assert e_kin.max() > 0.2 * e_in[-1]                                  # and the kinetic energy
    residual = e_in - lost - stored
    assert np.abs(residual).max() <= 2e-4 * e_in[-1], np.abs(residual).max() / e_in[-1]


# -- closed loop ----------------------------------------------------------------------------------
@pytest.mark.parametrize("controller, variant, stop", [("backstepping-voltage", "ME3", 3.0),
                                                      ("backstepping-current", "CS3", 5.0)])
def test_closed_loop_run_completes_with_finite_values(fmus, tmp_path, controller, variant, stop):
    """Each run as long as it needs to come within half the start's distance of the set point:
    backstepping-voltage on ME3 from 2.6 s on (0.51 at 2.5 s, 0.42 at 3 s, 0.18 at 5 s; its commanded
    voltage peaks, 4.4 V, before 1 s), so 3 s of its 5 s (its run is most of this file's time);
    backstepping-current on CS3 is at 0.55 at 3 s and keeps its 5 s."""
    out = tmp_path / "out"
    args = ["run", "--controller", controller, "--plant", str(fmus[variant]), "--stop-time", f"{stop:g}",
            "--step", "0.001", "--out", str(out), "--no-plots", "--quiet"]
    assert main(args) == 0
    data = np.genfromtxt(out / "result.csv", delimiter=",", names=True)
    assert data["time"][-1] == pytest.approx(stop)
    for name in data.dtype.names:
        assert np.all(np.isfinite(data[name])), name
    # it regulates: closer to the set point (the origin) than the start (-1, -1)
    assert math.hypot(data["x"][-1], data["y"][-1]) < 0.5 * math.hypot(data["x"][0], data["y"][0])
    assert np.abs(np.r_[data["V_R"], data["V_L"]]).max() <= 12.0 + 1e-12
