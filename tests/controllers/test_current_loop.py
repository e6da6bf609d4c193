"""PI current loop (orchestrate.controllers.dynamic.current_loop): the design meets what it states, the PI
block integrates its law exactly, anti-windup works, and the loop closed on the MotorDriven FMU
behaves as designed.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from orchestrate.controllers.dynamic.current_loop import (RATED_VOLTAGE, CurrentLoopBlock, CurrentLoopDesignError, CurrentPI,
                                                  design_current_pi, loop_margins, rise_time, torque_to_current)
from orchestrate.cosim.master import simulate
from orchestrate.studies.motor_analysis import MotorParams, mode_transfer_functions, motor_interface
from orchestrate.plant.adapter import open_plant

BANDWIDTH, PHASE_MARGIN, OUTER = 300.0, 60.0, 1.0


@pytest.fixture(scope="module")
def fmus(built_fmus):
    return built_fmus["MotorDriven"]


@pytest.fixture(scope="module")
def params(fmus):
    return MotorParams.from_plant(open_plant(fmus["ME3"], motor_interface()))


def _closed_loop_from_scratch(params, kp, ki, mode, h=None):
    """The loop rebuilt independently: transfer functions, python-control's c2d/feedback/bandwidth."""
    G = mode_transfer_functions(params)[mode]["V->i"]
    if h is None:
        C = control.tf([kp, ki], [1, 0])
    else:
        G = control.c2d(G, h, "zoh")
        C = control.tf([kp, ki * h - kp], [1, -1], h)
    return C * G, control.feedback(C * G, 1)


# -- the design states what it meets ------------------------------------------------------------
def test_continuous_design_meets_its_bandwidth_and_margin(params):
    d = design_current_pi(params, BANDWIDTH, PHASE_MARGIN, outer_bandwidth=OUTER)
    L, T = _closed_loop_from_scratch(params, d.kp, d.ki, "common")
    # control.bandwidth bisects to ~1e-12; the design's root find to 1e-12 relative
    assert control.bandwidth(T) == pytest.approx(BANDWIDTH, rel=1e-8)
    assert d.bandwidth == pytest.approx(BANDWIDTH, rel=1e-8)
    gm, pm, _, _, wgc, _ = control.stability_margins(L)
    assert pm == pytest.approx(d.phase_margin, rel=1e-8) and pm >= PHASE_MARGIN
    assert wgc == pytest.approx(d.crossover, rel=1e-8)
    assert math.isinf(gm) and math.isinf(d.gain_margin)
    assert d.bandwidth >= 10 * OUTER
    # the other mode, with the same PI, is within 1 % of the design and as well damped
    dm = d.modes["differential"]
    assert dm["bandwidth"] == pytest.approx(BANDWIDTH, rel=1e-2) and dm["phase_margin"] >= PHASE_MARGIN
    # the zero sits on the electrical pole of the plant it was designed on
    assert d.ki / d.kp == pytest.approx(-np.real(mode_transfer_functions(params)["common"]["V->i"].poles()).min(), rel=1e-12)
    # no overshoot of the current (PM ~ 90 deg, first order near crossover)
    assert d.step_info()["Overshoot"] <= 1e-9


@pytest.mark.parametrize("h", [1e-3, 1e-4])
def test_sampled_design_meets_its_bandwidth_and_margin(params, h):
    d = design_current_pi(params, BANDWIDTH, PHASE_MARGIN, sample_time=h)
    L, T = _closed_loop_from_scratch(params, d.kp, d.ki, "common", h)
    # the transfer-function route loses ~1e-7 of the DC gain at z = 1 (polynomial rounding),
    # which moves the -3 dB point by ~1e-6 relative at h = 1e-4
    w = np.geomspace(10, 3000, 4000)
    mag = np.abs(T(np.exp(1j * w * h)))
    bw_tf = w[np.flatnonzero(mag < 10 ** (-3 / 20))[0]]
    assert bw_tf == pytest.approx(BANDWIDTH, rel=5e-3)                 # grid spacing 0.15 %
    assert d.bandwidth == pytest.approx(BANDWIDTH, rel=1e-8)
    assert d.phase_margin >= PHASE_MARGIN
    if h == 1e-3:   # well-conditioned enough for control.stability_margins' own phase margin
        _, pm, _, _, _, _ = control.stability_margins(L)
        assert pm == pytest.approx(d.phase_margin, rel=1e-6)
    # gain margin at the Nyquist frequency: L(-1) is real and negative
    at_nyquist = complex(np.squeeze(L(-1.0)))
    assert at_nyquist.real < 0 and d.gain_margin == pytest.approx(1 / abs(at_nyquist), rel=1e-6)
    assert np.all(np.abs(T.poles()) < 1)


