"""Backstepping law pointwise (no closed-loop runs): the model against the plant FMU, v_c' by
CasADi AD against the closed form, the Lyapunov identity V2' = -2kV - eta^T K_a eta, saturation,
the factory and its errors."""

from __future__ import annotations

import math
import warnings

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from fmpy import read_model_description  # noqa: E402

from orchestrate.controllers.dynamic.backstepping import (  # noqa: E402
    BacksteppingController,
    BacksteppingError,
    make_backstepping,
    velocity_error_rate,
)
from orchestrate.controllers.dixon.regulator import MeasurementError  # noqa: E402
from ad_oracles import KinematicCommandAD  # noqa: E402  (tests/ad_oracles.py)
from orchestrate.controllers.dynamic.dynamics import MODEL_PARAMETERS, DynamicModel, ModelError  # noqa: E402
from orchestrate.controllers.dixon.gains import DixonGains, GainWarning  # noqa: E402
from orchestrate.plant.adapter import open_plant  # noqa: E402
from orchestrate.results.plots import draw_torques  # noqa: E402
from orchestrate.results.result import SimulationResult  # noqa: E402

SETPOINT = (0.4, -0.3, 0.5)
GAINS = {
    "pure": DixonGains(k=2.0, alpha0=1.0, alpha1=0.5, delta_min=0.0),
    "floor": DixonGains(k=1.0, alpha0=0.7, alpha1=0.3, delta_min=0.05, phase0=0.4),
}


@pytest.fixture(scope="module")
def rigid(built_fmus):
    return built_fmus["RigidBody"]


@pytest.fixture(scope="module")
def model(rigid):
    return DynamicModel.from_plant(open_plant(rigid["ME3"]))


def _random_states(n, seed):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        t = rng.uniform(0.0, 4.0)
        meas = np.r_[rng.normal(0.0, 1.0, 2), rng.uniform(-3.0, 3.0), rng.normal(0.0, 0.5, 2)]
        yield t, meas, np.array([rng.uniform(-math.pi, math.pi)])


# ---------------------------------------------------------------------------- the model
def test_model_reads_the_fmu_declared_start_values(rigid):
    plant = open_plant(rigid["ME3"])
    declared = {v.name: float(v.start) for v in read_model_description(str(rigid["ME3"])).modelVariables
                if v.name in MODEL_PARAMETERS}
    assert DynamicModel.from_plant(plant).as_dict() == declared
    # scenario start values (FMU names) override; non-parameters (pose) are ignored
    over = DynamicModel.from_plant(plant, {"m": 10.8, "d": 0.05, "x": 3.0})
    assert over.m == 10.8 and over.d == 0.05 and over.I == declared["I"]


class _FakePlant:
    """A plant whose interface renames the mass parameter (an interface file's [parameters])."""

    class interface:  # noqa: N801
        parameters = {"m": "chassis.mass"}

    values = {"chassis.mass": 5.0, "I": 0.1, "d": 0.0, "r": 0.05, "L": 0.2, "f_v": 0.0, "f_omega": 0.0}

    def start_value(self, name):
        if name not in self.values:
            raise KeyError(f"no variable '{name}'")
        return self.values[name]


def test_model_follows_interface_renames_and_names_a_missing_parameter():
    assert DynamicModel.from_plant(_FakePlant()).m == 5.0
    broken = _FakePlant()
    broken.values = {k: v for k, v in _FakePlant.values.items() if k != "L"}
    with pytest.raises(ModelError, match="'L'"):
        DynamicModel.from_plant(broken)
    with pytest.raises(ModelError, match="m must be > 0"):
        DynamicModel(m=0.0, I=1, d=0, r=1, L=1, f_v=0, f_omega=0)
    with pytest.raises(ModelError, match="unknown model parameter"):
        DynamicModel.from_plant(_FakePlant()).with_overrides(mass=3.0)


