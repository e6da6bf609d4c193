"""Test oracles: the kinematic command and the voltage-level law written afresh in CasADi.

They are the independent references of the closed-form derivatives of
``orchestrate.controllers.dynamic.backstepping`` (``BacksteppingController.command_rate``, through
``DixonRegulator.command_derivative``) and ``orchestrate.controllers.dynamic.voltage_backstepping``
(``command_jet``, the law (*) of that module): the paper's (5)-(6), (13)-(17) with the floor, (38)
are written out here in CasADi symbols, without calling the project's kernels, and differentiated by
CasADi's forward-mode AD. They are not on any run path; they lived in the run modules before and
moved here unchanged (issue 24), so that the run modules hold only what a run uses.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from orchestrate.controllers.dixon.gains import DixonGains
from orchestrate.controllers.dynamic.cascade import effective_dynamic_model
from orchestrate.controllers.dynamic.motor_model import MotorParams

__all__ = ["KinematicCommandAD", "VoltageLawAD"]


class KinematicCommandAD:
    """``v_c`` (13)-(16), (38) written afresh in CasADi, and ``v_c'`` by forward-mode AD (step 7).

    An implementation independent of ``orchestrate.controllers.dixon``, to check ``BacksteppingController.command_rate``::

        ad = KinematicCommandAD(gains, setpoint)
        vc, vc_dot = ad(t, (x, y, theta, v, omega), phi)

    ``delta_d^2 = alpha0^2 exp(-2 alpha1 t) + delta_min^2`` is evaluated directly (fine for
    moderate ``t``; ``orchestrate.controllers.dixon`` works in log space).
    """

    def __init__(self, gains: DixonGains, setpoint: Sequence[float] = (0.0, 0.0, 0.0)):
        import casadi as ca

        g = gains
        t, phi = ca.SX.sym("t"), ca.SX.sym("phi")
        pose, vel = ca.SX.sym("pose", 3), ca.SX.sym("vel", 2)
        xd, yd, thd = (float(s) for s in setpoint)
        ex, ey, th = pose[0] - xd, pose[1] - yd, pose[2]
        et = th - thd
        # (5)-(6)
        z1 = et
        z2 = ex * ca.cos(th) + ey * ca.sin(th)
        w = (-et * ca.cos(th) + 2 * ca.sin(th)) * ex + (-et * ca.sin(th) - 2 * ca.cos(th)) * ey
        # (17) with the floor, and delta_d'/delta_d
        a = g.alpha0**2 * ca.exp(-2 * g.alpha1 * t)
        dd2 = a + g.delta_min**2
        ratio = -g.alpha1 * a / dd2
        zd = ca.sqrt(dd2) * ca.vertcat(ca.cos(phi), ca.sin(phi))
        Jzd = ca.vertcat(-zd[1], zd[0])
        om1 = g.k + ratio + g.k * w**2 / dd2  # (16)
        ua = (g.k * w / dd2) * Jzd + om1 * zd  # (14)
        u = ua - g.k * ca.vertcat(z1, z2)  # (13)
        phi_dot = g.k * w / dd2 + w * om1  # (15) in polar form
        rho = ex * ca.sin(th) - ey * ca.cos(th)
        vc = ca.vertcat(u[1] + u[0] * rho, u[0])  # (38)
        # d/dt along (1) and (15): tangent (1, S(q) v, phi')
        args = ca.vertcat(t, pose, phi)
        tangent = ca.vertcat(1, vel[0] * ca.cos(th), vel[0] * ca.sin(th), vel[1], phi_dot)
        vc_dot = ca.jtimes(vc, args, tangent)
        self._f = ca.Function("vc", [t, pose, vel, phi], [vc, vc_dot])

    def __call__(self, t: float, measured: Sequence[float], phi: float) -> tuple[np.ndarray, np.ndarray]:
        m = np.asarray(measured, dtype=float)
        vc, vcd = self._f(t, m[:3], m[3:5], phi)
        return np.asarray(vc).ravel(), np.asarray(vcd).ravel()


class VoltageLawAD:
    """The law (*) written afresh in CasADi, with ``i_d'`` by forward-mode AD (step 4), to check the hand derivation.

        ad = VoltageLawAD(gains, motor, setpoint, ka, ki)
        i_d, i_d_dot, V = ad(t, (x, y, theta, v, omega, i_R, i_L), phi)     # continuous law, unclipped

    ``v_c'`` is the AD directional derivative of (13)-(16), (38) along ``(1, S(q) v, phi')``;
    ``i_d'`` that of ``i_d(t, q, v, phi)`` along ``(1, S(q) v, v'(i), phi')``. ``delta_d^2`` is
    evaluated directly (fine for moderate ``t``).
    """

    def __init__(self, gains: DixonGains, motor: MotorParams, setpoint: Sequence[float] = (0.0, 0.0, 0.0),
                 ka: Sequence[float] | None = None, ki: Sequence[float] | None = None):
        import casadi as ca

        g = gains
        mdl = effective_dynamic_model(motor)
        ka = np.array([g.k * mdl.m, g.k * mdl.I]) if ka is None else np.asarray(ka, dtype=float)
        ki = np.array([g.k * motor.L_a] * 2) if ki is None else np.asarray(ki, dtype=float) * np.ones(2)
        t, phi = ca.SX.sym("t"), ca.SX.sym("phi")
        pose, vel, cur = ca.SX.sym("pose", 3), ca.SX.sym("vel", 2), ca.SX.sym("cur", 2)
        xd, yd, thd = (float(s) for s in setpoint)
        ex, ey, th = pose[0] - xd, pose[1] - yd, pose[2]
        et = th - thd
        z1, z2 = et, ex * ca.cos(th) + ey * ca.sin(th)
        w = (-et * ca.cos(th) + 2 * ca.sin(th)) * ex + (-et * ca.sin(th) - 2 * ca.cos(th)) * ey
        a = g.alpha0 ** 2 * ca.exp(-2 * g.alpha1 * t)
        dd2 = a + g.delta_min ** 2
        rho_d = -g.alpha1 * a / dd2
        zd = ca.sqrt(dd2) * ca.vertcat(ca.cos(phi), ca.sin(phi))
        om1 = g.k + rho_d + g.k * w ** 2 / dd2
        u = (g.k * w / dd2) * ca.vertcat(-zd[1], zd[0]) + om1 * zd - g.k * ca.vertcat(z1, z2)
        phi_dot = g.k * w / dd2 + w * om1
        lat = ex * ca.sin(th) - ey * ca.cos(th)
        vc = ca.vertcat(u[1] + u[0] * lat, u[0])
        qdot = ca.vertcat(vel[0] * ca.cos(th), vel[0] * ca.sin(th), vel[1])
        vc_dot = ca.jtimes(vc, ca.vertcat(t, pose, phi), ca.vertcat(1, qdot, phi_dot))
        # B tau_d = M v_c' + V_m v + F v + K_a eta + Pi^T q
        M = ca.diag(ca.vertcat(mdl.m, mdl.I))
        md = mdl.m * mdl.d
        Vm_v = ca.vertcat(-md * vel[1] ** 2, md * vel[1] * vel[0])
        Fv = ca.vertcat(mdl.f_v * vel[0], mdl.f_omega * vel[1])
        q = (zd - ca.vertcat(z1, z2)) - w * ca.vertcat(z2, -z1)
        Pi = ca.vertcat(ca.horzcat(0, 1), ca.horzcat(1, -lat))
        f = M @ vc_dot + Vm_v + Fv + ca.diag(ca.DM(ka)) @ (vc - vel) + Pi.T @ q
        B = ca.DM([[1.0, 1.0], [mdl.L, -mdl.L]]) / mdl.r
        kt, ke = motor.torque_constant, motor.emf_constant
        i_d = ca.solve(B, f) / kt
        vel_dot = ca.solve(M, kt * (B @ cur) - Vm_v - Fv)
        i_d_dot = ca.jtimes(i_d, ca.vertcat(t, pose, vel, phi), ca.vertcat(1, qdot, vel_dot, phi_dot))
        V = (motor.L_a * i_d_dot + motor.R_a * cur + ke * (B.T @ vel)
             + ca.diag(ca.DM(ki)) @ (i_d - cur) + kt * (B.T @ (vc - vel)))
        self._f = ca.Function("voltage_law", [t, pose, vel, cur, phi], [i_d, i_d_dot, V])

    def __call__(self, t: float, measured: Sequence[float], phi: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        m = np.asarray(measured, dtype=float)
        out = self._f(t, m[:3], m[3:5], m[5:7], phi)
        return tuple(np.asarray(o).ravel() for o in out)  # type: ignore[return-value]
