"""One implementation of the paper's law: the kernels of transform.py, law.py and radius.py are the run path.

Every kernel is replaced in place (its ``__code__``, which is what editing its source does) by a
slightly wrong version, and each block that should use it must then compute something else:
``DixonRegulator`` (signals, advance, derivative, command_derivative), the backstepping and
voltage-level laws, a sampled co-simulation, and the array functions. A block that kept a hand
copy of an equation would not notice the edit and fail here. The other tests pin what the kernels
compute: they take floats or arrays with the same bits, the one scaling of (14)-(16) is the paper's
equations in exact arithmetic, and the C kernel (another copy of the same arithmetic) equals the Python block bit for bit.
"""

from __future__ import annotations

import inspect
import math
import types
import warnings
from fractions import Fraction

import numpy as np
import pytest

from orchestrate.controllers.dixon import radius, regulator, transform
from orchestrate.controllers.dixon.gains import DixonGains
from orchestrate.controllers.dixon.regulator import DixonRegulator
from orchestrate.controllers.dynamic.backstepping import BacksteppingController
from orchestrate.controllers.dynamic.dynamics import DynamicModel
from orchestrate.controllers.dynamic.voltage_backstepping import command_jet

# delta_min large enough that rho' (radius_rate_terms) is far from 0 at t = 2 s
GAINS = DixonGains(k=1.0, alpha0=3.0, alpha1=0.4, delta_min=0.5, phase0=0.3)
SETPOINT = (0.4, -0.3, 0.2)
T, POSE, PHI = 2.0, np.array([-1.1, 0.7, 1.3]), np.array([0.9])
RATE, ACCEL = np.array([0.3, -0.2, 0.4]), np.array([0.1, 0.5, -0.3])
MODEL = DynamicModel(m=10.0, I=0.5, d=0.05, r=0.1, L=0.2, f_v=0.1, f_omega=0.05)


def _reg() -> DixonRegulator:
    return DixonRegulator(GAINS, SETPOINT)


#: What each consumer computes; all of it must change when a kernel it uses is edited.
CONSUMERS = {
    "signals": lambda: _reg().signals(T, POSE, PHI),
    "advance": lambda: _reg().advance(T, 0.05, POSE, PHI),
    "derivative": lambda: _reg().derivative(T, POSE, PHI),
    "command_derivative": lambda: _reg().command_derivative(T, POSE, PHI, RATE),
    "backstepping": lambda: BacksteppingController(GAINS, MODEL, SETPOINT).signals(
        T, np.r_[POSE, 0.2, -0.1], PHI),
    "command_jet": lambda: np.array(list(command_jet(GAINS, T, POSE - [*SETPOINT[:2], 0.0], SETPOINT[2], RATE,
                                                     ACCEL, float(PHI[0])).values())),
    "to_zw": lambda: np.array(transform.to_zw(transform.pose_error(POSE, SETPOINT), POSE[2])),
    "from_zw": lambda: transform.from_zw(0.3, -0.4, 0.7, 1.1),
    "input_map": lambda: np.array(transform.input_map(0.5, 0.2, POSE - SETPOINT, POSE[2])),
    "inverse_input_map": lambda: np.array(transform.inverse_input_map(0.5, 0.2, POSE - SETPOINT, POSE[2])),
    "log_delta_d_sq": lambda: regulator.log_delta_d_sq([0.5, T], GAINS),
    "delta_d_rate_ratio_derivative": lambda: regulator.delta_d_rate_ratio_derivative(T, GAINS),
    "oscillator_rate": lambda: regulator.oscillator_rate(T, 0.7, GAINS),
    "phase_increment": lambda: regulator.phase_increment(T, 0.05, 0.7, GAINS),
}

