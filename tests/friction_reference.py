"""An independent reference of ``WMR.Plants.MotorDrivenFriction``: numpy + ``scipy.integrate.solve_ivp``
with event functions for the mode switches, written from the physics, not from the Modelica.

What makes it independent of the model and the compiler:

* the body is integrated in its own coordinates ``[x, y, theta, v, omega, i_R, i_L]`` (the model
  integrates the wheel speeds), with the mass matrix ``diag(m + 2J/r^2, I + 2JL^2/r^2)`` of
  ``MotorDriven``;
* a stuck wheel is a constraint ``w' = 0`` with its friction torque as a Lagrange multiplier:
  the accelerations and the holding torques come from one linear (KKT) system solved by
  ``numpy.linalg.solve``, not from the model's closed-form 2x2 solution;
* the modes are a hybrid automaton, the ideal element of the Modelica Standard Library
  (``BearingFriction``): a sliding wheel sticks when its speed crosses zero (the speed is then set
  to exactly zero, which the model cannot do: it has no ``reinit``) if the holding torque is within
  ``tau_S``; a stuck wheel breaks away when ``|holding torque|`` reaches ``tau_S``. When wheels are
  at rest the modes are the first consistent assignment of {stuck, forward, backward} (an
  enumeration of the complementarity problem, stuck preferred), where the model runs its event
  iteration over the two wheels' modes.

Inputs are the armature voltage *commands* as functions of time, limited to ``+-V_max`` here
(``np.clip``); their discontinuities and the limit crossings are passed as ``breaks`` / found
as events.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
from scipy.integrate import solve_ivp

__all__ = ["FRICTION_PARAMETERS", "FrictionRobot", "parameters_of_fmu", "simulate_reference"]

#: Parameter names of the model (body, drive train, friction and amplifier), SI units.
FRICTION_PARAMETERS = ("m", "I", "d", "r", "L", "f_v", "f_omega", "R_a", "L_a", "k", "J_m", "J_w", "N", "eta",
                       "tau_C", "tau_S", "c_w", "V_max")


def parameters_of_fmu(path) -> dict[str, float]:
    """The parameters' start values declared in the FMU's modelDescription.xml (the values it runs with)."""
    from fmpy import read_model_description

    md = read_model_description(str(path))
    values = {v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter"}
    return {name: values[name] for name in FRICTION_PARAMETERS}


@dataclass(frozen=True)
class FrictionRobot:
    """The friction robot's physics, parameters as in the model (``p`` a dict of :data:`FRICTION_PARAMETERS`)."""

    p: dict

    @property
    def J(self) -> float:
        return self.p["J_w"] + self.p["N"] ** 2 * self.p["J_m"]

    @property
    def M(self) -> np.ndarray:
        """Body mass matrix in ``[v, omega]`` with the wheels' and rotors' inertia."""
        p, J = self.p, self.J
        return np.diag([p["m"] + 2 * J / p["r"] ** 2, p["I"] + 2 * J * p["L"] ** 2 / p["r"] ** 2])

    @property
    def B(self) -> np.ndarray:
        """Generalized force ``[F; T]`` of the wheel torques ``[tau_R; tau_L]``."""
        r, L = self.p["r"], self.p["L"]
        return np.array([[1.0, 1.0], [L, -L]]) / r

    @property
    def W(self) -> np.ndarray:
        """Wheel speeds ``[w_R; w_L] = W [v; omega]``."""
        r, L = self.p["r"], self.p["L"]
        return np.array([[1.0, L], [1.0, -L]]) / r

    def voltages(self, v_cmd: np.ndarray) -> np.ndarray:
        return np.clip(v_cmd, -self.p["V_max"], self.p["V_max"])

    def solve(self, s: np.ndarray, v_cmd: np.ndarray, modes: Sequence[int]):
        """``(xdot, tau_f)`` in the modes (+1 forward, 0 stuck, -1 backward for each wheel).

        Unknowns ``[v', omega', f_R, f_L]``: ``M [v'; omega'] + c = B (tau_m - f)`` and for each wheel
        either ``f = sign tau_C + c_w w`` (sliding) or ``W_row [v'; omega'] = 0`` (stuck).
        """
        p = self.p
        _, _, th, v, om, iR, iL = s
        V = self.voltages(v_cmd)
        w = self.W @ np.array([v, om])
        tau_m = p["eta"] * p["N"] * p["k"] * np.array([iR, iL])
        c = np.array([p["f_v"] * v - p["m"] * p["d"] * om ** 2, p["f_omega"] * om + p["m"] * p["d"] * om * v])
        A = np.zeros((4, 4))
        b = np.zeros(4)
        A[:2, :2] = self.M
        A[:2, 2:] = self.B                     # + B f on the left
        b[:2] = self.B @ tau_m - c
        for j, mode in enumerate(modes):
            if mode == 0:
                A[2 + j, :2] = self.W[j]
            else:
                A[2 + j, 2 + j] = 1.0
                b[2 + j] = mode * p["tau_C"] + p["c_w"] * w[j]
        sol = np.linalg.solve(A, b)
        acc, f = sol[:2], sol[2:]
        di = (V - p["R_a"] * np.array([iR, iL]) - p["k"] * p["N"] * w) / p["L_a"]
        xdot = np.array([v * math.cos(th), v * math.sin(th), om, acc[0], acc[1], di[0], di[1]])
        return xdot, f

    def wheel_speeds(self, s: np.ndarray) -> np.ndarray:
        return self.W @ s[3:5]

    def consistent_modes(self, s: np.ndarray, v_cmd: np.ndarray, at_rest: Sequence[int],
                         breaking: Sequence[int] = ()) -> tuple[int, int]:
        """The modes at ``s``: moving wheels slide with their motion; the wheels ``at_rest`` (speed zero)
        take the first consistent assignment -- stuck if ``|f| <= tau_S``; sliding ``sigma`` if the
        torque to hold it exceeds ``tau_S`` towards ``sigma`` and its acceleration has that sign --
        stuck preferred. A wheel in ``breaking`` has just reached ``tau_S`` (an event): it slides."""
        w = self.wheel_speeds(s)
        fixed = [0 if j in at_rest else int(np.sign(w[j])) for j in range(2)]
        if not at_rest:
            return tuple(fixed)
        options = sorted(itertools.product((0, 1, -1), repeat=len(at_rest)), key=lambda c: -c.count(0))
        limit = self.p["tau_S"]
        for choice in options:
            modes = list(fixed)
            for j, m in zip(at_rest, choice):
                modes[j] = m
            xdot, f = self.solve(s, v_cmd, modes)
            acc_w = self.W @ xdot[3:5]
            ok = True
            for j, m in zip(at_rest, choice):
                if m == 0:
                    ok &= j not in breaking and abs(f[j]) <= limit
                else:
                    held = list(modes)
                    held[j] = 0
                    hold = self.solve(s, v_cmd, held)[1][j]
                    ok &= (m * acc_w[j] > 0) and (m * hold >= limit * (1 - 1e-9) if j in breaking else m * hold > limit)
            if ok:
                return tuple(modes)
        raise RuntimeError(f"no consistent friction mode at state {s}")


