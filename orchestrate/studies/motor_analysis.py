r"""Linear analysis of the motor-driven robot (``WMR.Plants.MotorDriven``) with python-control.

    params = MotorParams.from_plant(open_plant("fmus/MotorDriven_ME3.fmu"))   # the FMU's start values
    G = mode_transfer_functions(params)["common"]["V->i"]                      # control.TransferFunction
    run_motor_analysis("fmus/MotorDriven_ME3.fmu", "results/motor-analysis")   # report.md/.json + PNGs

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

import argparse
import json
import math
import sys
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import control
import numpy as np

from orchestrate.errors import parse_args, report_error
from orchestrate.controllers.dynamic.current_loop import RATED_VOLTAGE
from orchestrate.controllers.dynamic.dynamics import plant_parameters, validate_parameters

__all__ = [
    "MotorAnalysisError",
    "MotorParams",
    "MOTOR_PARAMETERS",
    "MODES",
    "analytic_linearization",
    "mode_state_space",
    "mode_transfer_functions",
    "wheel_transfer_functions",
    "motor_interface",
    "wheel_plant",
    "loop_at_a_time",
    "run_motor_analysis",
    "cli_motor_analysis",
]

#: Parameter names of ``WMR.Plants.MotorDriven`` (body, then drive train), SI units.
MOTOR_PARAMETERS: tuple[str, ...] = ("m", "I", "d", "r", "L", "f_v", "f_omega",
                                     "R_a", "L_a", "k", "J_m", "J_w", "N", "eta")
#: The two decoupled modes: common (forward speed v) and differential (turn rate omega).
MODES: tuple[str, ...] = ("common", "differential")
#: Output rows of :func:`analytic_linearization` (the MotorDriven FMU's outputs).
PLANT_OUTPUTS: tuple[str, ...] = ("x", "y", "theta", "v", "omega", "i_R", "i_L", "w_R", "w_L")
PLANT_STATES: tuple[str, ...] = ("x", "y", "theta", "v", "omega", "i_R", "i_L")
PLANT_INPUTS: tuple[str, ...] = ("V_R", "V_L")
#: Rated armature voltage [V]: the open-loop steps and the PI's limit.
RATED = RATED_VOLTAGE


class MotorAnalysisError(ValueError):
    """A motor parameter is missing or out of range, or an analysis option is invalid."""


@dataclass(frozen=True)
class MotorParams:
    """Parameters of ``WMR.Plants.MotorDriven`` (SI: kg, kg.m2, m, N.s/m, N.m.s/rad, Ohm, H, N.m/A, -)."""

    m: float
    I: float  # noqa: E741 (the plant's name)
    d: float
    r: float
    L: float
    f_v: float
    f_omega: float
    R_a: float
    L_a: float
    k: float
    J_m: float
    J_w: float
    N: float
    eta: float

    def __post_init__(self) -> None:
        validate_parameters(self, positive=("m", "I", "r", "L", "R_a", "L_a", "k", "N", "eta"),
                            nonnegative=("f_v", "f_omega", "J_m", "J_w"), error=MotorAnalysisError,
                            what="motor parameter")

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
        return asdict(self)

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


def motor_interface():
    """The ``motor_driven`` interface of the project's MotorDriven FMUs, with the wheel speeds as outputs."""
    from orchestrate.plant.interface import interface_from_dict

    return interface_from_dict({"plant": "motor_driven", "outputs": {"w_R": "w_R", "w_L": "w_L"}},
                               "MotorDriven (built in)")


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


def loop_at_a_time(params: MotorParams, design) -> dict[str, float]:
    """Margins of the right wheel's current loop broken at its input with the left loop closed.

    ``L_R = C (P_RR - P_RL C P_LR/(1 + C P_LL))``, from the two-wheel plant :func:`wheel_plant`
    (ZOH-discretized for a sampled design) and the design's PI ``C``.
    """
    from orchestrate.controllers.dynamic.current_loop import loop_margins

    P = wheel_plant(params)
    if design.sample_time is not None:
        P = control.c2d(P, design.sample_time, "zoh")
    C = design.controller
    left = control.feedback(P, control.append(control.ss([], [], [], [[0.0]], P.dt), C), sign=-1)
    loop = C * left[0, 0]
    return loop_margins(loop)


