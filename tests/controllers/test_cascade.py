"""The cascade and voltage-level laws point by point, against the MotorDriven FMU's own equations and CasADi AD.

No closed-loop runs here: the FMU (Model Exchange) only evaluates its right-hand side at chosen
states, which is the independent reference for the effective model and for the Lyapunov derivatives.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from orchestrate.controllers.dynamic.cascade import (CascadeError, CascadeWarning, effective_dynamic_model,
                                             make_backstepping_current)
from orchestrate.controllers.dynamic.backstepping import BacksteppingController
from orchestrate.controllers.dixon.regulator import DixonRegulator
from orchestrate.controllers.dynamic.dynamics import DynamicModel
from orchestrate.controllers.dixon.gains import DixonGains
from orchestrate.controllers.dynamic.voltage_backstepping import (VOLTAGE_SIGNALS, command_jet,
                                                          make_voltage_backstepping)
from orchestrate.plant.interface import PLANT_KINDS
from ad_oracles import VoltageLawAD  # tests/ad_oracles.py
from orchestrate.studies.motor_analysis import MotorParams
from orchestrate.plant.adapter import open_plant

# A plant that exercises every term: centre of mass ahead of the axle (Coriolis), more friction.
OFF_AXLE = {"d": 0.05, "f_v": 0.5, "f_omega": 0.05}
GAINS = {"k": 1.3, "alpha0": 2.0, "alpha1": 0.4, "phase0": 0.3}
SETPOINT = (0.2, -0.1, 0.3)


@pytest.fixture(scope="module")
def me3(built_fmus):
    return built_fmus["MotorDriven"]["ME3"]


@pytest.fixture(scope="module")
def plant(me3):
    """An initialized MotorDriven ME plant with OFF_AXLE parameters (its derivatives are the reference)."""
    p = open_plant(me3)
    p.initialize(OFF_AXLE)
    yield p
    p.close()


def _states(rng, n, scale=1.0):
    """Random plant states (x, y, theta, v, omega, i_R, i_L), phases and times (``scale < 1``: closer to rest)."""
    for _ in range(n):
        x = scale * np.r_[rng.normal(size=3), 0.5 * rng.normal(size=2), rng.normal(size=2)]
        yield x, float(rng.uniform(-3, 3)), float(rng.uniform(0.0, 5.0) if scale == 1.0 else rng.uniform(0.5, 3.0))


def test_effective_model_is_the_fmu_body(plant, me3):
    """v' = M^-1 (K_t B i - V_m v - F v) of effective_dynamic_model(MotorParams.from_plant) against the FMU's der(v),
    der(omega), and K_e B^T v against its armature equation, at random states (d != 0). Both sides evaluate the same
    formula in double precision: agreement to 1e-12 relative."""
    mp = MotorParams.from_plant(open_plant(me3), OFF_AXLE)
    ctrl = make_voltage_backstepping(GAINS, SETPOINT, open_plant(me3), OFF_AXLE)
    model = effective_dynamic_model(mp)
    assert model.m == pytest.approx(mp.m + 2 * mp.J / mp.r ** 2) and model.m * model.d == pytest.approx(mp.m * mp.d)
    rng = np.random.default_rng(3)
    for x, _, t in _states(rng, 10):
        u = rng.normal(size=2) * 5
        xdot = plant.derivatives(t, x, u)
        acc = ctrl.acceleration(x)
        assert np.allclose(acc, xdot[3:5], rtol=1e-12, atol=1e-12 * np.max(np.abs(xdot[3:5])))
        wheel = np.array([x[3] + mp.L * x[4], x[3] - mp.L * x[4]]) / mp.r
        didt = (u - mp.R_a * x[5:7] - mp.emf_constant * wheel) / mp.L_a
        assert np.allclose(didt, xdot[5:7], rtol=1e-12, atol=1e-9)


def test_command_jet_first_derivative_matches_dixon(me3):
    """command_jet's v_c, v_c' against DixonRegulator.signals / command_derivative (an independent hand derivation),
    delta_min = 0 and > 0: agreement to rounding (measured 2e-15)."""
    rng = np.random.default_rng(5)
    for dmin in (0.0, 1e-2):
        g = DixonGains(**GAINS, delta_min=dmin)
        reg = DixonRegulator(g, SETPOINT)
        for x, phi, t in _states(rng, 10):
            rate = (x[3] * math.cos(x[2]), x[3] * math.sin(x[2]), x[4])
            err = (x[0] - SETPOINT[0], x[1] - SETPOINT[1], x[2])
            j = command_jet(g, t, err, SETPOINT[2], rate, rng.normal(size=3), phi)
            ref = reg.command_derivative(t, x[:3], np.array([phi]), rate)
            sig = reg.signals(t, x[:3], np.array([phi]))
            assert np.allclose([j["vc"], j["omc"]], sig[:2], rtol=1e-13, atol=1e-13)
            assert np.allclose([j["vc_r"], j["omc_r"]], ref, rtol=1e-12, atol=1e-12 * np.max(np.abs(ref)))


@pytest.mark.parametrize("dmin, extra", [(0.0, {}), (1e-2, {"ka": [5.0, 0.7], "ki": [0.3, 0.2], "weight": 1.0})])
def test_reference_rate_matches_casadi_ad(me3, dmin, extra):
    """i_d, i_d' (hand chain rule, second derivatives of (13)-(16), (38)) and the voltage (*) against VoltageLawAD
    (CasADi forward AD of a fresh symbolic law) at 20 random states of the off-axle plant. Same function, two
    derivations: 1e-10 relative (measured 5e-15)."""
    params = GAINS | {"delta_min": dmin} | extra
    ctrl = make_voltage_backstepping(params, SETPOINT, open_plant(me3), OFF_AXLE)
    ad = VoltageLawAD(ctrl.gains, ctrl.motor, SETPOINT, ka=ctrl.ka, ki=ctrl.ki)
    rng = np.random.default_rng(7)
    for x, phi, t in _states(rng, 20):
        law = ctrl.law(t, x, [phi])
        i_d, i_d_dot, volts = ad(t, x, phi)
        for mine, ref in ((law["i_d"], i_d), (law["i_d_dot"], i_d_dot), (law["V"], volts)):
            assert np.max(np.abs(np.array(mine) - ref)) <= 1e-10 * np.max(np.abs(ref))


def _flow_derivative(f, xdot, t, x, phi, rate, eps=1e-6):
    """d/dt f(t, x, phi) along (1, xdot, rate) (the closed loop's vector field), central difference of step eps."""
    return (f(t + eps, x + eps * xdot, phi + eps * rate) - f(t - eps, x - eps * xdot, phi - eps * rate)) / (2 * eps)


@pytest.mark.parametrize("extra", [{}, {"ka": [5.0, 0.7], "ki": [0.3, 0.2], "weight": 10.0}])
def test_lyapunov_derivative_of_the_voltage_law(plant, me3, extra):
    """Step 3 of the derivation on the FMU's vector field: dV3/dt (central difference along the FMU's RHS with the
    law's own voltages) = -2kV - eta^T K_a eta - weight eta_i^T K_i eta_i, at states of the size met in the runs
    (|pose| ~ 0.5, |v| ~ 0.25, |i| ~ 0.5). Difference error eps^2 |V3'''| and rounding 1e-16 |V3|/eps: 1e-6 of
    the largest term (measured 1e-9)."""
    ctrl = make_voltage_backstepping(GAINS | {"delta_min": 1e-2} | extra, SETPOINT, open_plant(me3), OFF_AXLE)
    rng = np.random.default_rng(11)
    for x, phi, t in _states(rng, 8, scale=0.5):
        law = ctrl.law(t, x, [phi])
        xdot = plant.derivatives(t, x, np.array(law["V"]))  # the law's own (unclipped) voltages
        rate = float(ctrl.derivative(t, x, np.array([phi]))[0])
        measured = _flow_derivative(lambda tt, xx, pp: ctrl.law(tt, xx, [pp])["V3"], xdot, t, x, phi, rate)
        eta, ei = np.array(law["eta"]), np.array(law["eta_i"])
        terms = np.array([-2 * ctrl.gains.k * law["V_kin"], -eta @ (ctrl.ka * eta), -ctrl.weight * ei @ (ctrl.ki * ei)])
        assert measured == pytest.approx(terms.sum(), abs=1e-6 * np.max(np.abs(terms)))


def test_torque_step_of_the_cascade_on_the_effective_model(plant, me3):
    """The cascade's outer law uses the effective mass matrix: with the currents at their references (i = i_d),
    dV2/dt along the FMU's vector field is -2kV - eta^T K_a eta (the identity of Remark 5's step; 1e-6 of the
    largest term, measured 1e-9). The law built on M = diag(m, I) misses it by more than 1e-2."""
    good = make_backstepping_current(GAINS | {"delta_min": 1e-2}, SETPOINT, open_plant(me3), OFF_AXLE)
    # negative control: the same law on the body alone (no wheel/rotor inertia), as BacksteppingController would
    # build it for the RigidBody plant
    rigid = make_backstepping_current(GAINS | {"delta_min": 1e-2}, SETPOINT, open_plant(me3), OFF_AXLE)
    mp = rigid.motor
    rigid.torque = BacksteppingController(rigid.gains, DynamicModel(mp.m, mp.I, mp.d, mp.r, mp.L, mp.f_v, mp.f_omega),
                                          SETPOINT, ka=rigid.ka)
    rng = np.random.default_rng(13)
    kt = good.motor.torque_constant
    misses = []
    for x, phi, t in _states(rng, 8, scale=0.5):
        for ctrl in (good, rigid):
            xc = np.array([phi, 0.0, 0.0])
            xi = x.copy()
            xi[5:7] = ctrl.signals(t, x, xc)[2:4]  # i = i_d

            def V2(tt, xx, pp, ctrl=ctrl):
                return ctrl.signals(tt, xx, np.array([pp, 0.0, 0.0]))[8]

            xdot = plant.derivatives(t, xi, np.zeros(2))  # v' does not depend on V; V2 does not depend on i
            xdot[5:7] = 0.0
            rate = float(ctrl.derivative(t, xi, xc)[0])
            dV2 = _flow_derivative(V2, xdot, t, xi, phi, rate)
            row = ctrl.signals(t, xi, xc)
            eta = row[6:8]
            terms = np.array([-2 * ctrl.gains.k * row[15], -eta @ (ctrl.ka * eta)])
            if ctrl is good:
                assert np.allclose(xdot[3:5], ctrl.model.acceleration(xi[3:5], kt * xi[5:7]), rtol=1e-12, atol=1e-12)
                assert dV2 == pytest.approx(terms.sum(), abs=1e-6 * np.max(np.abs(terms)))
            else:
                misses.append(abs(dV2 - terms.sum()) / np.max(np.abs(terms)))
    assert max(misses) > 1e-2


def test_signal_names_follow_the_protocol(me3):
    """Commands first, then the current references; no name collides with a motor_driven plant output."""
    outputs = set(PLANT_KINDS["motor_driven"]["outputs"]) | {"w_R", "w_L"}
    for make in (make_backstepping_current, make_voltage_backstepping):
        ctrl = make(GAINS, SETPOINT, open_plant(me3))
        assert ctrl.measured_roles == ("x", "y", "theta", "v", "omega", "i_R", "i_L")
        assert ctrl.command_names == ("V_R", "V_L")
        assert ctrl.signal_names[:4] == ("V_R", "V_L", "i_R_ref", "i_L_ref")
        assert not outputs & set(ctrl.signal_names)
        assert len(set(ctrl.signal_names)) == len(ctrl.signal_names)
        assert len(ctrl.initial_state()) == ctrl.n_states
        row = ctrl.signals(0.0, np.r_[-1.0, -1.0, math.pi / 2, 0, 0, 0, 0], ctrl.initial_state())
        assert row.shape == (len(ctrl.signal_names),) and np.all(np.isfinite(row))
    assert make_backstepping_current(GAINS, SETPOINT, open_plant(me3)).n_states == 3
    assert VOLTAGE_SIGNALS[4:6] == ("i_R_ref_dot", "i_L_ref_dot")


def test_voltages_are_clipped_at_v_max(me3):
    """A state far from the reference (large velocity and current errors) asks for more than v_max; both laws
    command exactly +-v_max there and record the unclipped demand."""
    x = np.r_[-1.0, -1.0, 0.5, -1.5, 3.0, 20.0, -20.0]
    for make, xc in ((make_backstepping_current, np.array([0.0, 0.0, 0.0])), (make_voltage_backstepping, np.zeros(1))):
        ctrl = make(GAINS | {"v_max": 1.5}, SETPOINT, open_plant(me3))
        row = ctrl.signals(0.0, x, xc)
        unsat = row[list(ctrl.signal_names).index("V_R_unsat"):][:2]
        assert np.min(np.abs(unsat)) > 1.5
        assert np.array_equal(row[:2], np.clip(unsat, -1.5, 1.5))


def test_bad_parameters_raise_one_line_errors(built_fmus):
    me3 = built_fmus["MotorDriven"]["ME3"]
    rigid = open_plant(built_fmus["RigidBody"]["ME3"])
    for make in (make_backstepping_current, make_voltage_backstepping):
        with pytest.raises(CascadeError, match="motor_driven plant"):
            make(GAINS, SETPOINT, rigid)
        with pytest.raises(CascadeError, match="needs the plant"):
            make(GAINS, SETPOINT, None)
        with pytest.raises(CascadeError, match="unknown key"):
            make(GAINS | {"kp": 1.0}, SETPOINT, open_plant(me3))
        with pytest.raises(CascadeError, match="v_max"):
            make(GAINS | {"v_max": -1.0}, SETPOINT, open_plant(me3))
    with pytest.raises(CascadeError, match="less than 10x"):
        make_backstepping_current(GAINS | {"bandwidth": 5.0}, SETPOINT, open_plant(me3))
    with pytest.raises(CascadeError, match="sample time"):
        make_backstepping_current(GAINS | {"sample_time": 5e-3}, SETPOINT, open_plant(me3))  # 300 rad/s x 5 ms > 1
    with pytest.raises(CascadeError, match="emf_feedforward"):
        make_backstepping_current(GAINS | {"emf_feedforward": "yes"}, SETPOINT, open_plant(me3))


def test_sampled_design_mismatch_warns(me3):
    ctrl = make_backstepping_current(GAINS | {"sample_time": 1e-3}, SETPOINT, open_plant(me3))
    x = np.r_[-1.0, -1.0, 0.5, 0, 0, 0, 0]
    ctrl.advance(0.0, 1e-3, x, ctrl.initial_state())  # the designed step: silent
    with pytest.warns(CascadeWarning, match="sample_time"):
        ctrl.advance(0.0, 2e-3, x, ctrl.initial_state())
    for make in (make_backstepping_current, make_voltage_backstepping):
        ctrl = make(GAINS | {"sample_time": 1e-3}, SETPOINT, open_plant(me3))
        with pytest.warns(CascadeWarning, match="continuous"):
            ctrl.derivative(0.0, x, ctrl.initial_state())


def test_a_step_within_rounding_of_the_sample_time_is_the_designed_one(me3):
    """The one-step rule is orchestrate.checks' (WHOLE_STEPS_REL = 1e-9 of the step): a step 1e-12 off
    (a product of decimal steps' rounding) is the designed one, a step 1e-6 off is not."""
    import warnings

    x = np.r_[-1.0, -1.0, 0.5, 0, 0, 0, 0]
    for make in (make_backstepping_current, make_voltage_backstepping):
        ctrl = make(GAINS | {"sample_time": 1e-3}, SETPOINT, open_plant(me3))
        with warnings.catch_warnings():
            warnings.simplefilter("error", CascadeWarning)
            ctrl.advance(0.0, 1e-3 * (1 + 1e-12), x, ctrl.initial_state())
        with pytest.warns(CascadeWarning, match="sample time"):
            ctrl.advance(0.0, 1e-3 * (1 + 1e-6), x, ctrl.initial_state())