def _bandwidth_of_discrete_tf(T: control.TransferFunction, h: float) -> float:
    """-3 dB frequency [rad/s] of a discrete closed loop evaluated at z = exp(j w h): grid then Brent."""
    level = abs(complex(np.squeeze(T(1.0)))) * 10 ** (-3 / 20)
    mag = lambda w: abs(complex(np.squeeze(T(np.exp(1j * w * h))))) - level  # noqa: E731
    w = np.geomspace(1.0, math.pi / h, 3000)
    i = next((k for k in range(w.size) if mag(w[k]) < 0), None)
    if i is None:                      # no -3 dB point below the Nyquist frequency
        return math.inf
    return brentq(mag, w[i - 1], w[i], xtol=1e-12, rtol=1e-13)


def test_sampled_zero_cancels_the_zoh_discretised_electrical_pole(params):
    """Pins the sampled design's zero placement (issue 17).

    Theory: the sampled PI ``C(z) = Kp + Ki h/(z - 1) = Kp (z - z0)/(z - 1)`` has its zero at
    ``z0 = 1 - h Ki/Kp``. The design cancels the plant's electrical pole, which after a ZOH
    discretisation sits at ``exp(-p_e h)``; so ``Ki/Kp = (1 - exp(-p_e h))/h``, not the
    continuous ``p_e`` (at h = 1 ms, ``p_e h ~ 1.06``: 653 vs 1060 rad/s). The reference here
    is independent of the design code: the common-mode V -> i transfer function from
    ``mode_transfer_functions`` discretised by python-control's ``c2d(..., "zoh")``, its fast
    pole taken from the roots, Kp re-solved for the 300 rad/s bandwidth on the transfer-function
    loop, and the phase margin from ``control.stability_margins`` (well conditioned at 1 ms,
    see test_sampled_design_meets_its_bandwidth_and_margin). With the continuous zero the
    design gives Kp = 0.159 and 79.5 deg instead of 0.292 and 85.5 deg (issue 17), so each
    assertion below separates the two placements by far more than its tolerance.
    """
    h = 1e-3
    d = design_current_pi(params, BANDWIDTH, PHASE_MARGIN, sample_time=h)
    Gd = control.c2d(mode_transfer_functions(params)["common"]["V->i"], h, "zoh")
    z_e = float(np.real(Gd.poles()[np.argmin(np.abs(Gd.poles()))]))     # fast (electrical) pole, |z| smallest
    # the continuous electrical pole maps to exp(p h) under the ZOH (a check of the reference itself)
    p_e = -float(np.real(mode_transfer_functions(params)["common"]["V->i"].poles()).min())
    assert z_e == pytest.approx(math.exp(-p_e * h), rel=1e-9)
    # the design's zero is on the discrete pole: 1 - h Ki/Kp = z_e  (roots of c2d to ~1e-12)
    assert 1.0 - h * d.ki / d.kp == pytest.approx(z_e, rel=1e-9)
    assert d.ki / d.kp == pytest.approx((1.0 - z_e) / h, rel=1e-9)
    assert not d.ki / d.kp == pytest.approx(p_e, rel=0.1)                   # and not the continuous zero

    # Kp for the 300 rad/s bandwidth with that zero, solved here on the transfer-function loop
    ratio = (1.0 - z_e) / h

    def bw_error(kp: float) -> float:
        C = control.tf([kp, ratio * kp * h - kp], [1, -1], h)
        return _bandwidth_of_discrete_tf(control.feedback(C * Gd, 1), h) / BANDWIDTH - 1.0

    kp = brentq(bw_error, 0.1, 0.5, xtol=1e-12)
    # the TF route's polynomial rounding moves the -3 dB point by ~1e-7 relative at 1 ms
    assert d.kp == pytest.approx(kp, rel=1e-5)
    L = control.tf([kp, ratio * kp * h - kp], [1, -1], h) * Gd
    _, pm, _, _, _, _ = control.stability_margins(L)
    assert d.phase_margin == pytest.approx(pm, abs=1e-4)
    # the figures quoted in issue 17 (3 significant digits), a cross-check of the above
    assert (round(kp, 3), round(pm, 1)) == (0.292, 85.5)