def simulate_reference(p: dict, v_cmd: Callable[[float], np.ndarray], t_out: np.ndarray,
                       breaks: Sequence[float] = (), rtol: float = 1e-10, atol: float = 1e-12,
                       max_events: int = 10000) -> dict[str, np.ndarray]:
    """Run the reference from rest over ``t_out``; ``breaks`` are the times where ``v_cmd`` jumps.

    Returns the model's signals at ``t_out`` (``x, y, theta, v, omega, w_R, w_L, i_R, i_L,
    V_R_applied, V_L_applied, tau_f_R, tau_f_L, stuck_R, stuck_L``) and ``events``, the times of the
    mode switches. Between events the modes are fixed; each segment is DOP853 with dense output.
    """
    robot = FrictionRobot(dict(p))
    t_end = float(t_out[-1])
    cuts = sorted({float(b) for b in breaks if 0.0 < b < t_end} | {t_end})
    s = np.zeros(7)
    t = 0.0
    modes = robot.consistent_modes(s, v_cmd(t), (0, 1))
    pieces: list[tuple[float, float, object, tuple[int, int]]] = []
    events: list[float] = []
    n_events = 0
    while t < t_end:
        t_next = next(c for c in cuts if c > t)
        vm = p["V_max"]
        t_last = float(np.nextafter(t_next, -np.inf))

        def u(tt, t0=t, t_last=t_last):                 # the command of this segment (no value after its end)
            return v_cmd(min(max(tt, t0), t_last))

        def rhs(tt, ss, modes=modes, u=u):
            return robot.solve(ss, u(tt), modes)[0]

        funcs = []
        for j, m in enumerate(modes):
            if m != 0:                                 # a sliding wheel reaching zero speed
                ev = (lambda tt, ss, j=j: robot.wheel_speeds(ss)[j])
                ev.direction = -m
            else:                                      # a stuck wheel's holding torque reaching tau_S
                ev = (lambda tt, ss, j=j, modes=modes, u=u: abs(robot.solve(ss, u(tt), modes)[1][j]) - p["tau_S"])
                ev.direction = 1
            ev.terminal = True
            funcs.append(ev)
        for j in range(2):                             # the amplifier limit (a kink of the input)
            for sign in (1.0, -1.0):
                if u(t)[j] == sign * vm:               # a command held at the limit: no crossing to find
                    continue
                ev = (lambda tt, ss, j=j, sign=sign, u=u: u(tt)[j] - sign * vm)
                ev.terminal = True
                funcs.append(ev)
        sol = solve_ivp(rhs, (t, t_next), s, method="DOP853", rtol=rtol, atol=atol, events=funcs,
                        dense_output=True)
        if sol.status < 0:
            raise RuntimeError(sol.message)
        t1 = float(sol.t[-1])
        pieces.append((t, t1, sol.sol, modes))
        s = sol.y[:, -1].copy()
        fired = [j for j in range(2) if sol.status == 1 and len(sol.t_events[j]) and sol.t_events[j][-1] == t1]
        # stuck wheels, and sliding wheels that reached zero, are at exactly zero speed
        w = robot.wheel_speeds(s)
        at_rest = [j for j, m in enumerate(modes) if m == 0 or j in fired]
        for j in at_rest:
            w[j] = 0.0
        s[3:5] = np.linalg.solve(robot.W, w)
        if sol.status == 1:
            n_events += 1
            if n_events > max_events:
                raise RuntimeError("too many events in the reference")
        breaking = [j for j in fired if modes[j] == 0]
        new = robot.consistent_modes(s, v_cmd(t1), at_rest, breaking)   # v_cmd(t1): the value after a jump at t1
        if new != modes:
            events.append(t1)
        modes = new
        t = t1
    return _signals(robot, pieces, np.asarray(t_out, dtype=float), v_cmd) | {"events": np.array(events)}


