"""The paper's regulator in closed loop with the kinematic plant FMU (issue: kinematic regulator).

Continuous mode must reproduce Theorem 1: V(t) = V(0)e^(-2kt) (33), ‖zd‖ = δd (21),
pose errors bounded by β0·e^(-β1 t) (28). Sampled mode must converge to it as h -> 0.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from orchestrate.controllers.dixon.regulator import DixonRegulator
from orchestrate.controllers.dixon.gains import DixonGains
from orchestrate.cosim.master import SimulationError, simulate
from orchestrate.plant.adapter import open_plant
from orchestrate.results.result import SimulationResult, fitted_rate
from orchestrate.testing import assert_converges
from wrapped_block import Wrapped

PURE = DixonGains(k=1.0, alpha0=1.0, alpha1=0.25, delta_min=0.0)

# Initial poses (x, y, theta) against the setpoint (0.3, -0.2, 0.5).
SETPOINT = (0.3, -0.2, 0.5)
POSES = {
    "theta_err=+pi": (-0.7, 0.3, 0.5 + math.pi),
    "theta_err=-pi": (1.0, 0.6, 0.5 - math.pi),
    "lateral offset": (0.3, 0.8, 0.5),          # x̃ = θ̃ = 0, ỹ = 1: the case Brockett's condition makes hard
    "far": (8.3, -6.2, -1.0),
}


def _run(fmu, gains, pose, *, mode, step, stop_time, setpoint=SETPOINT, interface_type="auto", solver=None):
    plant = open_plant(fmu, interface_type=interface_type)
    return simulate(plant, DixonRegulator(gains, setpoint), stop_time=stop_time, step=step, mode=mode,
                    initial_pose=pose, solver=solver)


@pytest.mark.parametrize("case", list(POSES))
def test_continuous_mode_reproduces_theorem_1(built_fmus, case):
    res = _run(built_fmus["Kinematic"]["ME3"], PURE, POSES[case], mode="continuous", step=0.02, stop_time=40.0)
    t, V = res.time, res["V"]
    # (33): V(t) = V(0) exp(-2kt); DOP853 at rtol 1e-10 keeps the ratio far inside 1 %.
    live = V >= 1e-10
    assert live.sum() > 100
    ratio = V[live] / (V[0] * np.exp(-2 * PURE.k * t[live]))
    assert np.max(np.abs(ratio - 1)) < 0.01, f"{case}: V ratio off by {np.max(np.abs(ratio - 1)):.3g}"
    # (21): ‖zd‖ = δd, by construction to rounding.
    assert np.max(np.abs(np.hypot(res["zd1"], res["zd2"]) / res["delta_d"] - 1)) < 1e-9
    # (28): |x̃|, |ỹ|, |θ̃| <= β0 exp(-β1 t) with β1 >= 0.9 α1 -- fit over the upper envelope after 5 s.
    e = res.errors()
    worst = np.maximum.reduce([np.abs(e["x_err"]), np.abs(e["y_err"]), np.abs(e["theta_err"])])
    late = t >= 5.0
    beta1 = fitted_rate(t[late], np.maximum.accumulate(worst[late][::-1])[::-1])
    assert beta1 >= 0.9 * PURE.alpha1, f"{case}: fitted beta1 = {beta1:.4f}"
    assert worst[-1] < 1e-3 * worst[0]


def test_sampled_mode_converges_to_continuous_as_h_shrinks(built_fmus):
    fmu = built_fmus["Kinematic"]["ME3"]
    pose, T = POSES["lateral offset"], 10.0
    ref = _run(fmu, PURE, pose, mode="continuous", step=0.02, stop_time=T)
    devs = []
    for h in (0.02, 0.01, 0.005, 0.0025):      # RK4 (error O(h^4)): what remains is the hold's O(h)
        res = _run(fmu, PURE, pose, mode="sampled", step=h, stop_time=T, solver="rk4")
        every = int(round(0.02 / h))
        d = max(np.max(np.abs(res[c][::every] - ref[c])) for c in ("x", "y", "theta"))
        devs.append(d)
    orders = [math.log2(devs[i] / devs[i + 1]) for i in range(len(devs) - 1)]
    # Zero-order hold is first order in h: e(h) = C h + O(h^2), so the observed order
    # log2(e(h)/e(h/2)) approaches 1 as h shrinks (measured: 0.94, 0.97, 0.985 -- the
    # O(h^2) term has the opposite sign of C h here). Assert the approach, and that the
    # finest pair is within 3 % of first order.
    assert all(np.diff(devs) < 0), f"deviation must shrink with h: {devs}"
    assert orders == sorted(orders) and orders[-1] >= 0.97, f"deviations {devs}, observed orders {orders}"
    # and the sampled loop converges too: to the 1 cm / 1 deg band of the summary (measured at 40 s:
    # 1.3e-5 m, 4.4e-5 rad; a tolerance must be finite, orchestrate.testing refuses inf as vacuous)
    res = _run(fmu, PURE.__class__(k=1.0, alpha0=1.0, alpha1=0.25), pose, mode="sampled", step=0.01, stop_time=40.0)
    assert_converges(res, position_tol=0.01, heading_tol=math.radians(1.0))


def test_same_trajectory_on_me3_cs3_cs2(built_fmus):
    """The CS FMUs integrate with RK4 inside; at h equal to their inner step they match the master's RK4."""
    v = built_fmus["Kinematic"]
    runs = {name: _run(v[name], DixonGains(), POSES["far"], mode="sampled", step=1e-3, stop_time=3.0, solver="rk4")
            for name in ("ME3", "CS3", "CS2")}
    for name in ("CS3", "CS2"):
        for c in ("x", "y", "theta", "v", "omega"):
            assert np.max(np.abs(runs[name][c] - runs["ME3"][c])) < 1e-6, (name, c)