def test_emf_feedforward_design_is_first_order(params):
    d = design_current_pi(params, BANDWIDTH, PHASE_MARGIN, emf_feedforward=True)
    # G = 1/(L_a s + R_a) with the zero on R_a/L_a: L = Kp/(L_a s), T = 1/(1 + s L_a/Kp)
    assert d.ki / d.kp == pytest.approx(params.R_a / params.L_a, rel=1e-12)
    assert d.phase_margin == pytest.approx(90.0, abs=1e-9)
    # -3 dB (python-control's 10^(-3/20)) of a first-order lag: w = a sqrt(10^0.3 - 1)
    a = d.kp / params.L_a
    assert d.bandwidth == pytest.approx(a * math.sqrt(10 ** 0.3 - 1), rel=1e-9)
    assert d.rise_time == pytest.approx(math.log(9) / a, rel=1e-4)


def test_margins_agree_with_python_control_where_well_conditioned():
    L = control.tf([0.5], [1.0, 2.0, 1.0, 0.0])      # K/(s (s+1)^2): GM = 2/K = 4 at w = 1 rad/s
    gm, pm, _, wpc, wgc, _ = control.stability_margins(L)
    m = loop_margins(L)
    assert m["gain_margin"] == pytest.approx(gm, rel=1e-9) and m["phase_crossover"] == pytest.approx(wpc, rel=1e-9)
    assert m["phase_margin"] == pytest.approx(pm, rel=1e-9) and m["crossover"] == pytest.approx(wgc, rel=1e-9)


def test_infeasible_requests_raise(params):
    with pytest.raises(CurrentLoopDesignError, match="less than 10x"):
        design_current_pi(params, 5.0, PHASE_MARGIN, outer_bandwidth=1.0)
    with pytest.raises(CurrentLoopDesignError, match="below the required 95"):
        design_current_pi(params, BANDWIDTH, 95.0)          # the design gives ~93 deg
    with pytest.raises(CurrentLoopDesignError, match="must be < 1"):
        design_current_pi(params, 1200.0, PHASE_MARGIN, sample_time=1e-3)
    with pytest.raises(CurrentLoopDesignError, match="mode must be"):
        design_current_pi(params, BANDWIDTH, PHASE_MARGIN, mode="both")


def test_torque_to_current(params):
    assert torque_to_current(0.70472, params) == pytest.approx(0.70472 / (params.eta * params.N * params.k), rel=1e-15)