# --------------------------------------------------------------------------------------
# report
# --------------------------------------------------------------------------------------
#: A moving operating point for the linearization check: (x, y, theta, v, omega, i_R, i_L), (V_R, V_L).
MOVING_POINT = ((0.3, -0.2, 0.7, 0.5, 0.8, 1.5, 0.5), (6.0, 4.0))
#: Designs the report compares: (label, sample time [s] or None, EMF feed-forward).
REPORT_DESIGNS: tuple[tuple[str, float | None, bool], ...] = (
    ("continuous", None, False),
    ("sampled h = 1 ms", 1e-3, False),
    ("sampled h = 0.1 ms", 1e-4, False),
    ("continuous + EMF feed-forward", None, True),
    ("sampled h = 1 ms + EMF feed-forward", 1e-3, True),
)
_FREQ = np.geomspace(1e-1, 3e4, 800)


def _numbers(values) -> list:
    """Poles/zeros as JSON: a real number, or ``[re, im]`` when complex."""
    out = []
    for z in np.atleast_1d(values):
        z = complex(z)
        out.append(z.real if abs(z.imag) <= 1e-9 * max(1.0, abs(z)) else [z.real, z.imag])
    return sorted(out, key=lambda v: -abs(complex(*v) if isinstance(v, list) else v))


def _tf_summary(G: control.LTI) -> dict[str, Any]:
    return {"poles": _numbers(G.poles()), "zeros": _numbers(G.zeros()), "dc_gain": float(np.real(G.dcgain()))}


def _rel_err(a: np.ndarray, b: np.ndarray) -> float:
    scale = np.abs(b).max()
    return float(np.abs(a - b).max() / scale) if scale > 0 else float(np.abs(a - b).max())


def _linearization_check(plant, params: MotorParams) -> dict[str, Any]:
    from orchestrate.plant.linearize import linearize

    out: dict[str, Any] = {}
    plant.initialize()
    try:
        for label, (x, u) in (("rest", (np.zeros(7), np.zeros(2))), ("moving", MOVING_POINT)):
            fmu = linearize(plant, 0.0, x, u, outputs=list(PLANT_OUTPUTS))
            ref = analytic_linearization(params, x, u)
            out[label] = {"x": list(map(float, x)), "u": list(map(float, u)),
                          **{f"rel_err_{m}": _rel_err(getattr(fmu, m), getattr(ref, m)) for m in "ABCD"},
                          "eigenvalues": _numbers(np.linalg.eigvals(fmu.A))}
    finally:
        plant.close()
    return out


def _fmu_closed_loop(plant, params: MotorParams, bandwidth: float, phase_margin: float,
                     outer_bandwidth: float) -> tuple[dict[str, Any], dict[str, Any]]:
    """The sampled design on the FMU itself: a current step vs the model, and a saturating step."""
    from orchestrate.controllers.dynamic.current_loop import CurrentLoopBlock, _closed_loop, _design_plant, design_current_pi, rise_time
    from orchestrate.cosim.master import simulate

    h = 1e-4 if plant.kind == "ME" else 1e-3
    d = design_current_pi(params, bandwidth, phase_margin, sample_time=h, outer_bandwidth=outer_bandwidth)
    step = 2.0
    res = simulate(plant, CurrentLoopBlock(d.current_pi(), (step, 0.0)), stop_time=0.05, step=h)
    t = res["time"]
    yc = control.step_response(_closed_loop(d.kp, d.ki, _design_plant(params, "common", False, h)[0], h), t).outputs
    yd = control.step_response(_closed_loop(d.kp, d.ki, _design_plant(params, "differential", False, h)[0], h), t).outputs
    model_R, model_L = step * (yc + yd) / 2, step * (yc - yd) / 2
    both = simulate(plant, CurrentLoopBlock(d.current_pi(), (step, step)), stop_time=0.05, step=h)
    track = {"sample_time": h, "step_A": step, "kp": d.kp, "ki": d.ki,
             "max_dev_i_R_A": float(np.abs(res["i_R"] - model_R).max()),
             "max_dev_i_L_A": float(np.abs(res["i_L"] - model_L).max()),
             "rise_time_model_s": d.rise_time, "rise_time_fmu_s": rise_time(both["time"], both["i_R"], step),
             "series": {"t": t, "i_R": res["i_R"], "model_i_R": model_R, "i_L": res["i_L"], "model_i_L": model_L}}

    t_switch, hi, lo = 0.15, 10.0, -2.0
    ref = lambda tt: (hi, hi) if tt < t_switch else (lo, lo)  # noqa: E731
    windup: dict[str, Any] = {"sample_time": h, "i_ref": [hi, lo], "t_switch": t_switch, "runs": {}}
    for aw in ("back-calculation", "clamping", "none"):
        r = simulate(plant, CurrentLoopBlock(d.current_pi(anti_windup=aw), ref), stop_time=0.5, step=h)
        tt, e = r["time"], r["i_R"] - r["i_R_ref"]
        after = tt >= t_switch
        outside = np.flatnonzero(after & (np.abs(e) > 0.02 * (hi - lo)))
        windup["runs"][aw] = {"max_abs_V": float(np.abs(np.r_[r["V_R"], r["V_L"]]).max()),
                              "recovery_time_s": float(tt[outside[-1]] - t_switch) if outside.size else 0.0,
                              "iae_after_switch_As": float(np.trapezoid(np.abs(e[after]), tt[after])),
                              "series": {"t": tt, "i_R": r["i_R"], "V_R": r["V_R"], "i_ref": r["i_R_ref"]}}
    return track, windup


