r"""Voltage-level regulator: one more backstepping step, through the armature circuits (beyond Remark 5).

    ctrl = make_voltage_backstepping({"k": 1.0, "alpha0": 3.0, "alpha1": 0.4}, (0, 0, 0),
                                     open_plant("fmus/MotorDriven_ME3.fmu"))

Plant (``modelica/WMR/Plants/MotorDriven.mo``, ``Components.IdealGear``: ``w_motor = N w_wheel``,
``tau_wheel = eta N tau_motor``; ``J = J_w + N^2 J_m``; ``B = (1/r)[[1, 1], [L, -L]]``)::

    L_a i' = V - R_a i - K_e B^T v            K_e = k N     [V.s/rad]   (B^T v = wheel speeds (w_R, w_L))
    M v'   = K_t B i - V_m(v) v - F v         K_t = eta N k [N.m/A]     (the gear efficiency is on the torque only)
    M = diag(m + 2J/r^2, I + 2JL^2/r^2),  V_m(v) v = [-m d omega^2, m d omega v],  F v = [f_v v, f_omega omega]

(:func:`~.cascade.effective_dynamic_model` gives this ``M, V_m, F`` as a :class:`~.dynamics.DynamicModel`.)

Derivation. Steps 1-3 are those of :mod:`.backstepping` (the paper's kinematic law (13)-(17),
(38) and the torque step of Remark 5), written for the current as the input.

1. Kinematics. With ``eta = v_c - v`` (``v_c`` the command (38)), ``Pi`` of (38) and
   ``q = z~ - w J^T z``: ``V = (w^2 + |z~|^2)/2`` (30) obeys ``V' = -2 k V + eta^T Pi^T q``.

2. Velocity step, torque reference. ``tau_d = K_t i_d`` with
   ``B tau_d = M v_c' + V_m(v) v + F v + K_a eta + Pi^T q``. The applied torque is
   ``K_t i = K_t (i_d - eta_i)`` with the current error ``eta_i = i_d - i``, so::

       M eta' = M v_c' + V_m v + F v - K_t B i = -K_a eta - Pi^T q + K_t B eta_i
       V2 = V + eta^T M eta / 2:   V2' = -2 k V - eta^T K_a eta + K_t eta_i^T B^T eta      (cross term)

3. Current step. ``L_a eta_i' = L_a i_d' - V + R_a i + K_e B^T v``, and with
   ``V3 = V2 + g L_a eta_i^T eta_i / 2`` (``g = weight > 0``; ``g = 1`` is the plain sum)::

       V3' = -2 k V - eta^T K_a eta + eta_i^T (K_t B^T eta + g (L_a i_d' - V + R_a i + K_e B^T v))

   The law (``K_i = diag(K_iR, K_iL) > 0`` [V/A])::

       V = L_a i_d' + R_a i + K_e B^T v + K_i eta_i + (K_t / g) B^T eta                   (*)

   (feed-forward of the reference rate, resistive drop and back EMF, current-error feedback,
   and ``(K_t/g) B^T eta``, which cancels the cross term of step 2) gives::

       V3' = -2 k V - eta^T K_a eta - g eta_i^T K_i eta_i  <=  -2 c V3,
       c = min(k, lambda_min(M^-1 K_a), min_j K_i,j / L_a)

   since ``eta^T K_a eta >= 2 lambda (eta^T M eta/2)`` and ``eta_i^T K_i eta_i >= 2 (K_i/L_a)_min
   (L_a |eta_i|^2/2)``. So ``V3(t) <= V3(0) exp(-2 c t)``; with ``K_a = k M`` (default) and
   ``K_i = k L_a`` it is the identity ``V3(t) = V3(0) exp(-2 k t)``. The closed loop is then
   ``g L_a eta_i' = -g K_i eta_i - K_t B^T eta``, ``M eta' = -K_a eta - Pi^T q + K_t B eta_i``:
   the armature pole ``R_a/L_a`` is cancelled, so the continuous loop is *not* stiff (DOP853 is fine).

   Choosing ``K_i`` and ``g``. ``eta`` and ``eta_i`` exchange energy through ``K_t B`` at about
   ``K_t |B| / sqrt(g M L_a) ~ 100 rad/s / sqrt(g)``, damped only by ``K_a/M`` and ``K_i/L_a``. With
   ``K_i = k L_a`` (1 rad/s) that exchange is barely damped (default scenario: 5.7 A peak
   current for a 0.44 A reference). The default ``K_i = bandwidth L_a`` (300 rad/s, like the PI
   cascade) damps it (peak 1.46 A), leaves ``c = k`` and keeps the bound. ``g > 1`` weakens the
   coupling term (``g = 100``: peak 1.07 A, current error 0.04 A instead of 0.4 A) and, measured,
   makes the law tolerate voltage saturation that ``g = 1`` does not (see Saturation).

4. ``i_d'`` without measuring accelerations. ``i_d = i_d(t, q, v, phi)`` (phase ``phi`` of
   ``z_d = delta_d [cos phi, sin phi]``), so along the closed loop
   ``i_d' = d_t i_d + d_q i_d S(q) v + d_v i_d v' + d_phi i_d phi'`` with ``S(q) v`` (1) from the
   *measured* ``v``, ``phi'`` (15), and ``v' = M^-1 (K_t B i - V_m(v) v - F v)``: the model's
   acceleration from the *measured currents* (no differentiation of a measurement, and no
   algebraic loop: ``i_d`` does not depend on ``i``, ``V`` enters only ``i'``). Explicitly::

       K_t B i_d' = M v_c'' + d/dt(V_m v) + F v' + K_a (v_c' - v') + d/dt(Pi^T q)
       d/dt(V_m v) = m d [-2 omega omega', omega' v + omega v']
       d/dt(Pi^T q) = [q2', q1' - rho' q2 - rho q2'],   rho = x~ sin(theta) - y~ cos(theta)
       q = (z~1 - w z2, z~2 + w z1),  q' from z' (pose rate), w', z_d' (15)

   and ``v_c''`` is the second time derivative of (13)-(16), (38) along
   ``q' = S(q) v``, ``q'' = S(q) v' + S'(q) v``, ``phi'`` (15), ``phi''``: every quantity of
   :meth:`~.dixon.DixonRegulator.command_derivative` is carried with its first and second
   derivative (hand-written chain rule in :func:`command_jet`; ``delta_d`` terms in closed
   form, ``rho' = 2 alpha1^2 s (1 - s)``, ``rho'' = -4 alpha1^3 s (1 - s)(1 - 2 s)``,
   ``s = a/(a + delta_min^2)``). The test oracle ``VoltageLawAD`` (``tests/ad_oracles.py``) builds the same law afresh in
   CasADi and differentiates ``i_d`` by forward-mode AD, to check it.

Gain condition. ``v_c''`` contains ``(k w / delta_d^2)^3 delta_d ~ exp(-(3c - 5 alpha1) t)``:
with ``delta_min = 0`` the voltage stays bounded only if ``c > 5 alpha1 / 3`` (a
:class:`~.gains.GainWarning` otherwise; ``c > 1.5 alpha1`` was the torque-level condition).
The floor ``delta_min > 0`` bounds every ``1/delta_d`` and leaves the identity above intact.

Saturation. Each ``V`` is clipped to ``|V| <= v_max`` (12 V rated). While clipped,
``V3' = ... + g eta_i^T (V_law - V_applied)`` and the guarantee is void (as for ``tau_max`` in
:mod:`.backstepping`); it resumes from the ``V3`` reached once inside the limit, if ever. There
is no anti-windup: measured on the default scenario (unclipped peak 4.25 V, h = 1 ms), a 3 V
limit already makes the ``g = 1`` law diverge (the pose never settles), ``g = 100`` still settles
at 3 V and 2.5 V but not at 2 V; the PI cascade with back-calculation settles at all three
(``benchmarks/bench_cascade.py``).

Sampled form. Held over ``[t, t + h)``, (*) no longer cancels the armature pole: the exact
ZOH step is ``i(t+h) - i(t) = (1 - e^{-a}) (V - R_a i - e)/R_a``, ``a = R_a h / L_a`` (EMF ``e``
held), while (*) intends ``h (i_d' + (K_i eta_i + K_t B^T eta)/L_a)``. At ``h = 1 ms``, ``a = 1.08``
and the current would follow only 61 % of each reference increment. With
``sample_time = h`` the last three terms of (*) are scaled by ``a / (1 - e^{-a})``
(``L_a -> R_a h/(1 - e^{-R_a h/L_a})``, 1.67 at 1 ms, -> 1 as ``h -> 0``), which makes the
sampled increment that of (*) up to ``O(h^2)``. ``V2, V3`` always use the true ``L_a``.
A sampled run whose step differs from ``sample_time``, or a continuous run of the sampled form,
issues one :class:`~.cascade.CascadeWarning`.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import fields
from typing import Any, Mapping, Sequence

import numpy as np

from orchestrate.checks import check_number
from orchestrate.errors import ParameterTypeError, unknown_key_message
from orchestrate.controllers.dynamic.motor_model import MotorParams
from orchestrate.controllers.dynamic.backstepping import positive_vector, velocity_error_rate
from orchestrate.controllers.dynamic.cascade import (CascadeError, effective_dynamic_model, motor_params_of,
                                                     SampleTimeCheck)
from orchestrate.controllers.dynamic.current_loop import RATED_VOLTAGE
from orchestrate.controllers.dixon.law import (law_gains, law_gains_rate, law_inputs, law_inputs_rate,
                                               oscillator_vector_rate, phase_rate)
from orchestrate.controllers.dixon.radius import ln_floor_sq, radius_rate_terms, radius_terms
from orchestrate.controllers.dixon.regulator import DixonRegulator, MeasurementError
from orchestrate.controllers.dixon.transform import error_to_zw, error_to_zw_rate, u_to_velocities, u_to_velocities_rate
from orchestrate.controllers.dixon.gains import DixonGains, GainWarning
from orchestrate.controllers.block import BlockInfo

__all__ = [
    "VoltageBacksteppingController",
    "command_jet",
    "make_voltage_backstepping",
    "VOLTAGE_SIGNALS",
]

#: Recorded signals of :class:`VoltageBacksteppingController` (commands first).
VOLTAGE_SIGNALS: tuple[str, ...] = (
    "V_R", "V_L", "i_R_ref", "i_L_ref", "i_R_ref_dot", "i_L_ref_dot", "tau_R", "tau_L", "eta1", "eta2",
    "eta_i_R", "eta_i_L", "V2", "V3", "w", "z1", "z2", "zd1", "zd2", "delta_d", "V", "v_c", "omega_c",
    "v_c_dot", "omega_c_dot", "v_c_ddot", "omega_c_ddot", "V_R_unsat", "V_L_unsat")

_GAIN_NAMES = tuple(f.name for f in fields(DixonGains))
_OPTIONS = ("ka", "ki", "bandwidth", "weight", "v_max", "sample_time")


def command_jet(gains: DixonGains, t: float, error: Sequence[float], theta_d: float,
                rate: Sequence[float], accel: Sequence[float], phi: float) -> dict[str, float]:
    r"""The kinematic law (5)-(6), (13)-(17), (38) and its first and second time derivatives.

    ``error = (x~, y~, theta)`` [m, m, rad] (position error, absolute heading), ``theta_d``
    [rad], ``rate = (x', y', theta')`` and ``accel = (x'', y'', theta'')`` of the pose, ``phi``
    the oscillator phase (evolving by (15)). Returns floats by name: ``vc, omc`` (38) with
    ``vc_r, omc_r`` (first) and ``vc_a, omc_a`` (second derivative); ``w, z1, z2, zd1, zd2, dd``
    (``delta_d``) and ``w_r, z2_r, zd1_r, zd2_r``; ``lat = x~ sin(theta) - y~ cos(theta)``
    (the ``rho`` of (38)) and ``lat_r``; ``phi_r`` (15).
    """
    ex, ey, th = (float(e) for e in error)
    xr, yr, thr = (float(e) for e in rate)
    xa, ya, tha = (float(e) for e in accel)
    k, a1 = float(gains.k), float(gains.alpha1)
    et = th - theta_d
    c, s = math.cos(th), math.sin(th)
    # (5)-(6) and their first two derivatives along the pose trajectory
    z2, w, lat = error_to_zw(ex, ey, et, c, s)
    z2r, wr, latr = error_to_zw_rate(xr, yr, thr, et, z2, lat, c, s)
    z2a = xa * c + ya * s + thr * (yr * c - xr * s) - tha * lat - thr * latr
    lata = xa * s - ya * c + thr * (xr * c + yr * s) + tha * z2 + thr * z2r
    wa = 2.0 * lata - tha * z2 - 2.0 * thr * z2r - et * z2a
    # delta_d (17) with the floor: rho = delta_d'/delta_d = -alpha1 sig and its derivatives
    ln_m = ln_floor_sq(gains)
    ln_dd2, sig, rho = radius_terms(t, 2.0 * math.log(gains.alpha0), a1, ln_m)
    rhor, oms = radius_rate_terms(a1, ln_m, ln_dd2, sig)
    rhoa = -4.0 * a1 ** 3 * sig * oms * (oms - sig)
    inv = math.exp(-ln_dd2)
    dd = math.exp(0.5 * ln_dd2)
    # (14)-(16): g = k w / delta_d^2, Omega_1 = k + rho + g w, phi' = g + w Omega_1
    g, om1 = law_gains(k, w, rho, inv)
    gr, om1r = law_gains_rate(k, w, rho, inv, g, wr, rhor)
    phir = phase_rate(g, om1, w)
    ga = k * wa * inv - 2.0 * rho * k * wr * inv - 2.0 * rhor * g - 2.0 * rho * gr
    om1a = rhoa + ga * w + 2.0 * gr * wr + g * wa
    phia = gr + wr * om1 + w * om1r
    zd1, zd2 = dd * math.cos(phi), dd * math.sin(phi)
    zd1r, zd2r = oscillator_vector_rate(rho, phir, zd1, zd2)  # (15)
    zd1a = rhor * zd1 + rho * zd1r - phia * zd2 - phir * zd2r
    zd2a = rhor * zd2 + rho * zd2r + phia * zd1 + phir * zd1r
    # (13): u = g J z_d + Omega_1 z_d - k z,  J z_d = [-zd2, zd1],  z = (et, z2)
    u1, u2 = law_inputs(g, om1, zd1, zd2, k, et, z2)
    u1r, u2r = law_inputs_rate(g, gr, om1, om1r, zd1, zd2, zd1r, zd2r, k, thr, z2r)
    u1a = -ga * zd2 - 2.0 * gr * zd2r - g * zd2a + om1a * zd1 + 2.0 * om1r * zd1r + om1 * zd1a - k * tha
    u2a = ga * zd1 + 2.0 * gr * zd1r + g * zd1a + om1a * zd2 + 2.0 * om1r * zd2r + om1 * zd2a - k * z2a
    # (38): omega_c = u1, v_c = u2 + u1 lat, and its first two derivatives
    vc, omc = u_to_velocities(u1, u2, lat)
    vc_r, omc_r = u_to_velocities_rate(u1, u1r, u2r, lat, latr)
    return {"vc": vc, "omc": omc,
            "vc_r": vc_r, "omc_r": omc_r,
            "vc_a": u2a + u1a * lat + 2.0 * u1r * latr + u1 * lata, "omc_a": u1a,
            "w": w, "z1": et, "z2": z2, "zd1": zd1, "zd2": zd2, "dd": dd,
            "w_r": wr, "z2_r": z2r, "zd1_r": zd1r, "zd2_r": zd2r, "lat": lat, "lat_r": latr, "phi_r": phir}


def _gain_vector(value: Any, name: str, default: np.ndarray) -> np.ndarray:
    if value is None:
        return default
    try:
        return positive_vector(value, name)
    except Exception as exc:  # BacksteppingError (a GainError), reworded for the cascade
        raise CascadeError(str(exc).replace("[KA1, KA2]", "[right, left]" if name == "ki" else "[KA1, KA2]")) from None


class VoltageBacksteppingController(BlockInfo):
    """The voltage-level backstepping law (*) of the module docstring as a controller block.

    Parameters
    ----------
    gains : kinematic gains (13)-(17) (:class:`DixonGains`).
    motor : the plant's :class:`MotorParams`.
    setpoint : ``(x_d, y_d, theta_d)`` [m, m, rad].
    ka : ``K_a = diag(KA1, KA2)`` [N.s/m, N.m.s/rad] or one number; ``None``: ``k M`` (effective ``M``).
    ki : ``K_i = diag(K_iR, K_iL)`` [V/A] or one number; ``None``: ``bandwidth * L_a``.
    bandwidth : rate [rad/s] of the current error ``eta_i`` (with ``eta = 0``) when ``ki`` is not given
        (300, the PI cascade's default bandwidth: ``K_i = 0.198 V/A``).
    v_max : armature voltage limit [V] (12 V rated).
    sample_time : ``None`` (continuous law) or the sampled run's step ``h`` [s] (sampled form).

    Reads ``(x, y, theta, v, omega, i_R, i_L)``, commands ``(V_R, V_L)`` [V]; one state, the
    oscillator phase ``phi`` [rad]. :attr:`rate` is the ``c`` of ``V3' <= -2 c V3``.
    Signals (:data:`VOLTAGE_SIGNALS`): voltages, ``i_d`` and ``i_d'`` (``i_R_ref(_dot), i_L_ref(_dot)``
    [A, A/s]), ``tau_d`` [N.m], ``eta`` [m/s, rad/s], ``eta_i`` [A], ``V2, V3``, the kinematic
    signals, ``v_c, omega_c`` and two derivatives, and the unclipped voltages.
    """

    measured_roles: tuple[str, ...] = ("x", "y", "theta", "v", "omega", "i_R", "i_L")
    command_names: tuple[str, ...] = ("V_R", "V_L")
    signal_names: tuple[str, ...] = VOLTAGE_SIGNALS
    n_states: int = 1

    def __init__(self, gains: DixonGains | None, motor: MotorParams, setpoint: Sequence[float] = (0.0, 0.0, 0.0), *,
                 ka: Sequence[float] | float | None = None, ki: Sequence[float] | float | None = None,
                 bandwidth: float = 300.0, weight: float = 1.0, v_max: float = RATED_VOLTAGE,
                 sample_time: float | None = None):
        if not isinstance(motor, MotorParams):
            raise ParameterTypeError(f"motor must be a MotorParams, got {type(motor).__name__}")
        self.kinematic = DixonRegulator(gains, setpoint)
        self.gains, self.setpoint = self.kinematic.gains, self.kinematic.setpoint
        self.motor = motor
        self.model = effective_dynamic_model(motor)
        k = float(self.gains.k)
        self.ka = _gain_vector(ka, "ka", np.array([k * self.model.m, k * self.model.I]))
        for name, value in (("bandwidth", bandwidth), ("weight", weight), ("v_max", v_max),
                            ("sample_time", sample_time)):
            if value is not None:
                check_number(value, name, low=0, low_open=True, error=CascadeError)
        self.ki = _gain_vector(ki, "ki", np.array([bandwidth * motor.L_a, bandwidth * motor.L_a]))
        self.weight = float(weight)
        self.v_max = float(v_max)
        self.sample_time = None if sample_time is None else float(sample_time)
        if self.sample_time is None:
            self.inductance_scale = 1.0
        else:
            a = motor.R_a * self.sample_time / motor.L_a
            self.inductance_scale = a / -math.expm1(-a)
        self.rate = min(k, velocity_error_rate(self.model, self.ka), float(self.ki.min()) / motor.L_a)
        if self.gains.delta_min == 0 and self.rate <= 5.0 * self.gains.alpha1 / 3.0:
            warnings.warn(f"c = {self.rate:g} <= 5 alpha1/3 = {5 * self.gains.alpha1 / 3:g}: with delta_min = 0 the "
                          f"voltage grows like e^((5 alpha1 - 3c) t)", GainWarning, stacklevel=2)
        md = self.model
        self._Mv, self._Mw, self._md = md.m, md.I, md.m * md.d
        self._fv, self._fw, self._r, self._L = md.f_v, md.f_omega, md.r, md.L
        self._kt, self._ke = motor.torque_constant, motor.emf_constant
        self._kt_w = self._kt / self.weight
        self._Ra, self._La = motor.R_a, motor.L_a
        self._sample_check = SampleTimeCheck(
            "voltage-level law in its sampled form (h = {sample_time:g} s) runs in continuous mode: omit sample_time",
            "voltage-level law for sample time {sample_time!r} s runs at h = {h:g} s: pass sample_time = {h:g} for its "
            "sampled form")
        self.info: dict[str, Any] = {
            "law": "backstepping-voltage", "ka": self.ka.tolist(), "ki": self.ki.tolist(), "weight": self.weight,
            "v_max": self.v_max,
            "model": md.as_dict(), "motor": motor.as_dict(), "lyapunov_rate": self.rate,
            "sample_time": self.sample_time, "inductance_scale": self.inductance_scale}

    def __repr__(self) -> str:
        return (f"VoltageBacksteppingController({self.gains!r}, setpoint={self.setpoint!r}, ka={self.ka.tolist()!r}, "
                f"ki={self.ki.tolist()!r}, weight={self.weight!r}, v_max={self.v_max!r}, "
                f"sample_time={self.sample_time!r})")

    # -- the law ------------------------------------------------------------------------
    def acceleration(self, measured: Sequence[float]) -> tuple[float, float]:
        """``v' = M^-1 (K_t B i - V_m(v) v - F v)`` [m/s2, rad/s2] from the measured ``v, omega, i_R, i_L``."""
        v, om, iR, iL = (float(m) for m in measured[3:7])
        f1 = self._kt * (iR + iL) / self._r
        f2 = self._kt * self._L * (iR - iL) / self._r
        return ((f1 + self._md * om * om - self._fv * v) / self._Mv,
                (f2 - self._md * om * v - self._fw * om) / self._Mw)

    def law(self, t: float, measured: Sequence[float], xc: Sequence[float]) -> dict[str, Any]:
        """Every quantity of the law at ``(t, measured, phi)``: ``i_d, i_d_dot, V`` (unclipped) and the rest."""
        x, y, th, v, om, iR, iL = (float(m) for m in measured[:7])
        if not all(math.isfinite(q) for q in (x, y, th, v, om, iR, iL)):
            raise MeasurementError(f"measurement is not finite at t={t!r}: {list(measured)!r}")
        xd, yd, thd = self.setpoint
        c, s = math.cos(th), math.sin(th)
        vd, omd = self.acceleration(measured)
        rate = (v * c, v * s, om)
        accel = (vd * c - v * om * s, vd * s + v * om * c, omd)
        j = command_jet(self.gains, t, (x - xd, y - yd, th), thd, rate, accel, float(xc[0]))
        lat, latr, w, wr, z1, z2 = j["lat"], j["lat_r"], j["w"], j["w_r"], j["z1"], j["z2"]
        # q = z~ - w J^T z = (z~1 - w z2, z~2 + w z1) and its rate
        q1, q2 = (j["zd1"] - z1) - w * z2, (j["zd2"] - z2) + w * z1
        q1r = (j["zd1_r"] - om) - wr * z2 - w * j["z2_r"]
        q2r = (j["zd2_r"] - j["z2_r"]) + wr * z1 + w * om
        e1, e2 = j["vc"] - v, j["omc"] - om
        e1r, e2r = j["vc_r"] - vd, j["omc_r"] - omd
        ka1, ka2 = self.ka
        md = self._md
        # B tau_d = M v_c' + V_m v + F v + K_a eta + Pi^T q, and its time derivative (step 4)
        f1 = self._Mv * j["vc_r"] - md * om * om + self._fv * v + ka1 * e1 + q2
        f2 = self._Mw * j["omc_r"] + md * om * v + self._fw * om + ka2 * e2 + q1 - lat * q2
        f1r = self._Mv * j["vc_a"] - 2.0 * md * om * omd + self._fv * vd + ka1 * e1r + q2r
        f2r = (self._Mw * j["omc_a"] + md * (omd * v + om * vd) + self._fw * omd + ka2 * e2r
               + q1r - latr * q2 - lat * q2r)
        h = 0.5 * self._r
        tau = (h * (f1 + f2 / self._L), h * (f1 - f2 / self._L))
        tau_r = (h * (f1r + f2r / self._L), h * (f1r - f2r / self._L))
        i_d = (tau[0] / self._kt, tau[1] / self._kt)
        i_d_r = (tau_r[0] / self._kt, tau_r[1] / self._kt)
        ei = (i_d[0] - iR, i_d[1] - iL)
        bt_eta = ((e1 + self._L * e2) / self._r, (e1 - self._L * e2) / self._r)  # B^T eta
        emf = (self._ke * (v + self._L * om) / self._r, self._ke * (v - self._L * om) / self._r)
        sc = self.inductance_scale
        volts = tuple(self._Ra * i + e + sc * (self._La * ir + kij * eij + self._kt_w * be)
                      for i, e, ir, kij, eij, be in zip((iR, iL), emf, i_d_r, self.ki, ei, bt_eta))
        z_t1, z_t2 = j["zd1"] - z1, j["zd2"] - z2
        V = 0.5 * (w * w + z_t1 * z_t1 + z_t2 * z_t2)
        V2 = V + 0.5 * (self._Mv * e1 * e1 + self._Mw * e2 * e2)
        V3 = V2 + 0.5 * self.weight * self._La * (ei[0] * ei[0] + ei[1] * ei[1])
        return {"V": volts, "i_d": i_d, "i_d_dot": i_d_r, "tau_d": tau, "eta": (e1, e2), "eta_i": ei,
                "V_kin": V, "V2": V2, "V3": V3, "jet": j, "acceleration": (vd, omd)}

    # -- block interface ------------------------------------------------------------------
    def initial_state(self) -> np.ndarray:
        """``[phase0]`` (15)."""
        return self.kinematic.initial_state()

    def signals(self, t: float, measured: np.ndarray, xc: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Fill ``out`` with the signal row at ``t``; ``out[:2] = (V_R, V_L)`` [V], clipped to ``+-v_max``."""
        if out is None:
            out = np.empty(len(self.signal_names))
        L = self.law(t, measured, xc)
        j = L["jet"]
        U = self.v_max
        out[0], out[1] = (min(max(u, -U), U) for u in L["V"])
        out[2:4] = L["i_d"]
        out[4:6] = L["i_d_dot"]
        out[6:8] = L["tau_d"]
        out[8:10] = L["eta"]
        out[10:12] = L["eta_i"]
        out[12], out[13] = L["V2"], L["V3"]
        out[14:20] = (j["w"], j["z1"], j["z2"], j["zd1"], j["zd2"], j["dd"])
        out[20] = L["V_kin"]
        out[21:27] = (j["vc"], j["omc"], j["vc_r"], j["omc_r"], j["vc_a"], j["omc_a"])
        out[27:29] = L["V"]
        return out

    def derivative(self, t: float, measured: np.ndarray, xc: np.ndarray) -> np.ndarray:
        """``[phi']`` (15)-(16) [rad/s]."""
        self._sample_check.check(self.sample_time)
        return self.kinematic.derivative(t, measured[:3], xc)

    def advance(self, t: float, h: float, measured: np.ndarray, xc: np.ndarray) -> np.ndarray:
        """``[phi(t + h)]`` in closed form with the sampled pose held."""
        self._sample_check.check(self.sample_time, h)
        return self.kinematic.advance(t, h, measured[:3], xc)


def make_voltage_backstepping(params: Mapping[str, Any], setpoint, plant,
                              start_values: Mapping[str, float] | None = None) -> VoltageBacksteppingController:
    """Factory for ``orchestrate.scenario.run.CONTROLLERS["backstepping-voltage"]``: ``(params, setpoint, plant, start_values)``.

    ``params``: the kinematic gains ``k, alpha0, alpha1, delta_min, phase0``; ``ka``; ``ki`` [V/A]
    or ``bandwidth`` [rad/s] (``K_i = bandwidth L_a``, default 300); ``weight`` (of ``L_a |eta_i|^2/2``
    in ``V3``, default 1); ``v_max`` [V] (12); ``sample_time`` [s] (default none = continuous law;
    give the scenario's ``step`` for a sampled run). The motor parameters are the plant's start
    values with ``start_values`` applied.
    """
    p = dict(params)
    opts = {n: p.pop(n) for n in _OPTIONS if n in p}
    gains = {n: p.pop(n) for n in _GAIN_NAMES if n in p}
    if p:
        raise CascadeError(f"backstepping-voltage controller: "
                           f"{unknown_key_message(sorted(p)[0], _GAIN_NAMES + _OPTIONS)}")
    motor = motor_params_of(plant, start_values, "backstepping-voltage controller")
    return VoltageBacksteppingController(DixonGains(**gains), motor, setpoint, **opts)
