"""The Modelica controller WMR.Control.DixonRegulator and the closed loop WMR.Examples.KinematicClosedLoop.

Checked against the Python controller (pointwise, through the front end's explicit ODE),
against DixonGains' defaults (one source of truth for the gains), and, on the built FMUs,
against the paper's Lyapunov identity (33) V(t) = V(0) exp(-2kt) -- a check that does not
involve the Python controller at all.
"""

from __future__ import annotations

import inspect
import math
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from orchestrate.compiler.frontend import load_explicit_ode
from orchestrate.controllers import DixonGains, DixonRegulator
from orchestrate.scenario.scenario import Scenario
from orchestrate.studies.toolchain import SIGNALS, run_closed_loop_fmu

from default_odes import default_odes

MODELICA = Path(__file__).resolve().parents[2] / "modelica"
GAINS = [f.name for f in fields(DixonGains)]  # k, alpha0, alpha1, delta_min, phase0
SETPOINT = ["x_d", "y_d", "theta_d"]


@pytest.fixture(scope="module")
def regulator_ode():
    return load_explicit_ode(MODELICA, "WMR.Control.DixonRegulator")


@pytest.fixture(scope="module")
def loop_ode(tmp_path_factory):
    """``load_explicit_ode(MODELICA, DEFAULT_MODELS["KinematicClosedLoop"])``, loaded once per run with
    the other default models (tests/default_odes.py)."""
    return default_odes(tmp_path_factory)["KinematicClosedLoop"]


def _python_defaults() -> dict[str, float]:
    """DixonGains' field defaults and DixonRegulator's default setpoint, read now (not copied)."""
    out = {f.name: float(f.default) for f in fields(DixonGains)}
    setpoint = inspect.signature(DixonRegulator.__init__).parameters["setpoint"].default
    return out | dict(zip(SETPOINT, map(float, setpoint)))


def test_regulator_interface(regulator_ode):
    ode = regulator_ode
    assert [v.name for v in ode.inputs] == ["x", "y", "theta"]
    assert [v.name for v in ode.outputs] == list(DixonRegulator.signal_names)
    assert [v.name for v in ode.states] == ["phi_rel"]
    assert [v.name for v in ode.parameters] == GAINS + SETPOINT
    assert ode.time_dependent
    units = {v.name: v.unit for v in ode.parameters + ode.inputs + ode.outputs}
    assert units["k"] == units["alpha1"] == "1/s" and units["theta"] == "rad" and units["v"] == "m/s"
    assert all(v.description for v in ode.parameters + ode.inputs + ode.outputs + ode.states)


def test_parameter_defaults_equal_dixon_gains(regulator_ode, loop_ode):
    want = _python_defaults()
    for ode in (regulator_ode, loop_ode):
        got = {v.name: v.start for v in ode.parameters}
        assert {n: got[n] for n in want} == want, ode.name
    # the closed loop starts where the Python Scenario does by default
    loop = {v.name: v.start for v in loop_ode.parameters}
    assert (loop["x0"], loop["y0"], loop["theta0"]) == tuple(map(float, Scenario().initial))


def test_closed_loop_fmus_validate(built_fmus):
    from fmpy.validation import validate_fmu

    for variant, path in built_fmus["KinematicClosedLoop"].items():
        assert validate_fmu(str(path)) == [], variant