def _plots(out: Path, params: MotorParams, designs: dict, track: dict | None, windup: dict | None) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    g = mode_transfer_functions(params)
    wheel = wheel_transfer_functions(params)

    def save(fig, name):
        fig.savefig(out / name, dpi=110, bbox_inches="tight")
        plt.close(fig)
        files.append(name)

    plt.figure(figsize=(8, 6))
    control.bode_plot([g["common"]["V->i"], g["differential"]["V->i"], wheel["V_R->i_R"], wheel["V_R->i_L"]], _FREQ,
                      label=["common V->i", "differential V->i", "V_R->i_R", "V_R->i_L (coupling)"],
                      title="Armature current per volt [A/V]")
    save(plt.gcf(), "bode_current.png")
    plt.figure(figsize=(8, 6))
    control.bode_plot([g["common"]["V->w"], g["differential"]["V->w"], wheel["V_R->w_R"], wheel["V_R->w_L"]], _FREQ,
                      label=["common V->w", "differential V->w", "V_R->w_R", "V_R->w_L"],
                      title="Wheel speed per volt [rad/s/V]")
    save(plt.gcf(), "bode_speed.png")

    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    t = np.linspace(0, 0.5, 2001)
    for mode, ls in (("common", "-"), ("differential", "--")):
        axes[0].plot(t, RATED * control.step_response(g[mode]["V->i"], t).outputs, ls, label=f"{mode}")
        axes[1].plot(t, RATED * control.step_response(g[mode]["V->w"], t).outputs, ls, label=f"{mode}")
    axes[0].set_ylabel("i [A]")
    axes[1].set_ylabel("w [rad/s]")
    axes[1].set_xlabel("t [s]")
    axes[0].set_title(f"Open loop: {RATED:g} V step in each mode")
    for ax in axes:
        ax.grid(True)
        ax.legend()
    save(fig, "step_open_loop.png")

    main = designs["continuous"]["design"]
    sampled = designs.get("sampled h = 1 ms", {}).get("design")
    plt.figure(figsize=(8, 6))
    systems, labels = [main.loop, main.closed_loop], ["L = C G (continuous)", "T (continuous)"]
    if sampled is not None:
        systems += [sampled.loop, sampled.closed_loop]
        labels += ["L (h = 1 ms)", "T (h = 1 ms)"]
    control.bode_plot(systems, np.geomspace(1, 3e3, 600), label=labels,
                      title=f"Current loop: PM {main.phase_margin:.1f} deg at {main.crossover:.0f} rad/s, "
                            f"bandwidth {main.bandwidth:.0f} rad/s")
    save(plt.gcf(), "bode_current_loop.png")

    fig, ax = plt.subplots(figsize=(8, 4.5))
    for label, entry in designs.items():
        d = entry.get("design")
        if d is None:
            continue
        tt, y = d.step_response(np.arange(0.0, 0.04, d.sample_time) if d.sample_time else np.linspace(0, 0.04, 2001))
        ax.step(tt, y, where="post", label=label) if d.sample_time else ax.plot(tt, y, label=label)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("i / i_ref")
    ax.set_title("Closed current loop: unit step (common mode)")
    ax.grid(True)
    ax.legend(fontsize=8)
    save(fig, "step_current_loop.png")

    if track is not None:
        s = track["series"]
        fig, ax = plt.subplots(figsize=(8, 4.5))
        ax.plot(s["t"], s["i_R"], label="FMU i_R")
        ax.plot(s["t"], s["model_i_R"], "--", label="model (T_c + T_D)/2")
        ax.plot(s["t"], s["i_L"], label="FMU i_L")
        ax.plot(s["t"], s["model_i_L"], "--", label="model (T_c - T_D)/2")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("current [A]")
        ax.set_title(f"MotorDriven FMU, sampled PI at h = {track['sample_time']:g} s: {track['step_A']:g} A step on i_R_ref")
        ax.grid(True)
        ax.legend()
        save(fig, "fmu_current_step.png")
    if windup is not None:
        fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
        for aw, run in windup["runs"].items():
            s = run["series"]
            axes[0].plot(s["t"], s["i_R"], label=aw)
            axes[1].plot(s["t"], s["V_R"], label=aw)
        axes[0].plot(s["t"], s["i_ref"], "k:", label="i_ref")
        axes[0].set_ylabel("i_R [A]")
        axes[1].set_ylabel("V_R [V]")
        axes[1].set_xlabel("t [s]")
        axes[0].set_title("Saturating current step on the FMU: anti-windup")
        for ax in axes:
            ax.grid(True)
            ax.legend()
        save(fig, "anti_windup.png")
    return files


