"""Dixon-Jiang-Dawson (2000) change of variables: pose error <-> (z, w), velocities <-> u.

All functions are numpy-friendly: scalars or arrays, broadcast against each other.
A pose or pose error is an array whose last axis is ``(x, y, theta)`` [m, m, rad];
``theta`` is always the robot's *actual* heading [rad] (the matrix T of (6) depends on it).

The heading error is never wrapped: ``w`` is a polynomial in ``theta_tilde``, so
``theta_tilde`` and ``theta_tilde + 2 pi`` are different points of the (z, w) space and
the regulator steers ``theta`` to exactly the ``theta_d`` the user gave.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["pose_error", "to_zw", "from_zw", "input_map", "inverse_input_map"]


def pose_error(pose: ArrayLike, setpoint: ArrayLike) -> NDArray[np.float64]:
    """Setpoint error ``[x~, y~, theta~] = [x - x_d, y - y_d, theta - theta_d]`` (7), no wrapping."""
    return np.asarray(pose, dtype=float) - np.asarray(setpoint, dtype=float)


def to_zw(error: ArrayLike, theta: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
    """``(z1, z2, w) = T(theta, theta~) [x~, y~, theta~]`` of (5)-(6).

    ``z1 = theta~``, ``z2 = x~ cos(theta) + y~ sin(theta)``,
    ``w = (-theta~ cos(theta) + 2 sin(theta)) x~ + (-theta~ sin(theta) - 2 cos(theta)) y~``.
    """
    e = np.asarray(error, dtype=float)
    ex, ey, et = e[..., 0], e[..., 1], e[..., 2]
    c, s = np.cos(theta), np.sin(theta)
    z2 = ex * c + ey * s
    w = (-et * c + 2.0 * s) * ex + (-et * s - 2.0 * c) * ey
    z1 = et + np.zeros_like(z2)  # broadcast z1 to the common shape
    return z1, z2, w


def from_zw(z1: ArrayLike, z2: ArrayLike, w: ArrayLike, theta: ArrayLike) -> NDArray[np.float64]:
    """Inverse transformation (37): ``[x~, y~, theta~]`` (last axis) from ``(z1, z2, w)`` and ``theta``.

    ``x~ = (z1 sin(theta) + 2 cos(theta)) z2 / 2 + w sin(theta) / 2``,
    ``y~ = -(z1 cos(theta) - 2 sin(theta)) z2 / 2 - w cos(theta) / 2``, ``theta~ = z1``.
    """
    z1, z2, w, theta = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (z1, z2, w, theta)))
    c, s = np.cos(theta), np.sin(theta)
    ex = 0.5 * (z1 * s + 2.0 * c) * z2 + 0.5 * s * w
    ey = -0.5 * (z1 * c - 2.0 * s) * z2 - 0.5 * c * w
    return np.stack([ex, ey, z1], axis=-1)


def _lateral(error: ArrayLike, theta: ArrayLike) -> NDArray:
    """``x~ sin(theta) - y~ cos(theta)``, the term of (9) and (38)."""
    e = np.asarray(error, dtype=float)
    return e[..., 0] * np.sin(theta) - e[..., 1] * np.cos(theta)


def input_map(v: ArrayLike, omega: ArrayLike, error: ArrayLike, theta: ArrayLike) -> tuple[NDArray, NDArray]:
    """Transformed input (9): ``u1 = omega``, ``u2 = v - omega (x~ sin(theta) - y~ cos(theta))``.

    ``v`` [m/s] is the linear, ``omega`` [rad/s] the angular velocity of the robot.
    """
    lat = _lateral(error, theta)
    omega = np.asarray(omega, dtype=float)
    u1 = omega + np.zeros_like(lat)
    u2 = np.asarray(v, dtype=float) - omega * lat
    return u1, u2


def inverse_input_map(u1: ArrayLike, u2: ArrayLike, error: ArrayLike, theta: ArrayLike) -> tuple[NDArray, NDArray]:
    """Inverse input map (38): ``omega = u1``, ``v = u2 + u1 (x~ sin(theta) - y~ cos(theta))``."""
    lat = _lateral(error, theta)
    u1 = np.asarray(u1, dtype=float)
    v = np.asarray(u2, dtype=float) + u1 * lat
    omega = u1 + np.zeros_like(v)
    return v, omega