def test_fmu_start_values_equal_dixon_gains(built_fmus):
    want = _python_defaults()
    for variant, path in built_fmus["KinematicClosedLoop"].items():
        md = read_model_description(str(path), validate=False)
        starts = {v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter"}
        assert {n: starts[n] for n in want} == want, variant
        outputs = [v.name for v in md.modelVariables if v.causality == "output"]
        assert outputs == list(SIGNALS), variant
        assert not [v.name for v in md.modelVariables if v.causality == "input"]


def test_regulator_equals_the_python_controller_pointwise(regulator_ode):
    """Outputs and phase rate of the Modelica block vs DixonRegulator.signals/derivative at
    random (t, pose, phase, gains, setpoint). The Python block works in log space, the
    Modelica one directly, so they agree to rounding: 1e-12 relative is ~1e4 ulps."""
    ode = regulator_ode
    rng = np.random.default_rng(2000)
    worst = 0.0
    for _ in range(300):
        g = DixonGains(k=rng.uniform(0.3, 3.0), alpha0=rng.uniform(0.3, 3.0), alpha1=rng.uniform(0.02, 0.14),
                       delta_min=float(rng.choice([0.0, 10 ** rng.uniform(-4, -1)])), phase0=rng.uniform(-4, 4))
        sp = rng.uniform(-2, 2, 3)
        reg = DixonRegulator(g, sp)
        t, pose, phi = rng.uniform(0, 40), rng.uniform(-3, 3, 3), rng.uniform(-8, 8)
        xdot, y = ode.rhs(t, [phi - g.phase0], pose, [g.k, g.alpha0, g.alpha1, g.delta_min, g.phase0, *sp])
        want = np.r_[reg.signals(t, pose, np.array([phi])), reg.derivative(t, pose, np.array([phi]))]
        got = np.r_[np.array(y).ravel(), float(xdot)]
        worst = float(np.maximum(worst, np.max(np.abs(got - want) / (1.0 + np.abs(want)))))   # a NaN stays NaN
    assert worst < 1e-12, worst


PAPER = {"type": "dixon", "k": 1.0, "alpha0": 1.0, "alpha1": 0.25, "delta_min": 0.0, "phase0": 0.4}
STARTS = {"offset": (-1.0, -1.0, 0.3), "lateral": (0.3, 0.8, 0.5), "theta_err=pi": (-0.7, 0.3, 0.5 + math.pi)}


@pytest.mark.parametrize("variant", ["ME3", "ME2", "CS3", "CS2"])
@pytest.mark.parametrize("start", list(STARTS))
def test_closed_loop_fmu_reproduces_the_lyapunov_identity(built_fmus, variant, start):
    """(33) with delta_min = 0 (the paper's pure law): V(t) = V(0) exp(-2kt), and (21) |z_d| = delta_d.

    Checked while V >= 1e-8 V(0): the states carry an absolute error ~1e-12 (atol; RK4 at
    1 ms is as good here), so V, quadratic in them, carries a relative error <= ~1e-12/sqrt(V)
    ~ 1e-8 there; 1e-6 leaves a margin of 100. A wrong factor in (13)-(16) breaks the
    identity by far more: V would not be an exact exponential at all.
    """
    sc = Scenario(initial=STARTS[start], setpoint=(0.3, -0.2, 0.5), stop_time=30.0, step=0.02, controller=PAPER)
    res = run_closed_loop_fmu(sc, variant=variant, fmu=built_fmus["KinematicClosedLoop"][variant])
    assert res.status == "completed"
    t, V = res.time, res["V"]
    # the parameters x0, y0, theta0 and phase0 reach the FMU's initial point
    assert np.allclose([res["x"][0], res["y"][0], res["theta"][0]], STARTS[start], rtol=0, atol=1e-15)
    assert np.allclose([res["zd1"][0], res["zd2"][0]], [math.cos(0.4), math.sin(0.4)], rtol=0, atol=1e-15)
    live = V >= 1e-8 * V[0]
    assert live.sum() > 400  # ~9 s of the 30 s run at k = 1
    ratio = V[live] / (V[0] * np.exp(-2.0 * PAPER["k"] * t[live]))
    assert np.max(np.abs(ratio - 1.0)) < 1e-6, np.max(np.abs(ratio - 1.0))
    # the phase state keeps |z_d| = delta_d to rounding, and delta_d is (17)
    assert np.max(np.abs(np.hypot(res["zd1"], res["zd2"]) / res["delta_d"] - 1.0)) < 1e-14
    assert np.allclose(res["delta_d"], np.exp(-0.25 * t), rtol=1e-14, atol=0)
    # Theorem 1: the pose is regulated (|e| <= beta0 exp(-alpha1 t) with delta_min = 0)
    err = np.abs(np.c_[res["x"] - 0.3, res["y"] + 0.2, res["theta"] - 0.5]).max(axis=1)
    assert err[-1] < 1e-2 * err[0] and err[-1] < 5.0 * math.exp(-0.25 * 30.0)


def test_floor_keeps_the_lyapunov_identity(built_fmus):
    """With the default floor delta_min = 1e-3 (33) still holds exactly (same rho in (15), (16)).

    The former slow gains (k = 0.3) keep V above 1e-8 V(0) for the whole 30 s (e^(-2kt) = 1.5e-8 at
    the end), so every row checks the identity; the default k = 1 would leave it after 9 s."""
    slow = {"type": "dixon", "k": 0.3, "alpha0": 2.0, "alpha1": 0.125}       # delta_min: the default floor
    sc = Scenario(initial=(-1.0, -1.0, 1.2), stop_time=30.0, step=0.02, controller=slow)
    res = run_closed_loop_fmu(sc, fmu=built_fmus["KinematicClosedLoop"]["ME3"])
    k = slow["k"]
    live = res["V"] >= 1e-8 * res["V"][0]
    ratio = res["V"][live] / (res["V"][0] * np.exp(-2.0 * k * res.time[live]))
    assert live.all() and np.max(np.abs(ratio - 1.0)) < 1e-6
