"""The analytic model of the motor-driven robot (``WMR.Plants.MotorDriven``): parameters, the
two decoupled drive modes and the exact linearization, as python-control systems.

The study :mod:`orchestrate.studies.motor_analysis` checks them against the FMU and designs the
current loop with them; the controllers of this package (current loop, cascade, voltage-level
backstepping) are built on them.

The plant (``modelica/WMR/Plants/MotorDriven.mo``; ``J = J_w + N^2 J_m``)::

    L_a i_R' = V_R - R_a i_R - k N w_R,    w_R = (v + L omega)/r        (armature, right)
    L_a i_L' = V_L - R_a i_L - k N w_L,    w_L = (v - L omega)/r        (armature, left)
    (m + 2J/r^2) v'     - m d omega^2   + f_v v         = eta N k (i_R + i_L)/r
    (I + 2JL^2/r^2) omega' + m d omega v + f_omega omega = L eta N k (i_R - i_L)/r
    x' = v cos(theta),  y' = v sin(theta),  theta' = omega                  (1)-(3) of the paper

Mode decomposition. In the sum/difference coordinates ``V_c = (V_R + V_L)/2``,
``V_D = (V_R - V_L)/2`` (same for ``i`` and the wheel speeds ``w``; ``w_c = v/r``,
``w_D = L omega/r``) the drive splits into two independent single-wheel drives::

    L_a i' = V - R_a i - k N w,    J_e w' + b_e w = eta N k i
    common (v) mode:        J_e = J + m r^2/2,         b_e = f_v r^2/2
    differential (omega):   J_e = J + I r^2/(2 L^2),   b_e = f_omega r^2/(2 L^2)

    V -> i :  (J_e s + b_e) / Delta(s),    V -> w :  eta N k / Delta(s)
    Delta(s) = L_a J_e s^2 + (R_a J_e + L_a b_e) s + R_a b_e + eta k^2 N^2

What is exact and what is not:

* Exact: the mode models, for ``d = 0`` at every operating point (the velocity dynamics are
  then linear), and for ``d != 0`` at rest (``v = omega = 0``; the ``m d omega^2``,
  ``m d omega v`` terms are quadratic). Then the per-wheel transfer functions are exact too:
  ``V_R -> i_R = (G_c + G_D)/2`` and the cross-coupling ``V_R -> i_L = (G_c - G_D)/2``.
* Exact linearization at any point: :func:`analytic_linearization` (all 7 states, ``d``
  terms, kinematics); it is what the FMU's directional derivatives are checked against.
* Approximation: treating each wheel as an independent drive (a diagonal plant) drops
  ``(G_c - G_D)/2``; it vanishes only if ``I = m L^2`` (``J_e`` equal in both modes). The
  report gives its size. For ``d != 0`` away from rest the modes couple through
  ``2 m d omega0`` and ``m d (omega0, v0)``; the mode models are then an approximation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

import control
import numpy as np

from orchestrate.errors import WmrCosimError
from orchestrate.controllers.dynamic.dynamics import (MODEL_PARAMETERS, DynamicModel, check_parameters,
                                                     plant_parameters)

__all__ = ["MotorAnalysisError", "MotorParams", "MOTOR_PARAMETERS", "DRIVE_PARAMETERS", "MODES", "PLANT_OUTPUTS", "PLANT_STATES", "PLANT_INPUTS",
           "analytic_linearization", "mode_state_space", "mode_transfer_functions", "wheel_transfer_functions", "wheel_plant"]

#: Parameter names of ``WMR.Plants.MotorDriven`` (body, then drive train), SI units.
MOTOR_PARAMETERS: tuple[str, ...] = MODEL_PARAMETERS + ("R_a", "L_a", "k", "J_m", "J_w", "N", "eta")
#: The drive train's parameters (the rest are the rigid body's, :data:`MODEL_PARAMETERS`).
DRIVE_PARAMETERS: tuple[str, ...] = MOTOR_PARAMETERS[len(MODEL_PARAMETERS):]
#: The two decoupled modes: common (forward speed v) and differential (turn rate omega).
MODES: tuple[str, ...] = ("common", "differential")
#: Output rows of :func:`analytic_linearization` (the MotorDriven FMU's outputs).
PLANT_OUTPUTS: tuple[str, ...] = ("x", "y", "theta", "v", "omega", "i_R", "i_L", "w_R", "w_L")
PLANT_STATES: tuple[str, ...] = ("x", "y", "theta", "v", "omega", "i_R", "i_L")
PLANT_INPUTS: tuple[str, ...] = ("V_R", "V_L")
class MotorAnalysisError(WmrCosimError, ValueError):
    """A motor parameter is missing or out of range, or an analysis option is invalid."""


@dataclass(frozen=True, init=False)
class MotorParams:
    """Parameters of ``WMR.Plants.MotorDriven``: the rigid body's (``body``, a
    :class:`~orchestrate.controllers.dynamic.dynamics.DynamicModel`: m, I, d, r, L, f_v, f_omega) and
    the drive train's (R_a, L_a, k, J_m, J_w, N, eta). SI: kg, kg.m2, m, N.s/m, N.m.s/rad, Ohm, H,
    N.m/A, -.

    Constructed as before from the fourteen values by name or position
    (``MotorParams(m=..., I=..., ..., eta=...)``, the order of :data:`MOTOR_PARAMETERS`), or from a
    body with :meth:`of_body`; the body's values read as attributes (``params.m``) and
    :meth:`as_dict` gives all fourteen, flat.
    """

    body: DynamicModel
    R_a: float
    L_a: float
    k: float
    J_m: float
    J_w: float
    N: float
    eta: float

    def __init__(self, m: float, I: float, d: float, r: float, L: float, f_v: float,  # noqa: E741
                 f_omega: float, R_a: float, L_a: float, k: float, J_m: float, J_w: float, N: float,
                 eta: float) -> None:
        values = dict(zip(MOTOR_PARAMETERS, (m, I, d, r, L, f_v, f_omega, R_a, L_a, k, J_m, J_w, N, eta)))
        checked = check_parameters(values, positive=("m", "I", "r", "L", "R_a", "L_a", "k", "N", "eta"),
                                   nonnegative=("f_v", "f_omega", "J_m", "J_w"), error=MotorAnalysisError,
                                   what="motor parameter")
        object.__setattr__(self, "body", DynamicModel(**{n: checked[n] for n in MODEL_PARAMETERS}))
        for name in DRIVE_PARAMETERS:
            object.__setattr__(self, name, checked[name])

    @classmethod
    def of_body(cls, body: DynamicModel, **drive: float) -> "MotorParams":
        """The parameters of ``body`` (a :class:`DynamicModel`) driven by the drive train ``drive``
        (R_a, L_a, k, J_m, J_w, N, eta by name)."""
        return cls(**body.as_dict(), **drive)

    m = property(lambda self: self.body.m, doc="Mass [kg] (the body's).")
    I = property(lambda self: self.body.I, doc="Inertia about the vertical axis [kg.m2] (the body's).")  # noqa: E741
    d = property(lambda self: self.body.d, doc="Centre of mass ahead of the axle [m] (the body's).")
    r = property(lambda self: self.body.r, doc="Wheel radius [m] (the body's).")
    L = property(lambda self: self.body.L, doc="Half the track [m] (the body's).")
    f_v = property(lambda self: self.body.f_v, doc="Viscous friction of v [N.s/m] (the body's).")
    f_omega = property(lambda self: self.body.f_omega, doc="Viscous friction of omega [N.m.s/rad] (the body's).")

    @classmethod
    def from_plant(cls, plant, overrides: Mapping[str, float] | None = None) -> "MotorParams":
        """The parameters of ``plant``: its declared start values (one source of truth).

        ``overrides`` maps FMU variable names to values that replace the declared ones (e.g.
        what was passed to ``plant.initialize``); other names are ignored. An interface file's
        ``[parameters]`` table may rename the parameters. The FMU need not be initialized.
        """
        return cls(**plant_parameters(plant, MOTOR_PARAMETERS, overrides, MotorAnalysisError,
                                      "cannot read the motor parameters"))

    def as_dict(self) -> dict[str, float]:
        """All fourteen values by name, flat, in the order of :data:`MOTOR_PARAMETERS`."""
        return self.body.as_dict() | {name: getattr(self, name) for name in DRIVE_PARAMETERS}

    # -- derived quantities ------------------------------------------------------------
    @property
    def J(self) -> float:
        """Inertia rotating with one wheel, ``J_w + N^2 J_m`` [kg.m2]."""
        return self.J_w + self.N ** 2 * self.J_m

    @property
    def mass_matrix(self) -> np.ndarray:
        """Effective ``M = diag(m + 2J/r^2, I + 2 J L^2/r^2)`` of the body with the wheels' inertia."""
        J, r, L = self.J, self.r, self.L
        return np.diag([self.m + 2 * J / r ** 2, self.I + 2 * J * L ** 2 / r ** 2])

    @property
    def torque_constant(self) -> float:
        """Wheel torque per armature ampere, ``eta N k`` [N.m/A]."""
        return self.eta * self.N * self.k

    @property
    def emf_constant(self) -> float:
        """Back EMF per wheel speed, ``k N`` [V.s/rad]."""
        return self.k * self.N

    @property
    def electrical_pole(self) -> float:
        """``R_a / L_a`` [rad/s], the armature's pole with the rotor held."""
        return self.R_a / self.L_a

    def mode_inertia(self, mode: str) -> float:
        """``J_e`` of a mode [kg.m2]: ``J + m r^2/2`` (common), ``J + I r^2/(2 L^2)`` (differential)."""
        _check_mode(mode)
        if mode == "common":
            return self.J + self.m * self.r ** 2 / 2
        return self.J + self.I * self.r ** 2 / (2 * self.L ** 2)

    def mode_damping(self, mode: str) -> float:
        """``b_e`` of a mode [N.m.s/rad]: ``f_v r^2/2`` (common), ``f_omega r^2/(2 L^2)`` (differential)."""
        _check_mode(mode)
        if mode == "common":
            return self.f_v * self.r ** 2 / 2
        return self.f_omega * self.r ** 2 / (2 * self.L ** 2)