def run_motor_analysis(plant_path: str | Path | None = None, out_dir: str | Path = "results/motor-analysis", *,
                       interface=None, bandwidth: float = 300.0, phase_margin: float = 60.0,
                       outer_bandwidth: float = 1.0, plots: bool = True, fmu_checks: bool = True) -> dict[str, Any]:
    """Analyse the motor stage of ``plant_path`` and write ``report.md``, ``report.json`` and PNGs to ``out_dir``.

    Parameters come from the FMU's start values; ``interface`` (a PlantInterface or TOML path,
    default: the TOML beside the FMU or the project's names) maps the motor_driven roles. The
    linearization check needs an ME FMU with directional derivatives (FMI 3 or 2); the closed-loop checks (``fmu_checks``) run the
    sampled PI on the FMU with the project's master. Returns the report as a dict (what
    ``report.json`` holds).
    """
    from orchestrate.controllers.dynamic.current_loop import CurrentLoopDesignError, design_current_pi
    from orchestrate.plant.adapter import open_plant
    from orchestrate.scenario.run import ensure_project_fmu
    from orchestrate.scenario.scenario import PROJECT_FMU_DIR

    path = Path(plant_path) if plant_path is not None else PROJECT_FMU_DIR / "MotorDriven_ME3.fmu"
    path = ensure_project_fmu(path)
    plant = open_plant(path, interface)
    if plant.interface.kind != "motor_driven":
        raise MotorAnalysisError(f"{path.name} is a {plant.interface.kind} plant, the motor analysis needs motor_driven")
    params = MotorParams.from_plant(plant)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)

    report: dict[str, Any] = {"plant": str(path), "parameters": params.as_dict(), "derived": {
        "J": params.J, "M_v": float(params.mass_matrix[0, 0]), "M_omega": float(params.mass_matrix[1, 1]),
        "torque_constant_eta_N_k": params.torque_constant, "emf_constant_k_N": params.emf_constant,
        "electrical_pole_R_a_over_L_a": params.electrical_pole,
        "mode_inertia": {m: params.mode_inertia(m) for m in MODES},
        "mode_damping": {m: params.mode_damping(m) for m in MODES}}}
    if plant.kind == "ME" and plant.provides_directional_derivatives:
        report["linearization"] = _linearization_check(plant, params)
    else:
        report["linearization"] = (f"skipped: needs a Model Exchange FMU with directional derivatives "
                                   f"({plant.kind}, FMI {plant.fmi_version})")

    g = mode_transfer_functions(params)
    wheel = wheel_transfer_functions(params)
    report["modes"] = {m: {k: _tf_summary(G) for k, G in g[m].items()} for m in MODES}
    report["wheel"] = {k: _tf_summary(G) for k, G in wheel.items()}
    band = _FREQ[_FREQ >= 1.0]
    ratio = np.abs(wheel["V_R->i_L"](1j * band)) / np.abs(wheel["V_R->i_R"](1j * band))
    at_bw = abs(wheel["V_R->i_L"](1j * bandwidth)) / abs(wheel["V_R->i_R"](1j * bandwidth))
    report["wheel"]["coupling_ratio_i"] = {"max_above_1_rad_s": float(ratio.max()), "at_rad_s": float(band[ratio.argmax()]),
                                           "at_bandwidth": float(at_bw), "bandwidth": bandwidth}
    t_ol = np.linspace(0, 2.0, 8001)
    report["open_loop_step"] = {}
    for m in MODES:
        si_w = control.step_info(RATED * g[m]["V->w"], t_ol)
        si_i = control.step_info(RATED * g[m]["V->i"], t_ol)
        report["open_loop_step"][m] = {
            "V": RATED, "w_final_rad_s": float(RATED * g[m]["V->w"].dcgain()),
            "w_rise_time_s": float(si_w["RiseTime"]), "w_settling_time_s": float(si_w["SettlingTime"]),
            "i_peak_A": float(si_i["Peak"]), "i_peak_time_s": float(si_i["PeakTime"]),
            "i_final_A": float(RATED * g[m]["V->i"].dcgain())}
    report["open_loop_step"]["common"]["v_final_m_s"] = report["open_loop_step"]["common"]["w_final_rad_s"] * params.r

    designs: dict[str, dict[str, Any]] = {}
    for label, h, ff in REPORT_DESIGNS:
        try:
            d = design_current_pi(params, bandwidth, phase_margin, sample_time=h, emf_feedforward=ff,
                                  outer_bandwidth=outer_bandwidth)
        except CurrentLoopDesignError as exc:
            if label == "continuous":
                raise
            designs[label] = {"error": str(exc)}
            continue
        designs[label] = {"design": d, **d.summary(), "step_info": d.step_info(),
                          "plateau": float(np.interp(10.0 / d.bandwidth, *d.step_response())),
                          "loop_at_a_time": loop_at_a_time(params, d) if not ff else None,
                          "separation": d.bandwidth / outer_bandwidth}
    report["current_loop"] = {k: {kk: vv for kk, vv in v.items() if kk != "design"} for k, v in designs.items()}
    report["current_loop_requirements"] = {"bandwidth": bandwidth, "phase_margin_min": phase_margin,
                                           "outer_bandwidth": outer_bandwidth, "v_max": RATED}
    track = windup = None
    if fmu_checks:
        try:
            track, windup = _fmu_closed_loop(plant, params, bandwidth, phase_margin, outer_bandwidth)
        except CurrentLoopDesignError as exc:
            report["fmu_checks"] = f"skipped: {exc}"
        else:
            report["fmu_current_step"] = {k: v for k, v in track.items() if k != "series"}
            report["fmu_anti_windup"] = {**{k: v for k, v in windup.items() if k != "runs"},
                                         "runs": {aw: {k: v for k, v in r.items() if k != "series"}
                                                  for aw, r in windup["runs"].items()}}
    report["files"] = ["report.md", "report.json"] + (_plots(out, params, designs, track, windup) if plots else [])
    (out / "report.json").write_text(json.dumps(report, indent=2, default=_json_default) + "\n")
    (out / "report.md").write_text(_markdown(report, params))
    return report


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    raise TypeError(type(o).__name__)