#: kernel -> the consumers that must see an edit of it.
RUN_PATH = {
    (transform, "error_to_zw"): ["signals", "advance", "derivative", "command_derivative", "backstepping",
                                 "command_jet", "to_zw", "input_map", "inverse_input_map"],
    (transform, "error_to_zw_rate"): ["command_derivative", "backstepping", "command_jet"],
    (transform, "zw_to_error"): ["from_zw"],
    (transform, "velocities_to_u"): ["input_map"],
    (transform, "u_to_velocities"): ["signals", "backstepping", "command_jet", "inverse_input_map"],
    (transform, "u_to_velocities_rate"): ["command_derivative", "backstepping", "command_jet"],
    (regulator, "radius_terms"): ["signals", "advance", "derivative", "command_derivative", "backstepping",
                                  "command_jet", "log_delta_d_sq", "oscillator_rate", "phase_increment"],
    (regulator, "radius_rate_terms"): ["command_derivative", "command_jet", "delta_d_rate_ratio_derivative"],
    (regulator, "law_gains"): ["signals", "derivative", "command_derivative", "backstepping", "command_jet",
                               "oscillator_rate"],
    (regulator, "law_gains_rate"): ["command_derivative", "command_jet"],
    (regulator, "law_inputs"): ["signals", "command_derivative", "backstepping", "command_jet"],
    (regulator, "law_inputs_rate"): ["command_derivative", "command_jet"],
    (regulator, "oscillator_vector_rate"): ["command_derivative", "command_jet"],
    (regulator, "phase_rate"): ["derivative", "command_derivative", "command_jet", "oscillator_rate"],
    (regulator, "phase_step"): ["advance", "phase_increment"],
}


def _off(value):
    """A slightly wrong copy of a kernel's result: each value moved by 1e-3 (relative) + 1e-6."""
    if isinstance(value, tuple):
        return tuple(v * (1.0 + 1e-3) + 1e-6 for v in value)
    return value * (1.0 + 1e-3) + 1e-6


def edit_kernel(monkeypatch: pytest.MonkeyPatch, func: types.FunctionType) -> None:
    """Make ``func`` compute ``_off`` of what it computed, in place: every reference to it sees the edit."""
    original = types.FunctionType(func.__code__, func.__globals__, func.__name__, func.__defaults__)

    def wrong(*args, _original=original, _off=_off):
        return _off(_original(*args))

    monkeypatch.setattr(func, "__kwdefaults__", wrong.__kwdefaults__)
    monkeypatch.setattr(func, "__code__", wrong.__code__)


def _evaluate(names):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return {n: np.asarray(CONSUMERS[n](), dtype=float).copy() for n in names}


def test_every_kernel_is_listed():
    """Each kernel of the two modules is in RUN_PATH (a new kernel needs its consumers named)."""
    def kernels(module, exclude):
        funcs = [n for n in module.__all__ if inspect.isfunction(getattr(module, n))]
        return {(module, n) for n in funcs
                if n not in exclude and "gains" not in inspect.signature(getattr(module, n)).parameters}

    found = kernels(transform, ("pose_error", "to_zw", "from_zw", "input_map", "inverse_input_map"))
    found |= kernels(regulator, ("aligned_phase",))  # the array helpers take ``gains``
    assert found == set(RUN_PATH)


@pytest.mark.parametrize("module, name", list(RUN_PATH), ids=[n for _, n in RUN_PATH])
def test_editing_a_kernel_changes_what_its_consumers_compute(monkeypatch, module, name):
    consumers = RUN_PATH[module, name]
    before = _evaluate(consumers)
    edit_kernel(monkeypatch, getattr(module, name))
    after = _evaluate(consumers)
    unchanged = [n for n in consumers if np.array_equal(before[n], after[n])]
    assert not unchanged, f"{name} edited, but {unchanged} computed the same: a hand copy is on their path"
    monkeypatch.undo()
    assert all(np.array_equal(before[n], v) for n, v in _evaluate(consumers).items())  # the edit is undone


SAMPLED_RUN = [(transform, "error_to_zw"), (regulator, "law_inputs"), (regulator, "phase_step"),
               (transform, "u_to_velocities"), (regulator, "radius_terms"), (regulator, "law_gains")]


@pytest.mark.parametrize("module, name", SAMPLED_RUN, ids=[n for _, n in SAMPLED_RUN])
def test_editing_a_kernel_changes_a_sampled_run(built_fmus, monkeypatch, module, name):
    from orchestrate.cosim.master import simulate
    from orchestrate.plant.adapter import open_plant

    def run():
        plant = open_plant(built_fmus["Kinematic"]["ME3"])
        return simulate(plant, DixonRegulator(GAINS, SETPOINT), stop_time=0.5, step=0.01, mode="sampled",
                        initial_pose=tuple(POSE)).data.copy()

    before = run()
    edit_kernel(monkeypatch, getattr(module, name))
    after = run()
    assert before.shape == after.shape and not np.array_equal(before, after)