def _check_mode(mode: str) -> None:
    if mode not in MODES:
        raise MotorAnalysisError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")


# --------------------------------------------------------------------------------------
# models
# --------------------------------------------------------------------------------------
def mode_state_space(params: MotorParams, mode: str) -> control.StateSpace:
    """One mode as a single-wheel drive: states and outputs ``(i [A], w [rad/s])``, input ``V`` [V].

    ``L_a i' = V - R_a i - k N w``, ``J_e w' + b_e w = eta N k i`` (module docstring).
    """
    p = params
    Je, be = p.mode_inertia(mode), p.mode_damping(mode)
    A = [[-p.R_a / p.L_a, -p.emf_constant / p.L_a], [p.torque_constant / Je, -be / Je]]
    B = [[1.0 / p.L_a], [0.0]]
    suffix = "c" if mode == "common" else "D"
    return control.ss(A, B, np.eye(2), np.zeros((2, 1)), states=[f"i_{suffix}", f"w_{suffix}"],
                      inputs=[f"V_{suffix}"], outputs=[f"i_{suffix}", f"w_{suffix}"], name=f"{mode}_mode")


def mode_transfer_functions(params: MotorParams) -> dict[str, dict[str, control.TransferFunction]]:
    """``{"common"|"differential": {"V->i": G_i, "V->w": G_w}}`` in closed form (module docstring)."""
    p = params
    out: dict[str, dict[str, control.TransferFunction]] = {}
    for mode in MODES:
        Je, be = p.mode_inertia(mode), p.mode_damping(mode)
        den = [p.L_a * Je, p.R_a * Je + p.L_a * be, p.R_a * be + p.torque_constant * p.emf_constant]
        suffix = "c" if mode == "common" else "D"
        out[mode] = {
            "V->i": control.tf([Je, be], den, inputs=f"V_{suffix}", outputs=f"i_{suffix}", name=f"{mode} V->i"),
            "V->w": control.tf([p.torque_constant], den, inputs=f"V_{suffix}", outputs=f"w_{suffix}",
                               name=f"{mode} V->w"),
        }
    return out