# -- the PI block -------------------------------------------------------------------------------
def test_sampled_pi_is_the_discrete_controller_of_the_design(params):
    # unsaturated: update() must be exactly C(z) = Kp + Ki h/(z - 1) acting on the error sequence
    h = 1e-3
    d = design_current_pi(params, BANDWIDTH, PHASE_MARGIN, sample_time=h)
    pi = d.current_pi(channels=1)
    e = np.random.default_rng(3).uniform(-2, 2, 50)
    v = np.array([pi.update(ek, 0.0, h)[0] for ek in e])
    ref = control.forced_response(control.tf([d.kp, d.ki * h - d.kp], [1, -1], h), np.arange(50) * h, e).outputs
    np.testing.assert_allclose(v, ref, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("anti_windup", ["back-calculation", "clamping", "none"])
def test_advance_is_the_exact_solution_of_the_continuous_law(anti_windup):
    # held error: the exact piecewise solution vs an adaptive integration of derivative() that
    # stops at every switching of the saturation (events), to 1e-9 V
    pi = CurrentPI(0.21, 222.0, anti_windup=anti_windup, channels=1)
    rng = np.random.default_rng(7)
    cases = [(e, x, ff) for e, x, ff in zip(rng.uniform(-30, 30, 25), rng.uniform(-25, 25, 25), rng.uniform(-4, 4, 25))]
    cases += [(10.0, 11.0, 0.0), (-10.0, 14.0, 0.0), (10.0, -30.0, 0.0), (0.0, 20.0, 0.0)]
    for e, x0, ff in cases:
        h = 5e-3
        u_lim = lambda t, x: pi.unsaturated(e, x, ff)[0] - RATED_VOLTAGE  # noqa: E731
        l_lim = lambda t, x: pi.unsaturated(e, x, ff)[0] + RATED_VOLTAGE  # noqa: E731
        t, x = 0.0, np.array([x0])
        while t < h:
            sol = solve_ivp(lambda tt, xx: pi.derivative(e, xx, ff), (t, h), x, rtol=1e-12, atol=1e-12,
                            events=[u_lim, l_lim], method="DOP853")
            t, x = sol.t[-1], sol.y[:, -1]
            if sol.status == 1:  # stopped at a switching: step past it
                t_next = min(h, t + 1e-12)
                x = x + (t_next - t) * pi.derivative(e, x, ff)
                t = t_next
        got = pi.advance(e, np.array([x0]), h, ff)[0]
        assert got == pytest.approx(x[0], abs=1e-9), (anti_windup, e, x0, ff)


def test_command_never_exceeds_the_rated_voltage():
    pi = CurrentPI(0.21, 222.0)
    e = np.linspace(-1e3, 1e3, 101)
    assert np.abs(pi.command(e, np.full_like(e, 50.0))).max() == RATED_VOLTAGE
    with pytest.raises(CurrentLoopDesignError, match="anti_windup"):
        CurrentPI(0.2, 200.0, anti_windup="bogus")


# -- closed on the FMU --------------------------------------------------------------------------
def _mode_closed_loops(params, d, h):
    return [_closed_loop_from_scratch(params, d.kp, d.ki, m, h)[1] for m in ("common", "differential")]


def test_sampled_loop_on_the_me_fmu_equals_the_discrete_model(fmus, params):
    # d = 0 and no saturation: the FMU closed loop is linear and sampled exactly like c2d(zoh);
    # the master's CVode at rtol 1e-10 (restarted at every new voltage) adds ~1e-9.
    h, step = 1e-4, 2.0
    d = design_current_pi(params, BANDWIDTH, PHASE_MARGIN, sample_time=h)
    res = simulate(open_plant(fmus["ME3"], motor_interface()), CurrentLoopBlock(d.current_pi(), (step, 0.0)),
                   stop_time=0.05, step=h, relative_tolerance=1e-10)
    Tc, Td = _mode_closed_loops(params, d, h)
    t = res["time"]
    yc, yd = (control.step_response(T, t).outputs for T in (Tc, Td))
    np.testing.assert_allclose(res["i_R"], step * (yc + yd) / 2, atol=1e-5 * step)
    np.testing.assert_allclose(res["i_L"], step * (yc - yd) / 2, atol=1e-5 * step)
    assert np.abs(res["V_R"]).max() < RATED_VOLTAGE        # really unsaturated


@pytest.mark.parametrize("variant, h, sampled_design", [("CS3", 1e-3, True), ("ME3", 1e-4, False)])
def test_current_step_on_the_fmu_has_the_designed_rise_time(fmus, params, variant, h, sampled_design):
    # CS3: the Co-Simulation FMU (its error-controlled integrator inside) stepped at 1 ms with the 1 ms design;
    # ME3 at 0.1 ms with the continuous design. Equal references: the common mode.
    d = design_current_pi(params, BANDWIDTH, PHASE_MARGIN, sample_time=h if sampled_design else None)
    step = 3.0
    res = simulate(open_plant(fmus[variant], motor_interface()), CurrentLoopBlock(d.current_pi(), (step, step)),
                   stop_time=0.06, step=h)
    measured = rise_time(res["time"], res["i_R"], step)
    assert measured == pytest.approx(d.rise_time, rel=0.2)
    assert np.abs(res["i_R"] - res["i_L"]).max() <= 1e-9


def test_continuous_mode_on_the_fmu_equals_the_continuous_model(fmus, params):
    # master's continuous mode: PI state integrated with the plant (derivative()), DOP853 1e-10
    d = design_current_pi(params, BANDWIDTH, PHASE_MARGIN)
    res = simulate(open_plant(fmus["ME3"], motor_interface()), CurrentLoopBlock(d.current_pi(), (2.0, 0.0)),
                   stop_time=0.05, step=1e-4, mode="continuous")
    Tc, Td = _mode_closed_loops(params, d, None)
    t = res["time"]
    yc, yd = (control.step_response(T, t).outputs for T in (Tc, Td))
    np.testing.assert_allclose(res["i_R"], yc + yd, atol=1e-7)
    np.testing.assert_allclose(res["i_L"], yc - yd, atol=1e-7)


def test_emf_feedforward_on_the_fmu_gives_the_first_order_loop(fmus, params):
    # with V += k N w the back EMF cancels exactly in continuous time: each wheel's current is
    # the first-order T of the design, whatever the other wheel does
    d = design_current_pi(params, BANDWIDTH, PHASE_MARGIN, emf_feedforward=True)
    blk = CurrentLoopBlock(d.current_pi(), (2.0, -1.0), emf_constant=params.emf_constant)
    res = simulate(open_plant(fmus["ME3"], motor_interface()), blk, stop_time=0.05, step=1e-4, mode="continuous")
    y = control.step_response(d.closed_loop, res["time"]).outputs
    np.testing.assert_allclose(res["i_R"], 2.0 * y, atol=1e-7)
    np.testing.assert_allclose(res["i_L"], -1.0 * y, atol=1e-7)


def test_anti_windup_on_a_saturating_step(fmus, params):
    # 10 A on both wheels: the robot accelerates until the back EMF needs more than 12 V and the
    # loop saturates; at 0.15 s the reference drops to -2 A (braking). Without anti-windup the
    # integrator has wound up far beyond 12 V and holds the voltage at +12 V long after.
    h, t_switch, hi, lo = 1e-4, 0.15, 10.0, -2.0
    d = design_current_pi(params, BANDWIDTH, PHASE_MARGIN, sample_time=h)
    ref = lambda t: (hi, hi) if t < t_switch else (lo, lo)  # noqa: E731
    band = 0.02 * (hi - lo)
    recovery, iae = {}, {}
    for aw in ("back-calculation", "clamping", "none"):
        res = simulate(open_plant(fmus["ME3"], motor_interface()), CurrentLoopBlock(d.current_pi(anti_windup=aw), ref),
                       stop_time=0.4, step=h)
        t, i, V = res["time"], res["i_R"], res["V_R"]
        assert np.abs(np.r_[V, res["V_L"]]).max() <= RATED_VOLTAGE          # never beyond the rating
        assert np.any(V[t < t_switch] == RATED_VOLTAGE)                       # and it did saturate
        after = t >= t_switch
        e = i - res["i_R_ref"]
        outside = np.flatnonzero(after & (np.abs(e) > band))
        recovery[aw] = t[outside[-1]] - t_switch if outside.size else 0.0
        iae[aw] = np.trapezoid(np.abs(e[after]), t[after])
        if aw != "none":
            # no windup overshoot: the current never goes past the new reference by more than the band
            assert i[after].min() >= lo - band
    # with anti-windup: back in the 2 % band within a few rise times (~8 ms each)
    for aw in ("back-calculation", "clamping"):
        assert recovery[aw] <= 4 * d.rise_time, (aw, recovery[aw])
        assert iae["none"] >= 5 * iae[aw]
    assert recovery["none"] >= 10 * d.rise_time


@pytest.mark.parametrize("bandwidth", [BANDWIDTH, 500.0])
def test_the_cascade_applies_the_gains_that_meet_its_bandwidth(fmus, params, bandwidth):
    """The cascade's own outputs at a state near the current reference: ``u = Kp e + x`` (``x = 0``, no
    feed-forward: the unsaturated command, signals ``V_R_unsat``/``V_L_unsat``, for the error
    ``eta_i = i_d - i``) and its integrators' rate ``Ki e`` give the
    gains it applies; the loop rebuilt from scratch with them (python-control's feedback and bandwidth) has
    the bandwidth the cascade was asked for, to 1e-8 (the design's root find is 1e-12; control.bandwidth
    bisects to ~1e-12). The design function's tests check the design; this one, that the cascade uses it."""
    from orchestrate.controllers.dynamic.cascade import make_backstepping_current

    ctrl = make_backstepping_current({"k": 1.3, "alpha0": 2.0, "alpha1": 0.4, "bandwidth": bandwidth},
                                     (0.2, -0.1, 0.3), open_plant(fmus["ME3"]), None)
    t, xc = 0.7, np.array([0.3, 0.0, 0.0])
    x = np.array([0.1, -0.2, 0.4, 0.05, -0.1, 0.0, 0.0])
    x[5:7] = ctrl.signals(t, x, xc)[2:4] + np.array([0.01, -0.02])    # i = i_d + delta: e = -delta
    row = ctrl.signals(t, x, xc)
    names = list(ctrl.signal_names)
    e = row[[names.index("eta_i_R"), names.index("eta_i_L")]]
    u = row[[names.index("V_R_unsat"), names.index("V_L_unsat")]]
    assert e == pytest.approx([-0.01, 0.02], rel=1e-9) and np.all(np.abs(u) < ctrl.v_max)
    kp, ki = u / e, ctrl.derivative(t, x, xc)[1:3] / e
    assert kp[0] == pytest.approx(kp[1], rel=1e-12) and ki[0] == pytest.approx(ki[1], rel=1e-12)
    _, T = _closed_loop_from_scratch(params, float(kp[0]), float(ki[0]), "common")
    assert control.bandwidth(T) == pytest.approx(bandwidth, rel=1e-8)