# --------------------------------------------------------------------------------------
# What the kernels compute
# --------------------------------------------------------------------------------------
def _random_args(rng: np.random.Generator, n_args: int, size: int) -> list[np.ndarray]:
    return [rng.normal(size=size) * rng.choice([1e-3, 1.0, 30.0]) for _ in range(n_args)]


ARITHMETIC = [k for k in RUN_PATH if k[1] not in ("radius_terms", "radius_rate_terms")]  # those two use math


@pytest.mark.parametrize("module, name", ARITHMETIC, ids=[n for _, n in ARITHMETIC])
def test_arithmetic_kernels_take_floats_or_arrays_with_the_same_bits(module, name):
    """The controllers call the kernels with floats, the array functions with arrays: same numbers."""
    func = getattr(module, name)
    n_args = func.__code__.co_argcount
    rng = np.random.default_rng(12)
    args = _random_args(rng, n_args, 200)
    vec = func(*args)
    vec = vec if isinstance(vec, tuple) else (vec,)
    for i in range(0, 200, 7):
        one = func(*(float(a[i]) for a in args))
        one = one if isinstance(one, tuple) else (one,)
        assert all(isinstance(v, float) for v in one)
        assert [float(v[i]) for v in vec] == list(one)


@pytest.mark.parametrize("g", [DixonGains(), DixonGains(delta_min=0.0), GAINS],
                         ids=["default", "no-floor", "floor-0.5"])
def test_radius_kernel_is_the_floored_eq17(g):
    """radius_terms against delta_d^2 = alpha0^2 exp(-2 alpha1 t) + delta_min^2 evaluated directly."""
    ln_a0sq, ln_m = 2.0 * math.log(g.alpha0), radius.ln_floor_sq(g)
    for t in np.linspace(0.0, 30.0, 61):
        ln_dd2, sig, rho = regulator.radius_terms(float(t), ln_a0sq, g.alpha1, ln_m)
        a = g.alpha0 ** 2 * math.exp(-2.0 * g.alpha1 * t)
        assert math.exp(ln_dd2) == pytest.approx(a + g.delta_min ** 2, rel=1e-14)
        assert sig == pytest.approx(a / (a + g.delta_min ** 2), rel=1e-14)
        assert rho == -g.alpha1 * sig
        rho_rate, oms = regulator.radius_rate_terms(g.alpha1, ln_m, ln_dd2, sig)
        assert oms == pytest.approx(g.delta_min ** 2 / (a + g.delta_min ** 2), rel=1e-13, abs=1e-300)
        assert rho_rate == pytest.approx(2.0 * g.alpha1 ** 2 * sig * oms, rel=1e-15, abs=0)


def _exact(x) -> Fraction:
    return Fraction(float(x))


