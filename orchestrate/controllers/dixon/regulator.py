r"""The Dixon-Jiang-Dawson (2000) oscillator-based kinematic regulator, as a controller block.

Control law (13)-(16) on the transformed kinematics (8)/(10), with the commands mapped
back to the robot by (38)::

    u    = u_a - k z                                              (13)
    u_a  = (k w / delta_d^2) J z_d + Omega_1 z_d                  (14)
    z_d' = (delta_d'/delta_d) z_d + (k w / delta_d^2 + w Omega_1) J z_d    (15)
    Omega_1 = k + delta_d'/delta_d + k w^2 / delta_d^2            (16)
    omega = u1,  v = u2 + u1 (x~ sin(theta) - y~ cos(theta))      (38)

Oscillator in polar form. (15) is a rotation plus a radial scaling, so with
``z_d = delta_d [cos(phi), sin(phi)]`` it is exactly ``phi' = k w / delta_d^2 + w Omega_1``
and ``|z_d| = delta_d`` (21) holds to rounding, not merely to integrator tolerance.
The controller state is ``xc = [phi]`` with ``phi(0) = phase0``.

Practical floor ``delta_min`` (the project's own modification; the paper's Remark 4 says only that
measurement errors call for one and cites a different modified controller). ``delta_d`` of (17) is
replaced by

    delta_d(t) = sqrt(alpha0^2 exp(-2 alpha1 t) + delta_min^2),   delta_min >= 0,

``delta_min = 0`` being exactly (17). The Lyapunov result survives unchanged: the proof
(22)-(32) uses only |z_d| = delta_d (21) and the same ratio ``rho = delta_d'/delta_d`` in
(15) and (16), never the form (17)::

    w'   = u^T J^T z = -u_a^T J z_d + u_a^T J z~                  (skew J, z = z_d - z~)
    u_a^T J z_d = (k w/delta_d^2) z_d^T J^T J z_d + Omega_1 z_d^T J z_d = k w |z_d|^2/delta_d^2 = k w
    z~'  = rho z_d + (k w/delta_d^2 + w Omega_1) J z_d - u_a + k z
         = -k z~ + w J u_a                                          (Omega_1 - rho = k + k w^2/delta_d^2)
    V    = w^2/2 + |z~|^2/2  =>  V' = -k w^2 - k|z~|^2 + w (u_a^T J z~ + z~^T J u_a) = -2 k V

so (33) ``V(t) = V(0) exp(-2 k t)`` holds exactly for any positive, differentiable
``delta_d`` for which ``rho = delta_d'/delta_d``. With the floor, ``w, z~ -> 0`` at rate
``k`` and ``z -> z_d`` with ``|z_d| -> delta_min``; ``phi' ~ w`` dies out, so the pose
converges to a fixed point within a ``delta_min``-neighbourhood of the setpoint, see (37):
``|theta~| = |z1| <= |z|`` and ``|(x~, y~)| = sqrt(z2^2 + (w + z1 z2)^2 / 4)``.
In exchange every ``1/delta_d^2`` factor is at most ``1/delta_min^2``: rounding noise in
``w`` (about 1e-16 |setpoint|) is amplified at most by ``k/delta_min^2`` instead of by
``exp(2 alpha1 t)/alpha0^2`` (2e31 at t = 120 s for alpha1 = 0.3, alpha0 = 1). Measured with
the default gains, setpoint (1, 2, 0.5) and delta_min = 0, an rtol 1e-11 integrator of the
closed loop needs 12e3 right-hand-side calls for 70-80 s and 1.7e6 for 90-100 s (the noisy
commands defeat its error control); with the floor it needs ~200 per 10 s throughout.

All ``delta_d`` quantities are evaluated in log space (``ln delta_d^2`` by logaddexp), so
nothing overflows for large ``t`` when ``delta_min > 0``. With ``delta_min = 0`` the law
itself is singular in floating point once ``exp(2 alpha1 t)/alpha0^2`` overflows
(``t > ~354/alpha1`` s; the block then raises OverflowError), and
ill-conditioned long before that.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike

from orchestrate.checks import check_numbers
from orchestrate.docstrings import fill_doc
from orchestrate.errors import ParameterTypeError, WmrCosimError
from orchestrate.controllers.dixon.gains import DixonGains
from orchestrate.controllers.dixon.law import (law_gains, law_gains_rate, law_inputs, law_inputs_rate,
                                               oscillator_vector_rate, phase_rate, phase_step)
from orchestrate.controllers.dixon.radius import (StepError, delta_d, delta_d_rate_ratio,
                                                  delta_d_rate_ratio_derivative, inv_delta_d_sq_integral,
                                                  ln_floor_sq, log_delta_d_sq, oscillator_rate, phase_increment,
                                                  radius_rate_terms, radius_terms, step_terms)
from orchestrate.controllers.dixon.transform import (error_to_zw, error_to_zw_rate, pose_error, to_zw,
                                                     u_to_velocities, u_to_velocities_rate)
from orchestrate.controllers.block import BlockInfo
from orchestrate.controllers.dixon import law as law_module
from orchestrate.controllers.dixon import radius as radius_module

# The regulator's names, the radius module's array functions (their list is kept in radius.py alone)
# and the radius kernels it re-exports (a chosen few, each traced to its consumers by the law-kernel
# tests), then every name of the law, whose list is kept in law.py alone.
__all__ = [
    "SetpointError",
    "MeasurementError",
    "StepError",
    "DixonRegulator",
    *radius_module.ARRAY_FUNCTIONS,
    "aligned_phase",
    "radius_terms",
    "radius_rate_terms",
    *law_module.__all__,
]


#: The parameters the block methods at a point share (:func:`orchestrate.docstrings.fill_doc`).
_POINT_DOC = {"t_measured_xc": """
    t : float
        Time [s].
    measured : ndarray
        The measured pose ``(x, y, theta)`` [m, m, rad].
    xc : ndarray
        The controller state ``[phi]`` [rad].