def test_model_matches_the_plant_fmu_derivatives(rigid):
    """M^-1 (B tau - V_m v - F) against der(v), der(omega) of the FMU itself, with d != 0 so that
    the Coriolis terms count. Both are the same formula in double precision: 1e-12 relative."""
    plant = open_plant(rigid["ME3"])
    sv = {"d": 0.05, "f_v": 0.3, "f_omega": 0.02, "m": 7.5}
    plant.initialize(sv)
    try:
        model = DynamicModel.from_plant(plant, sv)
        iv, io = plant.state_names.index("v"), plant.state_names.index("omega")
        rng = np.random.default_rng(3)
        for _ in range(20):
            x = rng.normal(0.0, 1.0, plant.nx)
            tau = rng.normal(0.0, 2.0, 2)
            fmu = plant.derivatives(0.0, x, tau)[[iv, io]]
            ours = model.acceleration(x[[iv, io]], tau)
            assert np.allclose(ours, fmu, rtol=1e-12, atol=1e-12 * np.max(np.abs(fmu)))
            # B^-1 inverts B
            assert np.allclose(model.torques(model.generalized_force(tau)), tau, rtol=1e-13, atol=1e-14)
            assert np.allclose(model.coriolis_matrix(x[[iv, io]]) @ x[[iv, io]], model.coriolis(x[[iv, io]]))
    finally:
        plant.close()


# ---------------------------------------------------------------------------- v_c' by AD
@pytest.mark.parametrize("name", GAINS)
def test_command_rate_closed_form_matches_casadi_ad(model, name):
    """The closed form used in the loop (DixonRegulator.command_derivative along S(q) v and (15))
    against forward-mode AD of an independent CasADi transcription of (13)-(16), (38).
    Same arithmetic up to reassociation: 1e-12 relative to the largest entry."""
    g = GAINS[name]
    ctrl = BacksteppingController(g, model, SETPOINT)
    ad = KinematicCommandAD(g, SETPOINT)
    row = np.empty(len(ctrl.signal_names))
    for t, meas, xc in _random_states(300, seed=11):
        vc, vcd = ad(t, meas, float(xc[0]))
        ctrl.signals(t, meas, xc, row)
        assert np.allclose(row[12:14], vc, rtol=0, atol=1e-12 * np.max(np.abs(vc)))
        assert np.allclose(row[14:16], vcd, rtol=0, atol=1e-12 * np.max(np.abs(vcd)))


# ---------------------------------------------------------------------------- the law
@pytest.mark.parametrize("name", GAINS)
def test_lyapunov_identity_along_the_closed_loop_vector_field(model, name):
    """dV2/dt along (1), the model's v' under the commanded tau, and (15) is -2kV - eta^T K_a eta
    (step 6 of the derivation), here with d != 0 (Coriolis) and a K_a that is not k M.
    dV2/dt by a 4th-order central difference of the recorded V2 along the vector field with
    eps = 1e-4 / (1 + |phi'|): truncation ~eps^4 |V2^(5)| and rounding ~1e-16 V2/eps, both
    below the 1e-6 tolerance (worst case seen: 1.5e-7, at |V2'| = 2e6)."""
    g = GAINS[name]
    mdl = model.with_overrides(d=0.04, f_v=0.2)
    with pytest.warns(GainWarning):  # lambda = min(3/9, 0.4/0.26) = 1/3: fine pointwise
        ctrl = BacksteppingController(g, mdl, SETPOINT, ka=[3.0, 0.4])
    row = np.empty(len(ctrl.signal_names))
    for t, meas, xc in _random_states(100, seed=5):
        ctrl.signals(t, meas, xc, row)
        tau, eta, V = row[:2].copy(), row[2:4].copy(), row[11]
        th, v, om = meas[2], meas[3], meas[4]
        sdot = np.r_[v * math.cos(th), v * math.sin(th), om, mdl.acceleration(meas[3:5], tau)]
        phidot = ctrl.derivative(t, meas, xc)
        eps = 1e-4 / (1.0 + abs(phidot[0]))

        def v2(s):
            return ctrl.signals(t + s * eps, meas + s * eps * sdot, xc + s * eps * phidot)[4]
        fd = (-v2(2) + 8 * v2(1) - 8 * v2(-1) + v2(-2)) / (12 * eps)
        theory = -2 * g.k * V - eta @ (ctrl.ka * eta)
        assert fd == pytest.approx(theory, rel=1e-6, abs=1e-9 * row[4])


def test_default_ka_is_k_times_m_and_the_rate(model):
    ctrl = BacksteppingController(GAINS["pure"], model)
    assert np.allclose(ctrl.ka, [2.0 * model.m, 2.0 * model.I])
    assert ctrl.rate == 2.0
    assert velocity_error_rate(model, [18.0, 9.0]) == pytest.approx(2.0)  # min(18/9, 9/0.26)


