"""The sensor block (issue 17): noise statistics, delay, encoder odometry, multirate hold, seeds.

References, each independent of the code under test:

- noise: normal-theory bounds on the sample mean (|mean| < 4.5 sigma / sqrt(N)) and a chi-square
  interval (p = 1e-6 each side) on the sample variance of N independent draws;
- delay: the master's own record of the true pose, shifted by d rows (exact equality);
- encoders: the wheel angles of a constant (v, omega) motion in closed form, ``phi = (v +- L omega) t / r``,
  quantised and dead-reckoned in this file with the instantaneous-centre-of-rotation formula
  (``x += R (sin(theta + dtheta) - sin theta)``), not the block's chord formula;
- controller period: the wrapped law called directly at the controller samples on the recorded
  true pose (the Aicardi law is stateless: its commands are a function of the pose alone).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import chi2

from orchestrate.controllers import DixonGains, DixonRegulator
from orchestrate.controllers.baselines.common import make_baseline
from orchestrate.controllers.sensors import (KAPPA_SAFE, MEAS_NAMES, SensedBlock, SensorConfig, SensorError,
                                             noise_warning, round_up, safe_delta_min)
from orchestrate.cosim.master import SimulationConfigError, simulate
from orchestrate.plant.adapter import open_plant

R, L = 0.0975, 0.165
POSE0 = (-1.0, -1.0, math.pi / 2)


def drive(block: SensedBlock, poses: np.ndarray, h: float) -> np.ndarray:
    """The block's signal rows along a given true-pose sequence (what the master does, without a plant)."""
    xc = block.initial_state()
    rows = np.empty((len(poses), len(block.signal_names)))
    for i, p in enumerate(poses):
        block.signals(i * h, p, xc, out=rows[i])
        xc = block.advance(i * h, h, p, xc)
    return rows