"""}


class SetpointError(WmrCosimError, ValueError):
    """The setpoint is not three finite numbers ``(x_d, y_d, theta_d)``."""


class MeasurementError(WmrCosimError, ValueError):
    """The measured pose handed to the regulator is not finite (the plant has diverged)."""


# --------------------------------------------------------------------------------------
# The oscillator's start
# --------------------------------------------------------------------------------------
def aligned_phase(pose: ArrayLike, setpoint: ArrayLike) -> float:
    """``atan2(z2, z1)`` at ``pose``: a ``phase0`` that points ``z_d(0)`` along ``z(0)`` (0 if ``z(0) = 0``).

    This minimises ``|z~(0)|`` for a given ``alpha0`` and usually the start-up commands;
    use it as ``DixonGains(..., phase0=aligned_phase(pose0, setpoint))``.

    Parameters
    ----------
    pose : array_like
        Start pose ``(x, y, theta)`` [m, m, rad].
    setpoint : array_like
        ``(x_d, y_d, theta_d)`` [m, m, rad].

    Returns
    -------
    float
        The phase [rad].
    """
    pose = np.asarray(pose, dtype=float)
    z1, z2, _ = to_zw(pose_error(pose, setpoint), pose[..., 2])
    return float(np.arctan2(z2, z1))


# --------------------------------------------------------------------------------------
# The controller block
# --------------------------------------------------------------------------------------
def _check_setpoint(setpoint: Sequence[float]) -> tuple[float, float, float]:
    """``(x_d, y_d, theta_d)`` as three finite floats, else :class:`SetpointError` (a string is refused)."""
    return check_numbers(setpoint, "setpoint (x_d, y_d, theta_d)", n=3, error=SetpointError)  # type: ignore[return-value]


class DixonRegulator(BlockInfo):
    """Kinematic setpoint regulator (13)-(17), (38) as a co-simulation controller block.

    Reads the pose ``(x, y, theta)`` [m, m, rad], commands ``(v, omega)`` [m/s, rad/s].
    Its one state is the oscillator phase ``phi`` [rad] (``z_d = delta_d [cos phi, sin phi]``).
    Two ways to run it: *continuous* (the master integrates ``derivative`` together with
    the plant) or *sampled* (``advance`` propagates ``phi`` exactly over a step with the
    sampled pose held). ``setpoint = (x_d, y_d, theta_d)``; ``theta_d`` is used as given
    (no wrapping, see :mod:`.transform`).

    Signals recorded each step (:attr:`signal_names`): the commands ``v, omega``, then
    ``w, z1, z2`` (5), ``zd1, zd2`` (15), ``delta_d`` (17) and ``V`` (30).

    (33) is a property of the continuous loop. Sampled with held commands, the loop is a
    perturbation of it: on the ideal unicycle with the default gains, |V/(V(0)e^{-2kt}) - 1|
    reaches 4e-2 to 7e-2 at h = 1 ms and 0.6 to 1.8 at h = 10 ms (still converging to the
    delta_min ball); a 7 m start diverges at h = 0.1 s, since ``phi'(0)`` is -105 rad/s there.
    A non-finite measured pose raises :class:`MeasurementError`.

    Parameters
    ----------
    gains : DixonGains, optional
        The law's gains (default ``DixonGains()``).
    setpoint : sequence of float
        ``(x_d, y_d, theta_d)`` [m, m, rad], three finite numbers (:class:`SetpointError` otherwise).
    """

    measured_roles: tuple[str, ...] = ("x", "y", "theta")
    command_names: tuple[str, ...] = ("v", "omega")
    signal_names: tuple[str, ...] = ("v", "omega", "w", "z1", "z2", "zd1", "zd2", "delta_d", "V")
    n_states: int = 1

    def __init__(self, gains: DixonGains | None = None, setpoint: Sequence[float] = (0.0, 0.0, 0.0)):
        self.gains = DixonGains() if gains is None else gains
        if not isinstance(self.gains, DixonGains):
            raise ParameterTypeError(f"gains must be a DixonGains, got {type(self.gains).__name__}")
        self.setpoint = _check_setpoint(setpoint)
        g = self.gains
        self._k, self._a1 = float(g.k), float(g.alpha1)
        self._ln_a0sq = 2.0 * math.log(g.alpha0)
        self._ln_m = ln_floor_sq(g)
        self._xd, self._yd, self._thd = self.setpoint
        self._last: tuple[float, ...] | None = None   # (t, x, y, theta, w, ln dd^2, rho) of the last signals()

    def __repr__(self) -> str:
        return f"DixonRegulator({self.gains!r}, setpoint={self.setpoint!r})"

    def _error(self, t: float, measured) -> tuple[float, float, float]:
        """``(x~, y~, theta)`` from the measured pose; :class:`MeasurementError` if not finite."""
        x, y, th = float(measured[0]), float(measured[1]), float(measured[2])
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(th)):
            raise MeasurementError(f"measured pose is not finite at t={t!r}: (x, y, theta) = ({x!r}, {y!r}, {th!r})")
        return x - self._xd, y - self._yd, th

    # -- block interface ----------------------------------------------------------------
    def initial_state(self) -> np.ndarray:
        """``[phase0]``: the direction of ``z_d(0)`` (15).

        Returns
        -------
        ndarray
            The initial controller state ``[phi(0)]`` [rad].
        """
        return np.array([float(self.gains.phase0)])

    @fill_doc(_POINT_DOC)
    def signals(self, t: float, measured: np.ndarray, xc: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Fill ``out`` (``len(signal_names)``) with the signal row at ``t``; ``out[:2]`` are ``(v, omega)``.

        ``z_d = delta_d [cos(phi), sin(phi)]`` is formed here from the phase, so ``|z_d| = delta_d`` (21)
        holds to rounding; ``z~ = z_d - z`` (12) and ``V`` (30) are the recorded ``V`` column.

        Implements: (12), (21), (30)

        Parameters
        ----------
        %(t_measured_xc)s
        out : ndarray, optional
            The row to fill (``len(signal_names)``); a new one when None.

        Returns
        -------
        ndarray
            ``out``: ``v, omega, w, z1, z2, zd1, zd2, delta_d, V``.
        """
        if out is None:
            out = np.empty(9)
        ex, ey, th = self._error(t, measured)
        et = th - self._thd
        z2, w, lat = error_to_zw(ex, ey, et, math.cos(th), math.sin(th))  # (5)-(6)
        ln_dd2, _, rho = radius_terms(t, self._ln_a0sq, self._a1, self._ln_m)  # (17)
        dd = math.exp(0.5 * ln_dd2)
        phi = float(xc[0])
        zd1, zd2 = dd * math.cos(phi), dd * math.sin(phi)  # (15), |z_d| = delta_d (21)
        k = self._k
        g, om1 = law_gains(k, w, rho, math.exp(-ln_dd2))  # (14), (16)
        u1, u2 = law_inputs(g, om1, zd1, zd2, k, et, z2)  # (13)-(14)
        out[0], out[1] = u_to_velocities(u1, u2, lat)  # (v, omega) (38)
        out[2] = w
        out[3] = et
        out[4] = z2
        out[5] = zd1
        out[6] = zd2
        out[7] = dd
        zt1, zt2 = zd1 - et, zd2 - z2  # z~ = z_d - z (12)
        out[8] = 0.5 * (w * w + zt1 * zt1 + zt2 * zt2)  # (30)
        # the sampled master calls advance() next at the same (t, pose): keep what it needs
        self._last = (t, float(measured[0]), float(measured[1]), th, w, ln_dd2, rho)
        return out

    def _w_and_delta(self, t: float, measured: np.ndarray) -> tuple[float, float, float]:
        last = self._last
        if last is not None and last[0] == t and last[1] == measured[0] and last[2] == measured[1] \
                and last[3] == measured[2]:
            return last[4], last[5], last[6]
        ex, ey, th = self._error(t, measured)
        w = error_to_zw(ex, ey, th - self._thd, math.cos(th), math.sin(th))[1]
        ln_dd2, _, rho = radius_terms(t, self._ln_a0sq, self._a1, self._ln_m)
        return w, ln_dd2, rho

    @fill_doc(_POINT_DOC)
    def derivative(self, t: float, measured: np.ndarray, xc: np.ndarray) -> np.ndarray:
        """``[phi']`` with ``phi' = k w / delta_d^2 + w Omega_1`` (15)-(16) [rad/s] (:func:`~.law.phase_rate`).

        Parameters
        ----------
        %(t_measured_xc)s

        Returns
        -------
        ndarray
            ``[phi']`` [rad/s] (continuous mode).
        """
        w, ln_dd2, rho = self._w_and_delta(t, measured)
        g, om1 = law_gains(self._k, w, rho, math.exp(-ln_dd2))  # (16)
        return np.array([phase_rate(g, om1, w)])

    def advance(self, t: float, h: float, measured: np.ndarray, xc: np.ndarray) -> np.ndarray:
        """``[phi(t + h)]``, integrating ``phi'`` exactly over ``[t, t + h]`` with the pose (so ``w``) held.

        ``Delta phi = w (k h + ln delta_d(t+h) - ln delta_d(t)) + k w (1 + w^2) int dt/delta_d^2``,
        the integral in closed form (see :func:`inv_delta_d_sq_integral`).

        Parameters
        ----------
        t : float
            Start of the step [s].
        h : float
            Step [s], ``>= 0`` (:class:`StepError` otherwise).
        measured : ndarray
            The pose ``(x, y, theta)`` sampled at ``t`` and held [m, m, rad].
        xc : ndarray
            ``[phi(t)]`` [rad].

        Returns
        -------
        ndarray
            ``[phi(t + h)]`` [rad] (sampled mode).
        """
        if not h >= 0.0:
            raise StepError(f"advance needs a step h >= 0, got {h!r}")
        w, ln_dd2, _ = self._w_and_delta(t, measured)
        if w == 0.0:
            return np.array([float(xc[0])])
        d_ln_dd2, ln_int = step_terms(ln_dd2, h, 2.0 * self._a1, self._ln_m)
        return np.array([float(xc[0]) + phase_step(self._k, w, h, d_ln_dd2, math.exp(ln_int))])

    # -- for backstepping (torque-level control needs d/dt of the kinematic commands) ----
    @fill_doc(_POINT_DOC)
    def command_derivative(self, t: float, measured: np.ndarray, xc: np.ndarray,
                           measured_rate: np.ndarray) -> np.ndarray:
        """``[v_c', omega_c']`` [m/s^2, rad/s^2]: time derivative of the commands (38).

        ``measured_rate = (x', y', theta')`` is the pose rate (it need not satisfy the
        rolling constraint); ``phi`` is taken to evolve by :meth:`derivative` (continuous mode).

        Parameters
        ----------
        %(t_measured_xc)s
        measured_rate : ndarray
            The pose rate ``(x', y', theta')`` [m/s, m/s, rad/s].

        Returns
        -------
        ndarray
            ``[v_c', omega_c']`` [m/s^2, rad/s^2].
        """
        ex, ey, th = self._error(t, measured)
        xr, yr, thr = float(measured_rate[0]), float(measured_rate[1]), float(measured_rate[2])
        et = th - self._thd
        c, s = math.cos(th), math.sin(th)
        k = self._k
        # transformed state (5)-(6) and its rate
        z2, w, lat = error_to_zw(ex, ey, et, c, s)
        z2r, wr, latr = error_to_zw_rate(xr, yr, thr, et, z2, lat, c, s)
        # delta_d (17), rho = delta_d'/delta_d and rho'
        ln_dd2, sig, rho = radius_terms(t, self._ln_a0sq, self._a1, self._ln_m)
        rhor = radius_rate_terms(self._a1, self._ln_m, ln_dd2, sig)[0]
        inv_dd2 = math.exp(-ln_dd2)
        # oscillator (15) and the law (13)-(16) with their rates
        dd = math.exp(0.5 * ln_dd2)
        phi = float(xc[0])
        zd1, zd2 = dd * math.cos(phi), dd * math.sin(phi)
        g, om1 = law_gains(k, w, rho, inv_dd2)
        gr, om1r = law_gains_rate(k, w, rho, inv_dd2, g, wr, rhor)
        phir = phase_rate(g, om1, w)
        zd1r, zd2r = oscillator_vector_rate(rho, phir, zd1, zd2)
        u1 = law_inputs(g, om1, zd1, zd2, k, et, z2)[0]
        u1r, u2r = law_inputs_rate(g, gr, om1, om1r, zd1, zd2, zd1r, zd2r, k, thr, z2r)
        return np.array(u_to_velocities_rate(u1, u1r, u2r, lat, latr))  # d/dt of (38)
