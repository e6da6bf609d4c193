"""The change of variables (5)-(9), (37)-(38) of Dixon, Jiang, Dawson (2000)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from orchestrate.controllers import from_zw, input_map, inverse_input_map, pose_error, to_zw

RNG_SEED = 20000


def _random_errors(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Pose errors with |x~|, |y~| ~ a few m and |theta~| up to 3 pi, plus arbitrary headings."""
    err = np.column_stack([rng.normal(0, 3, n), rng.normal(0, 3, n), rng.uniform(-3 * np.pi, 3 * np.pi, n)])
    theta_d = rng.uniform(-10, 10, n)  # the setpoint heading is whatever the user gives
    return err, err[:, 2] + theta_d


def _T(err: np.ndarray, theta: float) -> np.ndarray:
    """The matrix T of (6), written out."""
    et, c, s = err[2], np.cos(theta), np.sin(theta)
    return np.array([[0, 0, 1], [c, s, 0], [-et * c + 2 * s, -et * s - 2 * c, 0]])


def _T_inv(z1: float, theta: float) -> np.ndarray:
    """The matrix of (37), written out."""
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[0, 0.5 * (z1 * s + 2 * c), 0.5 * s], [0, -0.5 * (z1 * c - 2 * s), -0.5 * c], [1, 0, 0]])


def test_pose_error_does_not_wrap_heading():
    e = pose_error([1.0, 2.0, 7.0], [0.5, -1.0, -6.0])
    np.testing.assert_array_equal(e, [0.5, 3.0, 13.0])


def test_to_zw_is_T_of_eq6_and_37_inverts_it():
    rng = np.random.default_rng(RNG_SEED)
    err, theta = _random_errors(500, rng)
    z1, z2, w = to_zw(err, theta)
    for i in range(0, 500, 25):  # against the matrices written out from the paper
        # entries are at most ~ |theta~| |x~| ~ 100, so rounding is ~1e-13
        np.testing.assert_allclose([z1[i], z2[i], w[i]], _T(err[i], theta[i]) @ err[i], rtol=0, atol=1e-12)
        np.testing.assert_allclose(_T_inv(z1[i], theta[i]) @ _T(err[i], theta[i]), np.eye(3), rtol=0, atol=1e-12)
    back = from_zw(z1, z2, w, theta)
    np.testing.assert_allclose(back, err, rtol=0, atol=1e-11)
    np.testing.assert_array_equal(back[:, 2], err[:, 2])  # theta~ = z1 exactly, never wrapped


def test_input_map_and_its_inverse_38():
    rng = np.random.default_rng(RNG_SEED + 1)
    err, theta = _random_errors(500, rng)
    v, omega = rng.normal(0, 2, 500), rng.normal(0, 3, 500)
    u1, u2 = input_map(v, omega, err, theta)
    np.testing.assert_array_equal(u1, omega)
    lat = err[:, 0] * np.sin(theta) - err[:, 1] * np.cos(theta)
    np.testing.assert_allclose(u2, v - omega * lat, rtol=0, atol=1e-12)
    v2, omega2 = inverse_input_map(u1, u2, err, theta)
    np.testing.assert_allclose(v2, v, rtol=0, atol=1e-11)  # |omega lat| <~ 50: rounding ~1e-14
    np.testing.assert_array_equal(omega2, omega)


def test_functions_broadcast_scalars_and_arrays():
    err = np.array([[1.0, 2.0, 0.5], [-1.0, 0.0, 3.0]])
    z1, z2, w = to_zw(err, 0.3)
    assert z1.shape == z2.shape == w.shape == (2,)
    z1s, z2s, ws = to_zw(err[1], 0.3)
    assert np.ndim(ws) == 0 and ws == w[1]
    grid = to_zw(err[None, :, :], np.array([[0.1], [0.2], [0.3]]))[2]
    assert grid.shape == (3, 2)
    assert from_zw(1.0, 2.0, 3.0, np.zeros(4)).shape == (4, 3)
    v, om = inverse_input_map(1.0, 2.0, err, 0.0)
    assert v.shape == om.shape == (2,)


def test_transformed_kinematics_eq8_along_random_unicycle_trajectory():
    """w' = u1 z2 - u2 z1 and z' = u (8) with u from (9), along a unicycle (1)-(4) trajectory.

    The derivatives are 4th-order central differences of z(t), w(t) computed from the
    dense output; nothing of (8) is used to produce the trajectory.
    """
    rng = np.random.default_rng(RNG_SEED + 2)
    amp, freq, ph = rng.normal(0, 1, (2, 4)), rng.uniform(0.2, 2.0, (2, 4)), rng.uniform(0, 2 * np.pi, (2, 4))

    def vel(t):
        return np.sum(amp * np.sin(freq * np.asarray(t)[..., None, None] + ph), axis=-1)  # (..., 2)

    def unicycle(t, q):
        v, om = vel(t)
        return [v * np.cos(q[2]), v * np.sin(q[2]), om]

    setpoint = np.array([0.7, -1.3, 2.0])
    sol = solve_ivp(unicycle, (0, 20), [-1.0, 2.0, -4.0], method="DOP853", rtol=1e-13, atol=1e-13,
                    dense_output=True)
    h = 1e-3
    ts = np.linspace(0.1, 19.9, 400)

    def zw(t):
        q = sol.sol(t).T
        return np.stack(to_zw(pose_error(q, setpoint), q[:, 2]), axis=-1)

    fd = (-zw(ts + 2 * h) + 8 * zw(ts + h) - 8 * zw(ts - h) + zw(ts - 2 * h)) / (12 * h)
    q = sol.sol(ts).T
    z1, z2, w = to_zw(pose_error(q, setpoint), q[:, 2])
    v, om = vel(ts).T
    u1, u2 = input_map(v, om, pose_error(q, setpoint), q[:, 2])
    scale = np.abs(fd).max()
    # dense-output error ~1e-12 / h -> ~1e-9 (measured 1e-9 of scale 125); truncation h^4 f^(5)/30 is smaller
    np.testing.assert_allclose(fd[:, 0], u1, rtol=0, atol=1e-8 * scale)
    np.testing.assert_allclose(fd[:, 1], u2, rtol=0, atol=1e-8 * scale)
    np.testing.assert_allclose(fd[:, 2], u1 * z2 - u2 * z1, rtol=0, atol=1e-8 * scale)
    assert np.abs(q[:, 2] - setpoint[2]).max() > np.pi  # the trajectory visits |theta~| > pi


@pytest.mark.parametrize("theta_err", [np.pi, -np.pi, 2.5 * np.pi])
def test_large_heading_errors_are_distinct_points(theta_err):
    """theta~ and theta~ + 2 pi map to different (z, w): w is polynomial in theta~."""
    e = np.array([0.5, -0.3, theta_err])
    a = np.array(to_zw(e, 1.0 + theta_err))
    b = np.array(to_zw(e + [0, 0, 2 * np.pi], 1.0 + theta_err))
    assert abs(a[0] - b[0]) == pytest.approx(2 * np.pi)
    assert abs(a[2] - b[2]) > 0.1