def test_one_scaling_of_14_16_is_the_paper_written_out():
    """law_gains, law_gains_rate, phase_rate and law_inputs against (14)-(16) in exact rational arithmetic.

    The reference is the paper's formulas evaluated on the same float inputs with ``fractions.Fraction``
    (no rounding at all), ``u_a = (k w/delta_d^2) J z_d + Omega_1 z_d`` (14), ``Omega_1 = k + rho +
    k w^2/delta_d^2`` (16), ``phi' = k w/delta_d^2 + w Omega_1`` (15), and the derivatives by the product
    rule with ``(1/delta_d^2)' = -2 rho/delta_d^2``. Each kernel does at most a handful of roundings of
    terms no larger than the inputs' products, so 1e-14 of the scale of the terms (about 40 ulps) holds
    with room; a dropped factor, a flipped sign or ``delta_d`` for ``delta_d^2`` is off by O(1).
    """
    rng = np.random.default_rng(5)
    for _ in range(300):
        k, w, rho = rng.uniform(0.2, 3), rng.normal(0, 2), -rng.uniform(0, 1)
        inv, wr, rhor = 1.0 / rng.uniform(0.05, 3) ** 2, rng.normal(), rng.normal()
        zd1, zd2, z1, z2 = rng.normal(size=4)
        K, W, R, INV, WR, RR = map(_exact, (k, w, rho, inv, wr, rhor))
        G = K * W * INV
        OM1 = K + R + K * W * W * INV
        GR = K * WR * INV - 2 * R * K * W * INV
        OM1R = RR + K * (2 * W * WR * INV - 2 * R * W * W * INV)
        g, om1 = regulator.law_gains(k, w, rho, inv)
        gr, om1r = regulator.law_gains_rate(k, w, rho, inv, g, wr, rhor)
        scale = float(1 + abs(K) + abs(R) + abs(G) * (1 + abs(W)) + abs(W * WR * INV) * abs(K) + abs(RR)
                      + abs(R * G) * (1 + abs(W)))
        for got, want in ((g, G), (om1, OM1), (gr, GR), (om1r, OM1R),
                          (regulator.phase_rate(g, om1, w), G + W * OM1)):
            assert abs(_exact(got) - want) <= Fraction(1e-14) * Fraction(scale) * (1 + abs(W))
        u1, u2 = regulator.law_inputs(g, om1, zd1, zd2, k, z1, z2)
        ZD1, ZD2, Z1, Z2 = map(_exact, (zd1, zd2, z1, z2))
        U1 = -G * ZD2 + OM1 * ZD1 - K * Z1   # (13)-(14), J z_d = [-zd2, zd1] (11)
        U2 = G * ZD1 + OM1 * ZD2 - K * Z2
        uscale = Fraction(scale) * (1 + abs(W)) * (1 + abs(ZD1) + abs(ZD2) + abs(Z1) + abs(Z2))
        assert abs(_exact(u1) - U1) <= Fraction(1e-14) * uscale
        assert abs(_exact(u2) - U2) <= Fraction(1e-14) * uscale


def test_zd_rate_kernel_is_the_oscillator_eq15():
    """oscillator_vector_rate: z_d' = rho z_d + phi' J z_d, checked on z_d = delta_d e^{i phi} by differences."""
    g = GAINS
    ln_a0sq, ln_m = 2.0 * math.log(g.alpha0), radius.ln_floor_sq(g)
    phi_rate, t, phi, h = 0.8, 1.5, 0.4, 1e-6

    def zd(s):
        ln_dd2, _, _ = regulator.radius_terms(s, ln_a0sq, g.alpha1, ln_m)
        dd = math.exp(0.5 * ln_dd2)
        p = phi + phi_rate * (s - t)
        return np.array([dd * math.cos(p), dd * math.sin(p)])

    rho = regulator.radius_terms(t, ln_a0sq, g.alpha1, ln_m)[2]
    got = regulator.oscillator_vector_rate(rho, phi_rate, *zd(t))
    np.testing.assert_allclose(got, (zd(t + h) - zd(t - h)) / (2 * h), rtol=1e-8)


def test_c_kernel_equals_the_python_kernels_bit_for_bit():
    """The C copy (controllers/dixon/c/dixon_kernel.c) on random points: the same bits, not just 1e-12."""
    from orchestrate.controllers.dixon.compiled import CompiledDixonRegulator

    rng = np.random.default_rng(20)
    for g in (DixonGains(), DixonGains(delta_min=0.0), GAINS):
        py, cc = DixonRegulator(g, SETPOINT), CompiledDixonRegulator(g, SETPOINT)
        for _ in range(400):
            t = float(rng.uniform(0, 120))
            pose = np.array(SETPOINT) + rng.normal(size=3) * rng.choice([1e-6, 0.3, 2.0, 50.0])
            xc, h = np.array([rng.uniform(-50, 50)]), float(rng.choice([0.0, 1e-3, rng.uniform(0, 0.2)]))
            assert np.array_equal(py.signals(t, pose, xc), cc.signals(t, pose, xc))
            assert np.array_equal(py.advance(t, h, pose, xc), cc.advance(t, h, pose, xc))
            assert np.array_equal(py.derivative(t + 0.1, pose, xc), cc.derivative(t + 0.1, pose, xc))