def _fmt(v, spec: str = ".4g") -> str:
    if v is None:
        return "-"
    if isinstance(v, list):
        return f"{v[0]:{spec}} {'+' if v[1] >= 0 else '-'} {abs(v[1]):{spec}}j"
    if isinstance(v, float) and math.isinf(v):
        return "inf"
    return f"{v:{spec}}"


def _markdown(rep: dict[str, Any], params: MotorParams) -> str:
    L: list[str] = []
    add = L.append
    add(f"# Motor stage analysis: {Path(rep['plant']).name}\n")
    add("Generated by `wmr-cosim motor-analysis` (`orchestrate/motor_analysis.py`). Parameters are the FMU's "
        "start values; every transfer function, margin and step response is computed with python-control.\n")
    add("## Parameters\n")
    add("| name | value | | derived | value |")
    add("|---|---|---|---|---|")
    der = rep["derived"]
    derived = [("J = J_w + N^2 J_m [kg.m2]", der["J"]), ("M_v = m + 2J/r^2 [kg]", der["M_v"]),
               ("M_omega = I + 2JL^2/r^2 [kg.m2]", der["M_omega"]), ("eta N k [N.m/A]", der["torque_constant_eta_N_k"]),
               ("k N [V.s/rad]", der["emf_constant_k_N"]), ("R_a/L_a [rad/s]", der["electrical_pole_R_a_over_L_a"]),
               ("J_e common [kg.m2]", der["mode_inertia"]["common"]),
               ("J_e differential [kg.m2]", der["mode_inertia"]["differential"]),
               ("b_e common [N.m.s/rad]", der["mode_damping"]["common"]),
               ("b_e differential [N.m.s/rad]", der["mode_damping"]["differential"])]
    items = list(rep["parameters"].items())
    for i in range(max(len(items), len(derived))):
        left = f"{items[i][0]} | {items[i][1]:.6g}" if i < len(items) else " | "
        right = f"{derived[i][0]} | {derived[i][1]:.6g}" if i < len(derived) else " | "
        add(f"| {left} | | {right} |")
    add("")
    add("## Model: what is exact\n")
    add("In the sum/difference coordinates `V_c = (V_R+V_L)/2`, `V_D = (V_R-V_L)/2` (same for `i` and the wheel "
        "speeds, `w_c = v/r`, `w_D = L omega/r`) the drive is two independent single-wheel drives "
        "`L_a i' = V - R_a i - kN w`, `J_e w' + b_e w = eta N k i`. This is **exact** for `d = 0` at every "
        "operating point and for `d != 0` at rest; the per-wheel transfer functions `V_R->i_R = (G_c+G_D)/2`, "
        "`V_R->i_L = (G_c-G_D)/2` are then exact too. Treating each wheel as an independent drive (dropping "
        "`(G_c-G_D)/2`) is an **approximation**, exact only if `I = m L^2`; for `d != 0` away from rest the modes "
        "couple through `2 m d omega0`, `m d omega0`, `m d v0`.")
    if params.d != 0:
        add(f"\n**This plant has d = {params.d:g} m**: the mode models hold at rest only.")
    add("")
    lin = rep["linearization"]
    add("## FMU linearization vs the analytic model\n")
    if isinstance(lin, str):
        add(lin + "\n")
    else:
        add("`orchestrate.plant.linearize.linearize` (the FMU's directional derivatives) against `analytic_linearization`; "
            "max |difference| / max |entry| per matrix:\n")
        add("| point | A | B | C | D | eigenvalues of A |")
        add("|---|---|---|---|---|---|")
        for label, v in lin.items():
            eig = ", ".join(_fmt(e) for e in v["eigenvalues"])
            add(f"| {label} | {v['rel_err_A']:.1e} | {v['rel_err_B']:.1e} | {v['rel_err_C']:.1e} | "
                f"{v['rel_err_D']:.1e} | {eig} |")
        add(f"\nmoving point: x = {lin['moving']['x']}, u = {lin['moving']['u']}\n")
    add("## Open-loop transfer functions\n")
    add("| transfer function | poles [rad/s] | zeros [rad/s] | DC gain |")
    add("|---|---|---|---|")
    for m in MODES:
        for k, v in rep["modes"][m].items():
            unit = "A/V" if k.endswith("i") else "rad/s/V"
            add(f"| {m} {k} | {', '.join(_fmt(p) for p in v['poles'])} | {', '.join(_fmt(z) for z in v['zeros']) or '-'} "
                f"| {v['dc_gain']:.4g} {unit} |")
    for k, v in rep["wheel"].items():
        if k.startswith("coupling"):
            continue
        unit = "A/V" if k.split("->")[1].startswith("i") else "rad/s/V"
        add(f"| {k} (V_L = 0) | {', '.join(_fmt(p) for p in v['poles'])} | "
            f"{', '.join(_fmt(z) for z in v['zeros']) or '-'} | {v['dc_gain']:.4g} {unit} |")
    c = rep["wheel"]["coupling_ratio_i"]
    add(f"\nCross-coupling `|V_R->i_L| / |V_R->i_R|`: {c['at_bandwidth']:.3g} at the current-loop bandwidth "
        f"{c['bandwidth']:g} rad/s, at most {c['max_above_1_rad_s']:.3g} above 1 rad/s (at {c['at_rad_s']:.3g} rad/s; "
        "near DC both currents vanish with the back EMF): the error of treating the wheels as independent drives. "
        "Plots: `bode_current.png`, `bode_speed.png`.\n")
    add(f"Open-loop {RATED:g} V step (`step_open_loop.png`, `control.step_info`):\n")
    add("| mode | final w [rad/s] | w rise time [s] | w settling time (2 %) [s] | peak i [A] at [s] | final i [A] |")
    add("|---|---|---|---|---|---|")
    for m in MODES:
        o = rep["open_loop_step"][m]
        add(f"| {m} | {o['w_final_rad_s']:.4g} | {o['w_rise_time_s']:.4g} | {o['w_settling_time_s']:.4g} | "
            f"{o['i_peak_A']:.4g} at {o['i_peak_time_s']:.3g} | {o['i_final_A']:.3g} |")
    add(f"\nCommon mode at {RATED:g} V: v = {rep['open_loop_step']['common']['v_final_m_s']:.4g} m/s.\n")
    req = rep["current_loop_requirements"]
    add("## Current loop (PI per wheel)\n")
    add(f"Requirements: closed-loop bandwidth {req['bandwidth']:g} rad/s (>= 10x the outer loop's "
        f"{req['outer_bandwidth']:g} rad/s), phase margin >= {req['phase_margin_min']:g} deg, |V| <= {req['v_max']:g} V. "
        "Design (`orchestrate/controllers/current_loop.py`): PI zero on the electrical pole of the common-mode plant, "
        "Kp solved for the bandwidth (`control.bandwidth`); margins from the loop's state-space frequency response "
        "(`loop_margins`; `control.stability_margins` agrees where its transfer-function conversion is well "
        "conditioned). Loop-at-a-time: the right loop broken, the left one closed. The sampled "
        "designs use the ZOH plant and the PI `Kp + Ki h/(z-1)` that `CurrentPI` implements.\n")
    add("| design | Kp [V/A] | Ki [V/(A s)] | Ki/Kp [rad/s] | bandwidth c / D [rad/s] | crossover [rad/s] | PM [deg] "
        "| GM | PM, GM loop-at-a-time | rise time [ms] | i at 10/bw |")
    add("|---|---|---|---|---|---|---|---|---|---|---|")
    for label, v in rep["current_loop"].items():
        if "error" in v:
            add(f"| {label} | infeasible: {v['error']} |||||||||| ")
            continue
        lat = v["loop_at_a_time"]
        lat_s = "-" if lat is None else f"{lat['phase_margin']:.1f}, {_fmt(lat['gain_margin'], '.3g')}"
        add(f"| {label} | {v['kp']:.4g} | {v['ki']:.4g} | {v['zero']:.4g} | {v['modes']['common']['bandwidth']:.1f} / "
            f"{v['modes']['differential']['bandwidth']:.1f} | {v['crossover']:.1f} | {v['phase_margin']:.1f} | "
            f"{_fmt(v['gain_margin'], '.3g')} | {lat_s} | {1e3 * v['rise_time']:.3g} | {v['plateau']:.3f} |")
    add("\nWithout EMF feed-forward the back EMF of the accelerating robot is a ramp disturbance: the current "
        "plateaus at `i at 10/bw` of its reference (about `w_c/(w_c + p_m)`, `p_m` the ~16 rad/s mechanical pole) "
        "and reaches it only with the friction time constant, so `control.step_info` gives no 2 % settling time. "
        "With `V += k N w` (measured wheel speed) the plant is `1/(L_a s + R_a)` for both wheels at every "
        "operating point and the loop is first order. Plots: `bode_current_loop.png`, `step_current_loop.png`.\n")
    if "fmu_current_step" in rep:
        f = rep["fmu_current_step"]
        add("## On the FMU\n")
        add(f"Sampled PI (h = {f['sample_time']:g} s, Kp = {f['kp']:.4g}, Ki = {f['ki']:.4g}) on the FMU through "
            f"`orchestrate.cosim.master`, {f['step_A']:g} A step on `i_R_ref` (`i_L_ref = 0`): max |i_R - model| = "
            f"{f['max_dev_i_R_A']:.2g} A, max |i_L - model| = {f['max_dev_i_L_A']:.2g} A (model: the discrete "
            f"closed loops, `(T_c +- T_D)/2`). Equal steps on both wheels: rise time {1e3 * f['rise_time_fmu_s']:.3g} ms "
            f"on the FMU, {1e3 * f['rise_time_model_s']:.3g} ms designed (`fmu_current_step.png`).\n")
        w = rep["fmu_anti_windup"]
        add(f"Saturating step {w['i_ref'][0]:g} A -> {w['i_ref'][1]:g} A at t = {w['t_switch']:g} s on both wheels "
            "(`anti_windup.png`); recovery = last time after the switch with |i - i_ref| > 2 % of the step:\n")
        add("| anti-windup | max abs V [V] | recovery [ms] | IAE after switch [A s] |")
        add("|---|---|---|---|")
        for aw, r in w["runs"].items():
            add(f"| {aw} | {r['max_abs_V']:.4g} | {1e3 * r['recovery_time_s']:.4g} | {r['iae_after_switch_As']:.3g} |")
        add("")
    elif "fmu_checks" in rep:
        add(f"## On the FMU\n\n{rep['fmu_checks']}\n")
    return "\n".join(L) + "\n"