def wheel_transfer_functions(params: MotorParams) -> dict[str, control.TransferFunction]:
    """Per-wheel transfer functions from the right voltage with ``V_L = 0`` (exact for ``d = 0``).

    ``V_R -> i_R = (G_c + G_D)/2``, ``V_R -> i_L = (G_c - G_D)/2`` and the same for ``w``, formed
    by polynomial arithmetic over the common denominator ``Delta_c Delta_D`` (no cancellation);
    by symmetry ``V_L -> i_L = V_R -> i_R`` and ``V_L -> i_R = V_R -> i_L``.
    """
    g = mode_transfer_functions(params)
    out = {}
    for sig in ("i", "w"):
        gc, gd = g["common"][f"V->{sig}"], g["differential"][f"V->{sig}"]
        nc, dc, nd, dd = gc.num[0][0], gc.den[0][0], gd.num[0][0], gd.den[0][0]
        den = 2.0 * np.polymul(dc, dd)
        for other, sign in ((f"{sig}_R", 1.0), (f"{sig}_L", -1.0)):
            num = np.polyadd(np.polymul(nc, dd), sign * np.polymul(nd, dc))
            num = np.trim_zeros(np.where(np.abs(num) <= 1e-13 * np.abs(num).max(), 0.0, num), "f")
            out[f"V_R->{other}"] = control.tf(num, den, inputs="V_R", outputs=other, name=f"V_R->{other}")
    return out