def test_rate_below_one_and_a_half_alpha1_warns(model):
    with pytest.warns(GainWarning, match="1.5"):
        BacksteppingController(GAINS["pure"], model, ka=[1.0, 1.0])  # lambda = 1/9 < 0.75
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        BacksteppingController(GAINS["pure"], model)


def test_saturation_scales_the_torque_vector(model):
    free = BacksteppingController(GAINS["pure"], model, SETPOINT)
    sat = BacksteppingController(GAINS["pure"], model, SETPOINT, tau_max=0.5)
    n_sat = 0
    for t, meas, xc in _random_states(100, seed=2):
        a, b = free.signals(t, meas, xc), sat.signals(t, meas, xc)
        peak = np.max(np.abs(a[:2]))
        if peak > 0.5:
            n_sat += 1
            assert np.max(np.abs(b[:2])) == pytest.approx(0.5, rel=1e-14)
            assert b[16] == pytest.approx(0.5 / peak, rel=1e-14)
            assert np.allclose(b[:2], a[:2] * b[16], rtol=1e-14)  # same direction of B tau
        else:
            assert np.array_equal(a[:2], b[:2]) and b[16] == 1.0
        assert np.array_equal(a[2:16], b[2:16])
    assert n_sat > 10


def test_non_finite_velocity_is_refused(model):
    ctrl = BacksteppingController(GAINS["pure"], model)
    with pytest.raises(MeasurementError, match="velocity"):
        ctrl.signals(0.0, np.array([1.0, 0.0, 0.0, np.nan, 0.0]), np.zeros(1))


# ---------------------------------------------------------------------------- factory
def test_factory_reads_gains_ka_tau_max_and_model_overrides(rigid):
    plant = open_plant(rigid["ME3"])
    m0 = plant.start_value("m")
    c = make_backstepping({"k": 1.5, "alpha1": 0.5, "ka": [14.0, 2.0], "tau_max": 3.0}, (1.0, 2.0, 0.0), plant)
    assert (c.gains.k, c.gains.alpha1, c.tau_max, c.setpoint) == (1.5, 0.5, 3.0, (1.0, 2.0, 0.0))
    assert c.ka.tolist() == [14.0, 2.0] and c.model.m == m0
    # scenario start values make the plant heavier; the controller table can restore the nominal value
    heavy = make_backstepping({}, (0, 0, 0), plant, start_values={"m": 1.2 * m0})
    assert heavy.model.m == pytest.approx(1.2 * m0)
    mism = make_backstepping({"m": m0, "model": {"I": 0.3}}, (0, 0, 0), plant, start_values={"m": 1.2 * m0})
    assert (mism.model.m, mism.model.I) == (m0, 0.3)


@pytest.mark.parametrize("params, match", [
    ({"kk": 1.0}, "unknown key 'kk'"),
    ({"ka": [1.0, -1.0]}, "ka must be"),
    ({"ka": "big"}, "ka must be"),
    ({"tau_max": 0.0}, "tau_max must be"),
    ({"m": -1.0}, "m must be > 0"),
    ({"model": 3}, "'model' must be a table"),
])
def test_factory_errors_are_one_line_value_errors(rigid, params, match):
    with pytest.raises(ValueError, match=match) as info:
        make_backstepping(params, (0, 0, 0), open_plant(rigid["ME3"]))
    assert "\n" not in str(info.value)


def test_factory_refuses_a_plant_without_torque_inputs(built_fmus):
    with pytest.raises(BacksteppingError, match="rigid_body plant, got a kinematic"):
        make_backstepping({}, (0, 0, 0), open_plant(built_fmus["Kinematic"]["ME3"]))
    with pytest.raises(BacksteppingError, match="needs the plant"):
        make_backstepping({}, (0, 0, 0), None)


def test_draw_torques_plots_the_recorded_columns(model):
    ctrl = BacksteppingController(GAINS["floor"], model)
    names = ("time", "x", "y", "theta", "v", "omega") + ctrl.signal_names
    data = np.random.default_rng(0).normal(size=(20, len(names)))
    data[:, 0] = np.arange(20)
    res = SimulationResult(names, data)
    fig, ax = plt.subplots()
    draw_torques(ax, res)
    lines = {ln.get_label(): ln for a in fig.axes for ln in a.get_lines()}
    assert np.array_equal(lines["τ_R [N·m]"].get_ydata(), res["tau_R"])
    assert np.array_equal(lines["τ_L [N·m]"].get_ydata(), res["tau_L"])
    assert any(label.startswith("η1") for label in lines)
    plt.close(fig)
