"""Dixon-Jiang-Dawson (2000) change of variables: pose error <-> (z, w), velocities <-> u.

Two levels, one implementation of each equation:

* **Kernels** (:func:`error_to_zw`, :func:`error_to_zw_rate`, :func:`zw_to_error`,
  :func:`velocities_to_u`, :func:`u_to_velocities`, :func:`u_to_velocities_rate`): plain
  arithmetic (``+ - *``) on already computed ``cos(theta)``, ``sin(theta)``, so they take
  Python floats (the controllers' per-step path: :class:`~.regulator.DixonRegulator`,
  the backstepping laws) or NumPy arrays (broadcast against each other) and give the same
  bits for the same numbers. Their order of operations is the one the records were made
  with; the C kernel of :mod:`.compiled` and ``WMR.Control.DixonRegulator`` transcribe it.
* **Array functions** (:func:`pose_error`, :func:`to_zw`, :func:`from_zw`,
  :func:`input_map`, :func:`inverse_input_map`): take a pose or pose error whose last axis
  is ``(x, y, theta)`` [m, m, rad], evaluate the trigonometry with NumPy and call the kernels.

``theta`` is always the robot's *actual* heading [rad] (the matrix T of (6) depends on it).
The heading error is never wrapped: ``w`` is a polynomial in ``theta_tilde``, so
``theta_tilde`` and ``theta_tilde + 2 pi`` are different points of the (z, w) space and
the regulator steers ``theta`` to exactly the ``theta_d`` the user gave.
"""

from __future__ import annotations

from typing import Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "pose_error", "to_zw", "from_zw", "input_map", "inverse_input_map",
    "error_to_zw", "error_to_zw_rate", "zw_to_error", "velocities_to_u", "u_to_velocities",
    "u_to_velocities_rate",
]

#: A float or a float array: what the kernels take and return.
Real = Union[float, NDArray[np.float64]]


# --------------------------------------------------------------------------------------
# Kernels: + - * only, floats or arrays
# --------------------------------------------------------------------------------------
def error_to_zw(ex: Real, ey: Real, et: Real, c: Real, s: Real) -> tuple[Real, Real, Real]:
    """Transformed state (5)-(6) of a pose error, and the lateral term of (9) and (38).

    Implements: (5), (6)

    Parameters
    ----------
    ex, ey : position error ``x~ = x - x_d``, ``y~ = y - y_d`` (7) [m].
    et : heading error ``theta~ = theta - theta_d`` (7) [rad], ``= z1``.
    c, s : ``cos(theta)``, ``sin(theta)`` of the actual heading.

    Returns
    -------
    z2 : ``x~ cos(theta) + y~ sin(theta)`` [m] (second row of T (6)).
    w : ``2 lat - theta~ z2`` [m], which is the third row of T,
        ``(-theta~ cos(theta) + 2 sin(theta)) x~ + (-theta~ sin(theta) - 2 cos(theta)) y~``.
    lat : ``x~ sin(theta) - y~ cos(theta)`` [m], the term of (9) and (38).
    """
    z2 = ex * c + ey * s
    lat = ex * s - ey * c
    w = 2.0 * lat - et * z2
    return z2, w, lat


def error_to_zw_rate(xr: Real, yr: Real, thr: Real, et: Real, z2: Real, lat: Real,
                     c: Real, s: Real) -> tuple[Real, Real, Real]:
    """Time derivative of (5)-(6) along a pose rate (the setpoint is constant).

    Along a rate that obeys (1)-(4) this is the transformed kinematics (8).

    Implements: (8)

    Parameters
    ----------
    xr, yr, thr : pose rate ``(x', y', theta')`` [m/s, m/s, rad/s] (need not obey (1)-(4)).
    et, z2, lat : ``theta~``, ``z2`` and ``lat`` of :func:`error_to_zw` at the same pose.
    c, s : ``cos(theta)``, ``sin(theta)``.

    Returns
    -------
    z2_rate, w_rate, lat_rate : ``z2'``, ``w'``, ``lat'``; ``z1' = theta'``.
    """
    z2r = xr * c + yr * s - thr * lat  # d/dt(x~ c + y~ s)
    latr = xr * s - yr * c + thr * z2  # d/dt(x~ s - y~ c)
    wr = 2.0 * latr - thr * z2 - et * z2r
    return z2r, wr, latr


def zw_to_error(z1: Real, z2: Real, w: Real, c: Real, s: Real) -> tuple[Real, Real]:
    """Inverse transformation (37): position error from ``(z1, z2, w)``; ``theta~ = z1``.

    Implements: (37)

    Parameters
    ----------
    z1, z2, w : transformed state (5) [rad, m, m].
    c, s : ``cos(theta)``, ``sin(theta)`` of the actual heading.

    Returns
    -------
    ex, ey : ``x~ = (z1 sin(theta) + 2 cos(theta)) z2 / 2 + w sin(theta) / 2``,
        ``y~ = -(z1 cos(theta) - 2 sin(theta)) z2 / 2 - w cos(theta) / 2`` [m].
    """
    ex = 0.5 * (z1 * s + 2.0 * c) * z2 + 0.5 * s * w
    ey = -0.5 * (z1 * c - 2.0 * s) * z2 - 0.5 * c * w
    return ex, ey


def velocities_to_u(v: Real, omega: Real, lat: Real) -> tuple[Real, Real]:
    """Transformed input (9): ``u1 = omega``, ``u2 = v - omega lat``.

    Implements: (9)

    Parameters
    ----------
    v, omega : linear [m/s] and angular [rad/s] velocity of the robot.
    lat : ``x~ sin(theta) - y~ cos(theta)`` [m] (:func:`error_to_zw`).

    Returns
    -------
    u1, u2 : ``u = [u1, u2]`` [rad/s, m/s] of (8)-(10).
    """
    return omega, v - omega * lat