def analytic_linearization(params: MotorParams, x: Sequence[float] | None = None,
                           u: Sequence[float] | None = None) -> control.StateSpace:
    """Exact Jacobians of the MotorDriven equations at ``x = (x, y, theta, v, omega, i_R, i_L)``, ``u = (V_R, V_L)``.

    Outputs ``x, y, theta, v, omega, i_R, i_L, w_R, w_L`` (the FMU's); the model is affine in
    ``u``, so ``u`` does not change the result (accepted for symmetry with :func:`linearize`).
    """
    p = params
    x = np.zeros(7) if x is None else np.asarray(x, dtype=float).ravel()
    if x.shape != (7,):
        raise MotorAnalysisError(f"x must have 7 entries ({', '.join(PLANT_STATES)}), got {x.size}")
    if u is not None and np.asarray(u).size != 2:
        raise MotorAnalysisError(f"u must have 2 entries (V_R, V_L), got {np.asarray(u).size}")
    theta, v, om = x[2], x[3], x[4]
    Mv, Mw = np.diag(p.mass_matrix)
    kt, ke, r, L, md = p.torque_constant, p.emf_constant, p.r, p.L, p.m * p.d
    A = np.zeros((7, 7))
    A[0, 2], A[0, 3] = -v * math.sin(theta), math.cos(theta)
    A[1, 2], A[1, 3] = v * math.cos(theta), math.sin(theta)
    A[2, 4] = 1.0
    # (m + 2J/r^2) v' = m d omega^2 - f_v v + eta N k (i_R + i_L)/r
    A[3, 3], A[3, 4], A[3, 5], A[3, 6] = -p.f_v / Mv, 2 * md * om / Mv, kt / (r * Mv), kt / (r * Mv)
    # (I + 2JL^2/r^2) omega' = -m d omega v - f_omega omega + L eta N k (i_R - i_L)/r
    A[4, 3], A[4, 4] = -md * om / Mw, (-md * v - p.f_omega) / Mw
    A[4, 5], A[4, 6] = L * kt / (r * Mw), -L * kt / (r * Mw)
    # L_a i' = V - R_a i - k N (v +- L omega)/r
    for row, sign in ((5, 1.0), (6, -1.0)):
        A[row, 3], A[row, 4], A[row, row] = -ke / (r * p.L_a), -sign * ke * L / (r * p.L_a), -p.R_a / p.L_a
    B = np.zeros((7, 2))
    B[5, 0] = B[6, 1] = 1.0 / p.L_a
    C = np.zeros((9, 7))
    C[:7, :7] = np.eye(7)
    C[7, 3], C[7, 4] = 1 / r, L / r
    C[8, 3], C[8, 4] = 1 / r, -L / r
    return control.ss(A, B, C, np.zeros((9, 2)), states=list(PLANT_STATES), inputs=list(PLANT_INPUTS),
                      outputs=list(PLANT_OUTPUTS), name="MotorDriven_analytic")


def wheel_plant(params: MotorParams) -> control.StateSpace:
    """``(V_R, V_L) -> (i_R, i_L)`` at rest: the velocity and current rows of :func:`analytic_linearization`.

    States ``v, omega, i_R, i_L`` (the pose does not act on the drive). Exact for ``d = 0``.
    """
    full = analytic_linearization(params)
    keep, rows = [3, 4, 5, 6], [5, 6]
    return control.ss(full.A[np.ix_(keep, keep)], full.B[keep, :], full.C[np.ix_(rows, keep)], np.zeros((2, 2)),
                      states=["v", "omega", "i_R", "i_L"], inputs=list(PLANT_INPUTS), outputs=["i_R", "i_L"],
                      name="wheel_plant")