def unicycle(v: float, omega: float, h: float, n: int, pose0=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Exact poses of a constant (v, omega) motion at t = i h (closed form)."""
    t = np.arange(n) * h
    x0, y0, th0 = pose0
    th = th0 + omega * t
    if omega == 0.0:
        return np.c_[x0 + v * t * np.cos(th0), y0 + v * t * np.sin(th0), th]
    rad = v / omega
    return np.c_[x0 + rad * (np.sin(th) - np.sin(th0)), y0 - rad * (np.cos(th) - np.cos(th0)), th]


# -- noise ----------------------------------------------------------------------------------------------
def test_noise_statistics_are_those_asked_for():
    sp, sh, n = 2e-3, 5e-4, 40_000
    block = SensedBlock(make_baseline("aicardi"), SensorConfig(noise=(sp, sh), seed=11), 0.01)
    poses = np.tile([0.3, -0.2, 0.1], (n, 1))
    rows = drive(block, poses, 0.01)
    err = rows[:, -3:] - poses
    for col, sigma in zip(err.T, (sp, sp, sh)):
        assert abs(col.mean()) < 4.5 * sigma / math.sqrt(n)
        stat = (n - 1) * col.var(ddof=1) / sigma**2           # chi-square with n - 1 degrees of freedom
        assert chi2.ppf(1e-6, n - 1) < stat < chi2.ppf(1 - 1e-6, n - 1)
    # independent across the three coordinates and across samples (|r| < 4.5 / sqrt(n) each)
    assert abs(np.corrcoef(err[:, 0], err[:, 1])[0, 1]) < 4.5 / math.sqrt(n)
    assert abs(np.corrcoef(err[:-1, 0], err[1:, 0])[0, 1]) < 4.5 / math.sqrt(n)


def test_draws_depend_on_seed_and_sample_only():
    a = SensedBlock(make_baseline("aicardi"), SensorConfig(noise=(1e-3, 1e-3), seed=5), 0.01)
    b = SensedBlock(make_baseline("samson"), SensorConfig(noise=(1e-3, 1e-3), seed=5), 0.02)
    c = SensedBlock(make_baseline("aicardi"), SensorConfig(noise=(1e-3, 1e-3), seed=6), 0.01)
    for i in (0, 1, 4095, 4096, 10_000, 3):          # any order, across the streams' boundaries
        assert np.array_equal(a.noise_at(i), b.noise_at(i))
        assert not np.array_equal(a.noise_at(i), c.noise_at(i))
    # repeated signals() at the same sample see the same draw
    xc = a.initial_state()
    pose = np.array([0.1, 0.2, 0.3])
    first, second = a.signals(0.0, pose, xc).copy(), a.signals(0.0, pose, xc).copy()
    assert np.array_equal(first, second)


# -- delay -----------------------------------------------------------------------------------------------
def test_draws_are_the_documented_counter_keyed_streams_past_the_first_chunk():
    """The module's contract: the draws of samples [4096 j, 4096 (j + 1)) are
    numpy.random.default_rng([seed, j]).standard_normal((4096, 3)), row i - 4096 j. Drawn here directly from
    numpy, sample by sample, in an order that enters each chunk at a sample other than its first (so a stream
    keyed by the sample instead of its chunk shows); exact equality, as both are the same numpy generator."""
    seed = 9
    blk = SensedBlock(make_baseline("aicardi"), SensorConfig(noise=(1e-3, 1e-3), seed=seed), 0.01)
    for i in (5000, 4096, 8191, 12_345, 100, 0, 4097):
        j = i // 4096
        expected = np.random.default_rng([seed, j]).standard_normal((4096, 3))[i - 4096 * j]
        assert np.array_equal(blk.noise_at(i), expected), i
    # and the draws of a sample do not depend on which sample of its chunk was asked for first
    fresh = SensedBlock(make_baseline("aicardi"), SensorConfig(noise=(1e-3, 1e-3), seed=seed), 0.01)
    assert np.array_equal(fresh.noise_at(4096), blk.noise_at(4096))


def test_delay_shows_the_pose_d_steps_ago_exactly(built_fmus):
    h, d = 0.01, 7
    block = SensedBlock(DixonRegulator(DixonGains(delta_min=1e-2)), SensorConfig(delay=d * h), h)
    res = simulate(open_plant(built_fmus["Kinematic"]["CS2"]), block, stop_time=5.0, step=h, initial_pose=POSE0)
    for true, meas in zip(("x", "y", "theta"), MEAS_NAMES):
        assert np.array_equal(res[meas][d:], res[true][:-d])
        assert np.all(res[meas][:d] == res[true][0])
    assert res.meta["sensors"]["delay_steps"] == d


def test_delay_not_a_multiple_of_the_step_is_refused():
    with pytest.raises(SensorError, match="not a whole number of communication steps"):
        SensedBlock(make_baseline("aicardi"), SensorConfig(delay=0.015), 0.01)
    with pytest.raises(SensorError, match="shorter than the communication step"):
        SensedBlock(make_baseline("aicardi"), SensorConfig(controller_period=1e-12), 0.01)


# -- encoders --------------------------------------------------------------------------------------------
def icr_dead_reckoning(poses: np.ndarray, ticks: int, h: float, v: float, omega: float) -> np.ndarray:
    """Quantised wheel angles of the closed form, dead-reckoned by the instantaneous centre of rotation."""
    t = np.arange(len(poses)) * h
    tick = 2 * math.pi / ticks
    counts_r = np.floor((v + L * omega) * t / R / tick)
    counts_l = np.floor((v - L * omega) * t / R / tick)
    out = np.empty_like(poses)
    out[0] = poses[0]
    x, y, th = poses[0]
    for i in range(1, len(poses)):
        ar, al = (counts_r[i] - counts_r[i - 1]) * tick, (counts_l[i] - counts_l[i - 1]) * tick
        ds, dth = R * (ar + al) / 2, R * (ar - al) / (2 * L)
        if dth == 0.0:
            x, y = x + ds * math.cos(th), y + ds * math.sin(th)
        else:
            rad = ds / dth
            x, y = x + rad * (math.sin(th + dth) - math.sin(th)), y - rad * (math.cos(th + dth) - math.cos(th))
        th += dth
        out[i] = x, y, th
    return out


@pytest.mark.parametrize("v, omega", [(0.3, 0.0), (0.25, 0.8), (-0.2, -0.5), (0.0, 1.0)])
def test_encoder_odometry_matches_an_independent_dead_reckoning(v, omega):
    h, n, ticks = 0.01, 2000, 500
    poses = unicycle(v, omega, h, n, pose0=(0.5, -0.3, 0.4))
    block = SensedBlock(make_baseline("aicardi"), SensorConfig(encoder_ticks=ticks), h)
    meas = drive(block, poses, h)[:, -3:]
    np.testing.assert_allclose(meas, icr_dead_reckoning(poses, ticks, h, v, omega), rtol=0, atol=1e-9)
    # the odometer drifts: an error that a perfect sensor would not have, bounded by the counts
    tick = 2 * math.pi / ticks
    if omega == 0.0:     # straight: both wheels under-count by less than a tick: the distance by less than r tick
        along = np.hypot(*(meas[:, :2] - poses[:, :2]).T)
        assert np.all(along < R * tick + 1e-12) and along.max() > 0.1 * R * tick
    assert np.all(np.abs(meas[:, 2] - poses[:, 2]) <= R * tick / L + 1e-12)   # heading: a tick per wheel


def test_encoder_wheel_angles_are_those_of_the_motion_and_counts_within_a_tick():
    h, n, ticks, v, omega = 0.01, 1500, 64, 0.3, -0.7
    poses = unicycle(v, omega, h, n, pose0=(0.0, 1.0, -2.0))
    block = SensedBlock(make_baseline("aicardi"), SensorConfig(encoder_ticks=ticks), h)
    xc = block.initial_state()
    for i, p in enumerate(poses):
        xc = block.advance(i * h, h, p, xc)
    phi = xc[block._odo + 3:block._odo + 5]            # the odometer's true wheel angles after sample n - 1
    t = (n - 1) * h
    np.testing.assert_allclose(phi, [(v + L * omega) * t / R, (v - L * omega) * t / R], rtol=1e-10)
    # a fine encoder reproduces an arc exactly (the chord inversion is exact for constant curvature)
    fine = SensedBlock(make_baseline("aicardi"), SensorConfig(encoder_ticks=10**12), h)
    np.testing.assert_allclose(drive(fine, poses, h)[:, -3:], poses, rtol=0, atol=1e-9)


# -- controller period -----------------------------------------------------------------------------------
def test_controller_period_holds_the_law_evaluated_at_its_samples(built_fmus):
    h, m = 0.01, 5
    law = make_baseline("aicardi")
    block = SensedBlock(law, SensorConfig(controller_period=m * h), h)
    res = simulate(open_plant(built_fmus["Kinematic"]["CS2"]), block, stop_time=4.0, step=h, initial_pose=POSE0)
    v, om = res["v"], res["omega"]
    for k in range(0, len(res) - m, m):
        assert np.all(v[k:k + m] == v[k]) and np.all(om[k:k + m] == om[k])
        pose = np.array([res["x"][k], res["y"][k], res["theta"][k]])
        expect = law.signals(k * h, pose, np.zeros(0))
        assert (v[k], om[k]) == (expect[0], expect[1])
        assert np.array_equal(res.data[k, -3:], pose) and np.array_equal(res.data[k + m - 1, -3:], pose)
    assert np.any(np.diff(v[::m]) != 0)


def test_controller_period_advances_the_law_state_over_the_period(built_fmus):
    h, m = 0.01, 4
    law = DixonRegulator(DixonGains(delta_min=1e-2))
    res = simulate(open_plant(built_fmus["Kinematic"]["CS2"]), SensedBlock(law, SensorConfig(controller_period=m * h), h),
                   stop_time=2.0, step=h, initial_pose=POSE0)
    ref = DixonRegulator(DixonGains(delta_min=1e-2))   # the law run by hand at period m h on the recorded pose
    xc = ref.initial_state()
    for k in range(0, len(res) - 1, m):
        pose = np.array([res["x"][k], res["y"][k], res["theta"][k]])
        sig = ref.signals(k * h, pose, xc).copy()
        assert np.array_equal(res.data[k, 4:4 + len(sig)], sig)
        xc = ref.advance(k * h, m * h, pose, xc)


def test_a_sensor_that_changes_nothing_is_transparent(built_fmus):
    """Period = step, no noise: the wrapped law's columns are bit-identical to the bare law's run."""
    h, fmu = 0.01, built_fmus["Kinematic"]["CS2"]
    bare = simulate(open_plant(fmu), DixonRegulator(), stop_time=3.0, step=h, initial_pose=POSE0)
    wrapped = simulate(open_plant(fmu), SensedBlock(DixonRegulator(), SensorConfig(controller_period=h), h),
                       stop_time=3.0, step=h, initial_pose=POSE0)
    assert wrapped.names == bare.names + MEAS_NAMES
    assert np.array_equal(wrapped.data[:, :len(bare.names)], bare.data)
    assert np.array_equal(wrapped.data[:, -3:], bare.data[:, 1:4])


# -- the loop --------------------------------------------------------------------------------------------
def test_continuous_mode_and_a_wrong_step_are_refused(built_fmus):
    block = SensedBlock(DixonRegulator(), SensorConfig(noise=(1e-3, 0.0)), 0.01)
    with pytest.raises(SimulationConfigError, match="use mode = sampled"):
        simulate(open_plant(built_fmus["Kinematic"]["ME3"]), block, stop_time=1.0, step=0.01, mode="continuous")
    with pytest.raises(Exception, match="built for the communication step 0.01 s, the run steps 0.02 s"):
        simulate(open_plant(built_fmus["Kinematic"]["CS2"]), block, stop_time=1.0, step=0.02)


def test_native_loop_never_drops_the_sensor(built_fmus):
    from orchestrate.controllers.dixon.compiled import CompiledDixonRegulator

    block = SensedBlock(CompiledDixonRegulator(DixonGains()), SensorConfig(noise=(1e-4, 1e-4), seed=2), 0.01)
    res = simulate(open_plant(built_fmus["Kinematic"]["CS2"]), block, stop_time=1.0, step=0.01, initial_pose=POSE0)
    assert res.meta["loop"] == "python" and "no sensor block" in res.meta["loop_note"]
    assert not np.array_equal(res["x_meas"], res["x"])
    with pytest.raises(SimulationConfigError, match="loop 'native' is not available: the native loop has no sensor"):
        simulate(open_plant(built_fmus["Kinematic"]["CS2"]), block, stop_time=1.0, step=0.01, loop="native")


# -- the floor of Remark 4 against the noise (issue 17's measurement) ------------------------------------
def test_issue_measurement_default_floor_blows_up_and_safe_floor_stays_bounded_600_s(built_fmus):
    """sigma = 1 mm / 1 mrad at 100 Hz from (-1, -1, pi/2): delta_min = 1e-3 diverges (the issue saw it
    at t ~ 19 s), and the delta_min the warning names keeps the loop bounded for 600 s, all finite."""
    from orchestrate.cosim.master import SimulationError

    fmu, h, cfg = built_fmus["Kinematic"]["CS2"], 0.01, SensorConfig(noise=(1e-3, 1e-3), seed=1)
    assert noise_warning(cfg, 1e-3, 1.0, h) is not None
    with pytest.raises(SimulationError, match="diverged") as err:
        simulate(open_plant(fmu), SensedBlock(DixonRegulator(DixonGains(alpha0=3.0, alpha1=0.4, k=1.0)), cfg, h),
                 stop_time=60.0, step=h, initial_pose=POSE0)
    assert 5.0 < err.value.result.data[-1, 0] < 60.0
    safe = safe_delta_min(*cfg.noise, 1.0, h)
    assert safe == pytest.approx(1e-2) and noise_warning(cfg, safe, 1.0, h) is None
    res = simulate(open_plant(fmu), SensedBlock(DixonRegulator(DixonGains(alpha0=3.0, alpha1=0.4, k=1.0,
                                                                          delta_min=safe)), cfg, h),
                   stop_time=600.0, step=h, initial_pose=POSE0)
    assert res.status == "completed" and len(res) == 60_001 and np.all(np.isfinite(res.data))
    late = res.data[:, 0] >= 40.0
    pos = np.hypot(res["x"][late], res["y"][late])
    assert pos.max() < 0.05                         # the issue measured < 2.4 cm for one noise realisation
    assert np.abs(res["v"]).max() < 2.0


def test_warning_names_the_safe_floor():
    """sqrt(k sigma P / 0.1): sigma = 2 mm, k = 1, P = 10 ms -> 0.01414 m, suggested as 0.015."""
    cfg = SensorConfig(noise=(2e-3, 5e-4))
    assert safe_delta_min(2e-3, 5e-4, 1.0, 0.01) == pytest.approx(math.sqrt(2e-3 * 0.01 / KAPPA_SAFE))
    assert safe_delta_min(0.5, 0.0, 1.0, 0.01) == 0.5          # never below the noise itself
    msg = noise_warning(cfg, 1e-3, 1.0, 0.01)
    assert "= 0.0141 safe (k = 1, P = 0.01 s): --delta-min 0.015" in msg and "delta_min^2 = 20 rad per sample" in msg
    assert noise_warning(cfg, 0.015, 1.0, 0.01) is None and noise_warning(cfg, 0.014, 1.0, 0.01) is not None
    assert noise_warning(cfg, 0.015, 4.0, 0.01) is not None     # a larger gain or a slower controller needs more
    assert noise_warning(SensorConfig(), 1e-3, 1.0, 0.01) is None and noise_warning(cfg, None, 1.0, 0.01) is None
    assert [round_up(v) for v in (0.01414, 0.01, 0.010000000000000002, 3.01e-5)] == [0.015, 0.01, 0.01, 3.1e-5]


@pytest.mark.parametrize("kw, cause", [
    ({"noise": (-1e-3, 0.0)}, "sigma_pos must be >= 0"),
    ({"noise": (0.0, math.nan)}, "finite"),
    ({"encoder_ticks": 0}, "positive whole number"),
    ({"encoder_ticks": 2.5}, "positive whole number"),
    ({"delay": -0.01}, "delay must be >= 0"),
    ({"controller_period": 0.0}, "controller_period must be > 0"),
    ({"seed": -1}, "seed must be a non-negative"),
    ({"wheel_radius": 0}, "wheel_radius must be > 0"),
])
def test_bad_settings_are_refused_in_one_line(kw, cause):
    with pytest.raises(SensorError, match=cause) as err:
        SensorConfig(**kw)
    assert "\n" not in str(err.value)


def test_a_law_that_does_not_measure_the_pose_is_refused():
    class Open:
        measured_roles, command_names, signal_names, n_states = (), ("v", "omega"), ("v", "omega"), 0

    with pytest.raises(SensorError, match="measures x, y, theta"):
        SensedBlock(Open(), SensorConfig(noise=(1e-3, 0.0)), 0.01)


@pytest.mark.parametrize("delay, step, d", [(0.29, 0.01, 29), (0.03, 0.01, 3), (0.07, 0.01, 7), (0.3, 0.1, 3)])
def test_a_delay_that_is_a_whole_number_of_steps_in_decimal_is_taken(delay, step, d):
    # 0.29 / 0.01 is 28.999999999999996 in binary floating point: the count is rounded, not truncated
    # (issue 26: int(d / h) refused a valid delay). The controller period goes through the same rule.
    assert SensorConfig(delay=delay, controller_period=delay).sample_counts(step) == (d, d)