def cli_motor_analysis(argv: Sequence[str] | None = None) -> int:
    """``wmr-cosim motor-analysis [--plant FMU] [--out DIR] ...``: 0 on success, 2 on bad input."""
    from orchestrate.controllers.dynamic.current_loop import CurrentLoopDesignError
    from orchestrate.plant.interface import InterfaceError
    from orchestrate.plant.linearize import LinearizationError
    from orchestrate.cosim.master import SimulationError
    from orchestrate.plant.adapter import PlantError

    p = argparse.ArgumentParser(prog="wmr-cosim motor-analysis",
                                description="Linear analysis of the motor-driven plant and design of the PI current loop.")
    p.add_argument("--plant", type=Path, default=None, help="MotorDriven FMU (default: the project's fmus/MotorDriven_ME3.fmu)")
    p.add_argument("--interface", help="interface TOML mapping roles to the FMU's variables")
    p.add_argument("--out", type=Path, default=Path("results/motor-analysis"), help="output folder (default results/motor-analysis)")
    p.add_argument("--bandwidth", type=float, default=300.0, help="closed current-loop bandwidth [rad/s] (default 300)")
    p.add_argument("--phase-margin", type=float, default=60.0, dest="phase_margin", help="minimum phase margin [deg] (default 60)")
    p.add_argument("--outer-bandwidth", type=float, default=1.0, dest="outer_bandwidth",
                   help="bandwidth of the outer (kinematic) loop [rad/s] (default 1)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("--no-fmu-checks", action="store_true", help="skip the closed-loop runs on the FMU")
    args = parse_args(p, argv)
    if isinstance(args, int):
        return args
    try:
        rep = run_motor_analysis(args.plant, args.out, interface=args.interface, bandwidth=args.bandwidth,
                                 phase_margin=args.phase_margin, outer_bandwidth=args.outer_bandwidth,
                                 plots=not args.no_plots, fmu_checks=not args.no_fmu_checks)
    except (MotorAnalysisError, CurrentLoopDesignError, LinearizationError, PlantError, InterfaceError,
            SimulationError, OSError) as exc:
        return report_error(exc)
    d = rep["current_loop"]["continuous"]
    print(f"{args.out}/report.md: Kp = {d['kp']:.4g} V/A, Ki = {d['ki']:.4g} V/(A s), bandwidth {d['bandwidth']:.1f} rad/s, "
          f"PM {d['phase_margin']:.1f} deg")
    return 0


if __name__ == "__main__":
    sys.exit(cli_motor_analysis(sys.argv[1:]))