def _signals(robot: FrictionRobot, pieces, t_out: np.ndarray, v_cmd) -> dict[str, np.ndarray]:
    names = ("x", "y", "theta", "v", "omega", "w_R", "w_L", "i_R", "i_L", "V_R_applied", "V_L_applied",
             "tau_f_R", "tau_f_L", "stuck_R", "stuck_L")
    out = {n: np.empty(t_out.size) for n in names}
    k = 0
    for i, t in enumerate(t_out):
        # the piece that covers t; at a switching time the later piece (the after-event value)
        while k + 1 < len(pieces) and t >= pieces[k + 1][0]:
            k += 1
        t0, t1, dense, modes = pieces[k]
        s = dense(min(max(t, t0), t1))
        _, f = robot.solve(s, v_cmd(t), modes)
        w = robot.wheel_speeds(s)
        V = robot.voltages(v_cmd(t))
        row = dict(x=s[0], y=s[1], theta=s[2], v=s[3], omega=s[4], w_R=w[0], w_L=w[1], i_R=s[5], i_L=s[6],
                   V_R_applied=V[0], V_L_applied=V[1], tau_f_R=f[0], tau_f_L=f[1],
                   stuck_R=float(modes[0] == 0), stuck_L=float(modes[1] == 0))
        for n in names:
            out[n][i] = row[n]
    return out
