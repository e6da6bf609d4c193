r"""Torque-level regulator: backstepping of the Dixon-Jiang-Dawson (2000) kinematic law (Remark 5).

Plant: the rigid-body robot of :mod:`.dynamics`, ``M v' + V_m(v) v + F(v) = B tau`` with
``v = [v, omega]``, ``tau = [tau_R, tau_L]``, and the kinematics (1)-(4) ``q' = S(q) v``.
The kinematic regulator (13)-(17) of :mod:`.dixon` is differentiable, so its velocity
command becomes the reference of a velocity-error loop. Derivation, step by step:

1. Input map (9) as a matrix. With ``rho = x~ sin(theta) - y~ cos(theta)``::

       u = Pi v,   Pi = [[0, 1], [1, -rho]]  (symmetric, det -1),   Pi^-1 = [[rho, 1], [1, 0]]   (38)

2. Kinematic command. ``u_d = u_a - k z`` (13)-(16) and ``v_c = Pi^-1 u_d`` (38): ``v_c = (v_c,
   omega_c)`` is exactly what :class:`~.dixon.DixonRegulator` commands. Velocity error
   ``eta = v_c - v``, so ``u = Pi v = u_d - Pi eta``.

3. Kinematic error system with ``eta``. Repeating (22)-(27) with ``u = u_d - Pi eta``
   (the oscillator (15) depends on ``w`` only, not on ``u``)::

       w'  = -k w + u_a^T J z~ - (Pi eta)^T J^T z                         (23) + perturbation
       z~' = -k z~ + w J u_a + Pi eta                                      (27) + perturbation
       V   = w^2/2 + |z~|^2/2                                              (30)
       V'  = -2 k V + eta^T Pi^T (z~ - w J^T z)                            (32) + cross term

4. Velocity-error dynamics (``M`` constant)::

       M eta' = M v_c' - M v' = M v_c' + V_m(v) v + F(v) - B tau

5. The law (``K_a`` symmetric positive definite, here diagonal ``diag(KA1, KA2)``)::

       B tau = M v_c' + V_m(v) v + F(v) + K_a eta + Pi^T (z~ - w J^T z)
       =>  M eta' = -K_a eta - Pi^T (z~ - w J^T z)

   and ``tau = B^-1 (...)`` (``B`` is invertible). ``V_m(v) v`` is cancelled with the
   *measured* ``v``, so no skew-symmetry argument is needed.

6. Lyapunov function ``V2 = V + eta^T M eta / 2``::

       V2' = -2 k V + eta^T Pi^T q - eta^T K_a eta - eta^T Pi^T q = -2 k V - eta^T K_a eta,
       q = z~ - w J^T z,

   so ``V2' <= -2 c V2`` with ``c = min(k, lambda)``, ``lambda = lambda_min(M^-1 K_a)``
   (``= min(KA1/m, KA2/I)`` for diagonal matrices, ``>= lambda_min(K_a)/lambda_max(M)``):
   ``V2(t) <= V2(0) exp(-2 c t)``. With ``K_a = k M`` (the default) ``V2' = -2 k V2``
   exactly, the analogue of (33). ``w, z~, eta`` then decay like ``exp(-c t)`` and the
   pose like ``exp(-alpha1 t)`` as in (39), provided the gain conditions below hold.

7. ``v_c'`` without acceleration measurements. ``v_c = v_c(t, x, y, theta, phi)`` with
   the oscillator phase ``phi`` (``z_d = delta_d [cos phi, sin phi]``), so::

       v_c' = d_t v_c + d_q v_c S(q) v + d_phi v_c phi'(t, w)

   The pose rate ``S(q) v`` (1) uses the *measured* velocity and ``phi'`` (15) depends on
   ``t`` and the pose only: ``v_c'`` is a function of ``t``, the measured state ``(q, v)`` and
   ``phi``, and ``v'`` (which needs ``tau``) never enters. It is computed in closed form by
   :meth:`DixonRegulator.command_derivative` and, independently, by CasADi forward-mode
   automatic differentiation of (13)-(16), (38) in the test oracle ``KinematicCommandAD``
   (``tests/ad_oracles.py``).

Gain conditions. With ``c = min(k, lambda)`` the terms (18) obey (36) with ``k -> c``: the
kinematic command stays bounded for ``c > alpha1`` (29). ``v_c'`` contains
``(k w / delta_d^2)^2 |z_d| ~ exp(-(2c - 3 alpha1) t)``, so with ``delta_min = 0`` the
*torque* stays bounded only if ``c > 1.5 alpha1`` (a :class:`GainWarning` is issued
otherwise; a previous attempt saw the torques grow for ``k < 1.5 alpha1``). With the floor
``delta_min > 0`` of Remark 4 every ``1/delta_d`` is at most ``1/delta_min`` and the
Lyapunov identity of step 6 is unchanged (it never uses the form of ``delta_d``).

Start-up torque. The robot starts at rest, so ``eta(0) = v_c(0)`` and ``K_a eta(0)`` plus
``M v_c'(0)`` set the initial torques; they grow with ``K_a`` and with the kinematic commands
(so with ``k``, see :class:`~.gains.DixonGains`). Measured on the Pioneer-sized RigidBody plant
from the default scenario's start (-1, -1, pi/2), default gains, h = 10 ms: peak
``|tau| = 0.166 N.m`` with ``K_a = k M`` (0.24, 0.79, 2.95 N.m with ``K_a = 1, 5, 20 M``, the
peak then at t = 0); with ``k = 3, alpha0 = 1, alpha1 = 1``: 5.8 N.m.
``benchmarks/bench_backstepping.py`` prints these figures.

Torque saturation (``tau_max``, default ``None`` = none). If ``max |tau_i| > tau_max`` the
torque vector is scaled down by ``tau_max / max |tau_i|`` (so ``B tau`` keeps its
direction). While saturated, ``V2' = -2 k V - eta^T K_a eta + eta^T B (tau - tau_applied)``:
the last term can be positive, so the decrease of ``V2`` and the exponential guarantee no
longer hold; they resume, from the ``V2`` reached, once the torques are back inside the
limit. Nothing guarantees that they come back (a saturated run may fail to converge). On the
default scenario (unsaturated peak 0.166 N.m) limits of 0.1, 0.05, 0.02 N.m are active for
0.8, 2.8, 10.7 s and the runs still end at the ``delta_min`` floor.

Modes. *Continuous*: the master integrates ``phi' = derivative(...)`` with the plant, and the
law above holds exactly. *Sampled*: ``tau`` is held over ``[t, t + h)`` and ``advance``
propagates ``phi`` in closed form with the sampled pose held (:meth:`DixonRegulator.advance`);
the Lyapunov identity then holds only up to ``O(h)``.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import fields
from typing import Any, Mapping, Sequence

import numpy as np

from orchestrate.checks import check_number, is_number
from orchestrate.errors import ParameterTypeError, unknown_key_message
from orchestrate.controllers.dixon.regulator import DixonRegulator, MeasurementError
from orchestrate.controllers.dixon.transform import error_to_zw
from orchestrate.controllers.dynamic.dynamics import MODEL_PARAMETERS, DynamicModel
from orchestrate.controllers.dixon.gains import DixonGains, GainError, GainWarning
from orchestrate.controllers.block import BlockInfo

__all__ = [
    "BacksteppingError",
    "BacksteppingController",
    "make_backstepping",
    "velocity_error_rate",
    "positive_vector",
]


class BacksteppingError(GainError):
    """A backstepping parameter (``ka``, ``tau_max``, a model override, the plant) is unusable."""


def positive_vector(value: Any, name: str) -> np.ndarray:
    """A gain vector ``[KA1, KA2]`` from one or two positive finite numbers.

    Parameters
    ----------
    value : float or sequence of float
        One number (used for both) or two.
    name : str
        The parameter's name, for the message.

    Returns
    -------
    ndarray
        ``[KA1, KA2]``; :class:`BacksteppingError` if ``value`` is not one or two positive finite numbers.
    """
    vals = [value, value] if is_number(value) else value
    try:
        arr = np.array([float(v) for v in vals])
    except (TypeError, ValueError):
        raise BacksteppingError(f"{name} must be one or two positive numbers [KA1, KA2], got {value!r}") from None
    if arr.shape != (2,) or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise BacksteppingError(f"{name} must be one or two positive finite numbers [KA1, KA2], got {value!r}")
    return arr


def velocity_error_rate(model: DynamicModel, ka: Sequence[float]) -> float:
    """``lambda = lambda_min(M^-1 K_a) = min(KA1/m, KA2/I)`` [1/s]: ``eta^T K_a eta >= lambda eta^T M eta``."""
    ka = np.asarray(ka, dtype=float)
    return float(min(ka[0] / model.m, ka[1] / model.I))


class BacksteppingController(BlockInfo):
    """Wheel-torque regulator of the module docstring as a co-simulation controller block.

    Implements: Remark 5

    Parameters
    ----------
    gains : the kinematic gains (13)-(17) (:class:`DixonGains`; ``delta_min = 0`` is the pure law).
    model : the controller's :class:`DynamicModel` (build it with :meth:`DynamicModel.from_plant`).
    setpoint : ``(x_d, y_d, theta_d)`` [m, m, rad].
    ka : ``K_a = diag(KA1, KA2)`` [N.s/m, N.m.s/rad], or one number for both; ``None``:
        ``K_a = k M`` (then ``V2(t) = V2(0) exp(-2 k t)`` exactly).
    tau_max : optional wheel-torque limit [N.m] (see the module docstring: voids the guarantee
        while active).

    Reads ``(x, y, theta, v, omega)``, commands ``(tau_R, tau_L)``; one state, the oscillator
    phase ``phi`` [rad]. Recorded signals: ``tau_R, tau_L`` [N.m], ``eta1`` [m/s], ``eta2``
    [rad/s], ``V2``, then the kinematic ``w, z1, z2, zd1, zd2, delta_d, V`` (30), the velocity
    commands ``v_c, omega_c`` (38), their rates ``v_c_dot, omega_c_dot`` and ``tau_scale``
    (1, or the saturation factor ``< 1``).
    """

    measured_roles: tuple[str, ...] = ("x", "y", "theta", "v", "omega")
    command_names: tuple[str, ...] = ("tau_R", "tau_L")
    signal_names: tuple[str, ...] = ("tau_R", "tau_L", "eta1", "eta2", "V2", "w", "z1", "z2", "zd1", "zd2",
                                     "delta_d", "V", "v_c", "omega_c", "v_c_dot", "omega_c_dot", "tau_scale")
    n_states: int = 1

    def __init__(self, gains: DixonGains | None, model: DynamicModel, setpoint: Sequence[float] = (0.0, 0.0, 0.0),
                 ka: Sequence[float] | float | None = None, tau_max: float | None = None):
        self.gains = DixonGains() if gains is None else gains
        if not isinstance(self.gains, DixonGains):
            raise ParameterTypeError(f"gains must be a DixonGains, got {type(self.gains).__name__}")
        if not isinstance(model, DynamicModel):
            raise ParameterTypeError(f"model must be a DynamicModel, got {type(model).__name__}")
        self.model = model
        self.kinematic = DixonRegulator(self.gains, setpoint)
        self.setpoint = self.kinematic.setpoint
        k = float(self.gains.k)
        self.ka = np.array([k * model.m, k * model.I]) if ka is None else positive_vector(ka, "ka")
        if tau_max is not None:
            tau_max = check_number(tau_max, "tau_max", low=0, low_open=True,
                                   error=BacksteppingError)
        self.tau_max = tau_max
        self.rate = min(k, velocity_error_rate(model, self.ka))  # c of V2' <= -2 c V2
        if self.rate <= 1.5 * self.gains.alpha1:
            lam = velocity_error_rate(model, self.ka)
            warnings.warn(
                f"min(k, lambda_min(M^-1 K_a)) = min({k:g}, {lam:g}) <= 1.5*alpha1 = {1.5 * self.gains.alpha1:g}: "
                f"the torque grows like e^((3 alpha1 - 2c) t) until delta_min stops it", GainWarning, stacklevel=2)
        m = model
        self._M = np.array([m.m, m.I])
        self._md = m.m * m.d
        self._half_r, self._L = 0.5 * m.r, m.L
        self._kin_row = np.empty(len(self.kinematic.signal_names))
        self.info: dict[str, Any] = {"ka": self.ka.tolist(), "tau_max": tau_max, "model": m.as_dict(),
                                     "lyapunov_rate": self.rate}

    def __repr__(self) -> str:
        return (f"BacksteppingController({self.gains!r}, {self.model!r}, setpoint={self.setpoint!r}, "
                f"ka={self.ka.tolist()!r}, tau_max={self.tau_max!r})")

    # -- block interface ------------------------------------------------------------------
    def initial_state(self) -> np.ndarray:
        """``[phase0]`` (15)."""
        return self.kinematic.initial_state()

    def command_rate(self, t: float, measured: np.ndarray, xc: np.ndarray) -> np.ndarray:
        """``v_c' = [v_c', omega_c']`` [m/s2, rad/s2] along (1) with the measured ``v`` and (15) (step 7)."""
        th, v, om = float(measured[2]), float(measured[3]), float(measured[4])
        rate = (v * math.cos(th), v * math.sin(th), om)
        return self.kinematic.command_derivative(t, measured[:3], xc, rate)

    def signals(self, t: float, measured: np.ndarray, xc: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Fill ``out`` with the signal row at ``t``; ``out[:2] = (tau_R, tau_L)`` [N.m] (step 5)."""
        if out is None:
            out = np.empty(len(self.signal_names))
        kin = self.kinematic.signals(t, measured[:3], xc, out=self._kin_row)
        vc, omc, w, z1, z2, zd1, zd2 = (float(a) for a in kin[:7])
        vcd, omcd = self.command_rate(t, measured, xc)
        xd, yd, _ = self.setpoint
        th, v, om = float(measured[2]), float(measured[3]), float(measured[4])
        if not (math.isfinite(v) and math.isfinite(om)):
            raise MeasurementError(f"measured velocity is not finite at t={t!r}: (v, omega) = ({v!r}, {om!r})")
        # rho = x~ sin(theta) - y~ cos(theta), the lat of (38)
        rho = error_to_zw(float(measured[0]) - xd, float(measured[1]) - yd, 0.0, math.cos(th), math.sin(th))[2]
        e1, e2 = vc - v, omc - om  # eta = v_c - v
        q1, q2 = (zd1 - z1) - w * z2, (zd2 - z2) + w * z1  # z~ - w J^T z, J^T z = [z2, -z1]
        mv, mi = self._M
        ka1, ka2 = self.ka
        # B tau = M v_c' + V_m(v) v + F(v) + K_a eta + Pi^T q,  Pi^T q = [q2, q1 - rho q2]
        f1 = mv * vcd - self._md * om * om + self.model.f_v * v + ka1 * e1 + q2
        f2 = mi * omcd + self._md * om * v + self.model.f_omega * om + ka2 * e2 + q1 - rho * q2
        f2l = f2 / self._L
        tr, tl = self._half_r * (f1 + f2l), self._half_r * (f1 - f2l)  # B^-1
        scale = 1.0
        if self.tau_max is not None:
            peak = max(abs(tr), abs(tl))
            if peak > self.tau_max:
                scale = self.tau_max / peak
                tr, tl = tr * scale, tl * scale
        out[0], out[1] = tr, tl
        out[2], out[3] = e1, e2
        out[4] = kin[8] + 0.5 * (mv * e1 * e1 + mi * e2 * e2)  # V2
        out[5:12] = kin[2:9]  # w, z1, z2, zd1, zd2, delta_d, V
        out[12], out[13] = vc, omc
        out[14], out[15] = vcd, omcd
        out[16] = scale
        return out

    def derivative(self, t: float, measured: np.ndarray, xc: np.ndarray) -> np.ndarray:
        """``[phi']`` (15)-(16) [rad/s]."""
        return self.kinematic.derivative(t, measured[:3], xc)

    def advance(self, t: float, h: float, measured: np.ndarray, xc: np.ndarray) -> np.ndarray:
        """``[phi(t + h)]`` in closed form with the sampled pose held (:meth:`DixonRegulator.advance`)."""
        return self.kinematic.advance(t, h, measured[:3], xc)


_GAIN_NAMES = tuple(f.name for f in fields(DixonGains))


def make_backstepping(params: Mapping[str, Any], setpoint, plant,
                      start_values: Mapping[str, float] | None = None) -> BacksteppingController:
    """Factory for ``orchestrate.scenario.run.CONTROLLERS["backstepping"]``: ``(params, setpoint, plant)``.

    ``params`` is the scenario's ``[controller]`` table without ``type``: the kinematic gains
    ``k, alpha0, alpha1, delta_min, phase0`` (:class:`DixonGains`), ``ka = [KA1, KA2]``,
    ``tau_max``, and model overrides by parameter name (``m, I, d, r, L, f_v, f_omega``, or a
    ``model = {...}`` table) that make the *controller's* model differ from the plant (mismatch
    studies). The model is otherwise read from ``plant`` (declared start values), with
    ``start_values`` (the scenario's, by FMU variable name) applied first.
    """
    if plant is None:
        raise BacksteppingError("the backstepping controller needs the plant to read its model parameters")
    kind = getattr(getattr(plant, "interface", None), "kind", None)
    if kind is not None and kind != "rigid_body":
        raise BacksteppingError(f"the backstepping controller commands wheel torques: it needs a rigid_body plant, "
                                f"got a {kind} plant ({plant.path.name})")
    p = dict(params)
    ka = p.pop("ka", None)
    tau_max = p.pop("tau_max", None)
    nested = p.pop("model", {}) or {}
    if not isinstance(nested, Mapping):
        raise BacksteppingError(f"controller 'model' must be a table of model parameters, got {nested!r}")
    overrides = dict(nested) | {n: p.pop(n) for n in MODEL_PARAMETERS if n in p}
    gains = {n: p.pop(n) for n in _GAIN_NAMES if n in p}
    if p:
        known = _GAIN_NAMES + ("ka", "tau_max", "model") + MODEL_PARAMETERS
        raise BacksteppingError(f"backstepping controller: {unknown_key_message(sorted(p)[0], known)}")
    model = DynamicModel.from_plant(plant, start_values).with_overrides(**overrides)
    return BacksteppingController(DixonGains(**gains), model, setpoint, ka=ka, tau_max=tau_max)