def test_nan_mid_run_keeps_every_earlier_row(built_fmus, tmp_path):
    fmu = built_fmus["Kinematic"]["ME3"]
    clean = _run(fmu, DixonGains(), POSES["far"], mode="sampled", step=0.01, stop_time=2.0)
    ctrl = Wrapped(DixonRegulator(DixonGains(), SETPOINT), nan_from=1.0)
    with pytest.raises(SimulationError, match="non-finite value in v at t = 1 s") as err:
        simulate(open_plant(fmu), ctrl, stop_time=2.0, step=0.01, initial_pose=POSES["far"])
    err.value.result.save(tmp_path, plots=False)       # what run_scenario does with the kept rows
    saved = SimulationResult.from_csv(tmp_path / "result.csv")
    assert len(saved) == 100 == len(err.value.result)          # rows t = 0 .. 0.99 s
    np.testing.assert_array_equal(saved.data, clean.data[:100])
    assert (tmp_path / "summary.json").is_file()


def test_default_gains_120s_stay_finite_and_within_the_floor(built_fmus):
    g = DixonGains()
    res = _run(built_fmus["Kinematic"]["ME3"], g, POSES["far"], mode="sampled", step=0.01, stop_time=120.0)
    assert len(res) == 12001 and np.all(np.isfinite(res.data))
    e = res.errors()
    # With delta_d -> delta_min and w -> 0, (37) gives |θ̃| = |z1| <= δ_min and
    # |x̃|, |ỹ| <= ½(|θ̃| + 2)|z2| + ½|w| <= 1.5 δ_min (|θ̃| <= δ_min << 1).
    assert abs(e["theta_err"][-1]) <= 1.05 * g.delta_min
    assert e["position_err"][-1] <= 1.5 * g.delta_min


def test_ctrl_c_keeps_every_earlier_row(built_fmus, tmp_path):
    from orchestrate.cosim.master import SimulationInterrupted

    ctrl = Wrapped(DixonRegulator(DixonGains(), SETPOINT), fail_at=0.5, fail_with=KeyboardInterrupt())
    with pytest.raises(SimulationInterrupted, match="interrupted at t = 0.49 s; 50 rows kept") as err:
        simulate(open_plant(built_fmus["Kinematic"]["CS3"]), ctrl, stop_time=2.0, step=0.01,
                 initial_pose=POSES["far"])
    err.value.result.save(tmp_path, plots=False)
    assert len(SimulationResult.from_csv(tmp_path / "result.csv")) == 50
    assert "interrupted" in (tmp_path / "summary.json").read_text()


def test_fmu_error_status_keeps_every_earlier_row(built_fmus, tmp_path):
    from fmpy.fmi1 import FMICallException

    plant = open_plant(built_fmus["Kinematic"]["CS2"])
    do_step = plant.do_step

    def failing_do_step(t, h, u):          # the FMU answers fmi2Error from t = 1 s on
        if t >= 1.0 - 1e-12:
            raise FMICallException(function="fmi2DoStep", status=3)
        do_step(t, h, u)

    plant.do_step = failing_do_step
    with pytest.raises(SimulationError, match="fmi2DoStep") as err:
        simulate(plant, DixonRegulator(DixonGains(), SETPOINT), stop_time=2.0, step=0.01,
                 initial_pose=POSES["far"])
    err.value.result.save(tmp_path, plots=False)
    saved = SimulationResult.from_csv(tmp_path / "result.csv")
    assert len(saved) == 101 and saved.time[-1] == pytest.approx(1.0)
    assert "failed" in (tmp_path / "summary.json").read_text()