def u_to_velocities(u1: Real, u2: Real, lat: Real) -> tuple[Real, Real]:
    """Inverse input map (38): ``v = u2 + u1 lat``, ``omega = u1``.

    Implements: (38)

    Parameters
    ----------
    u1, u2 : transformed input [rad/s, m/s] (the law (13)).
    lat : ``x~ sin(theta) - y~ cos(theta)`` [m] (:func:`error_to_zw`).

    Returns
    -------
    v, omega : velocity commands [m/s, rad/s].
    """
    return u2 + u1 * lat, u1


def u_to_velocities_rate(u1: Real, u1_rate: Real, u2_rate: Real, lat: Real, lat_rate: Real) -> tuple[Real, Real]:
    """Time derivative of (38): ``v' = u2' + u1' lat + u1 lat'``, ``omega' = u1'``.

    Parameters
    ----------
    u1, u1_rate, u2_rate : ``u1`` and the rates of ``u1, u2``.
    lat, lat_rate : the lateral term and its rate (:func:`error_to_zw_rate`).

    Returns
    -------
    v_rate, omega_rate : [m/s^2, rad/s^2].
    """
    return u2_rate + u1_rate * lat + u1 * lat_rate, u1_rate


# --------------------------------------------------------------------------------------
# Array functions: poses and pose errors with (x, y, theta) on the last axis
# --------------------------------------------------------------------------------------
def pose_error(pose: ArrayLike, setpoint: ArrayLike) -> NDArray[np.float64]:
    """Setpoint error ``[x~, y~, theta~] = [x - x_d, y - y_d, theta - theta_d]`` (7), no wrapping.

    Implements: (7)

    Parameters
    ----------
    pose, setpoint : ``(..., 3)`` arrays ``(x, y, theta)`` [m, m, rad], broadcast.

    Returns
    -------
    ``(..., 3)`` array of the error.
    """
    return np.asarray(pose, dtype=float) - np.asarray(setpoint, dtype=float)


def to_zw(error: ArrayLike, theta: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
    """``(z1, z2, w) = T(theta, theta~) [x~, y~, theta~]`` of (5)-(6) (:func:`error_to_zw`).

    Parameters
    ----------
    error : ``(..., 3)`` pose error ``(x~, y~, theta~)`` (7).
    theta : actual heading [rad], broadcast against ``error[..., 0]``.

    Returns
    -------
    z1, z2, w : arrays of the common shape; ``z1 = theta~``.
    """
    e = np.asarray(error, dtype=float)
    ex, ey, et = e[..., 0], e[..., 1], e[..., 2]
    z2, w, _ = error_to_zw(ex, ey, et, np.cos(theta), np.sin(theta))
    z1 = et + np.zeros_like(z2)  # broadcast z1 to the common shape
    return z1, z2, w


def from_zw(z1: ArrayLike, z2: ArrayLike, w: ArrayLike, theta: ArrayLike) -> NDArray[np.float64]:
    """Inverse transformation (37) (:func:`zw_to_error`): ``[x~, y~, theta~]`` on the last axis.

    Parameters
    ----------
    z1, z2, w : transformed state (5), broadcast against each other and ``theta``.
    theta : actual heading [rad].

    Returns
    -------
    ``(..., 3)`` array ``(x~, y~, theta~)``, ``theta~ = z1``.
    """
    z1, z2, w, theta = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (z1, z2, w, theta)))
    ex, ey = zw_to_error(z1, z2, w, np.cos(theta), np.sin(theta))
    return np.stack([ex, ey, z1], axis=-1)


def _lateral(error: ArrayLike, theta: ArrayLike) -> NDArray:
    """``x~ sin(theta) - y~ cos(theta)``, the term of (9) and (38) (from :func:`error_to_zw`)."""
    e = np.asarray(error, dtype=float)
    return error_to_zw(e[..., 0], e[..., 1], 0.0, np.cos(theta), np.sin(theta))[2]


def input_map(v: ArrayLike, omega: ArrayLike, error: ArrayLike, theta: ArrayLike) -> tuple[NDArray, NDArray]:
    """Transformed input (9) (:func:`velocities_to_u`) from velocities and the pose error.

    Parameters
    ----------
    v, omega : linear [m/s] and angular [rad/s] velocity of the robot.
    error : ``(..., 3)`` pose error (7).
    theta : actual heading [rad].

    Returns
    -------
    u1, u2 : arrays of the common shape, ``u1 = omega``, ``u2 = v - omega (x~ sin(theta) - y~ cos(theta))``.
    """
    lat = _lateral(error, theta)
    u1, u2 = velocities_to_u(np.asarray(v, dtype=float), np.asarray(omega, dtype=float), lat)
    return u1 + np.zeros_like(lat), u2


def inverse_input_map(u1: ArrayLike, u2: ArrayLike, error: ArrayLike, theta: ArrayLike) -> tuple[NDArray, NDArray]:
    """Inverse input map (38) (:func:`u_to_velocities`) from ``u`` and the pose error.

    Parameters
    ----------
    u1, u2 : transformed input [rad/s, m/s].
    error : ``(..., 3)`` pose error (7).
    theta : actual heading [rad].

    Returns
    -------
    v, omega : arrays of the common shape, ``omega = u1``, ``v = u2 + u1 (x~ sin(theta) - y~ cos(theta))``.
    """
    lat = _lateral(error, theta)
    v, omega = u_to_velocities(np.asarray(u1, dtype=float), np.asarray(u2, dtype=float), lat)
    return v, omega + np.zeros_like(v)
