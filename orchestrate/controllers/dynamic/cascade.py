r"""PI cascade for the motor-driven robot: backstepping torque command -> current reference -> PI -> voltages.

    ctrl = make_backstepping_current({"k": 1.0, "alpha0": 3.0, "alpha1": 0.4, "sample_time": 1e-3},
                                     setpoint=(0, 0, 0), plant=open_plant("fmus/MotorDriven_ME3.fmu"))

Plant (``modelica/WMR/Plants/MotorDriven.mo``; ``J = J_w + N^2 J_m``, ``B = (1/r)[[1, 1], [L, -L]]``)::

    L_a i' = V - R_a i - K_e B^T v,        K_e = k N        [V.s/rad]   (back EMF on the wheel speeds B^T v)
    M v' + V_m(v) v + F v = B K_t i,       K_t = eta N k    [N.m/A]     (wheel torque per ampere, gear efficiency eta)
    M = diag(m + 2J/r^2, I + 2 J L^2/r^2)  (effective: body plus wheels and reflected rotors)
    V_m(v) v = [-m d omega^2, m d omega v] (the *body* mass m, not the effective one)

The cascade (Remark 5 of the paper, then a current loop):

1. Outer loop: the torque-level backstepping law of :mod:`.backstepping` on the plant's
   *effective* model, ``B tau_d = M v_c' + V_m(v) v + F v + K_a eta + Pi^T (z~ - w J^T z)``,
   ``eta = v_c - v``. The model is :func:`effective_dynamic_model` of
   :class:`~orchestrate.controllers.dynamic.motor_model.MotorParams` (the plant's own start values, one source
   of truth): ``DynamicModel(m = M_11, I = M_22, d = m d / M_11, ...)``, so ``M`` is the
   effective mass matrix and ``m d`` (the Coriolis product) is the body's, exactly as in the plant.
2. Current reference ``i_d = tau_d / K_t`` (:func:`~.current_loop.torque_to_current`).
3. Inner loop: one PI per wheel from :func:`~.current_loop.design_current_pi` (IMC design,
   zero on the electrical pole, -3 dB ``bandwidth``; the ZOH design ``C(z) = Kp + Ki h/(z - 1)``
   when ``sample_time = h`` is given), ``V = sat(Kp e + x + v_ff)``, ``e = i_d - i``,
   ``|V| <= v_max`` (12 V rated) with back-calculation anti-windup (:class:`~.current_loop.CurrentPI`).
   ``emf_feedforward``: ``v_ff = K_e B^T v`` (wheel speeds from the measured ``v, omega``).
   The design requires ``bandwidth >= 10 x`` the outer loop's rate, taken as
   ``max(k, lambda_max(M^-1 K_a))`` [rad/s].

Why it is not exact. The outer law assumes ``tau = tau_d``; the current loop delivers
``tau = K_t i`` with ``i`` lagging ``i_d`` by about ``1/bandwidth`` (and, without the EMF
feed-forward, plateauing at ``~w_c/(w_c + p_m)`` of a ramping reference,
:mod:`.current_loop`). So ``V2 = V + eta^T M eta / 2`` obeys
``V2' = -2 k V - eta^T K_a eta + K_t eta^T B (i - i_d)``: the guarantee of :mod:`.backstepping`
holds only up to the current-tracking error (singular perturbation; the voltage-level law of
:mod:`.voltage_backstepping` removes this gap). ``V3 = V2 + L_a |i_d - i|^2 / 2`` is recorded
for comparison with that law.

Modes. *Continuous*: ``derivative`` returns ``[phi', x_R', x_L']`` (15) and the PI's
``Ki e + (sat(u) - u)/T_t``. *Sampled*: ``advance`` propagates ``phi`` in closed form with the
sampled pose held (:meth:`~.dixon.DixonRegulator.advance`) and the PI integrators exactly
with the error held (:meth:`~.current_loop.CurrentPI.advance`). A sampled run whose step
differs from the design's ``sample_time`` issues one :class:`CascadeWarning` (so does a
continuous run of a sampled design).

Measured (default scenario (-1, -1, pi/2) -> origin, k = 1, alpha0 = 3, alpha1 = 0.4, phase0
aligned, ME3, h = 1 ms, 30 s; ``benchmarks/bench_cascade.py``): settles (1 cm, 1 deg) at 13.1 s,
peak |V| 3.86 V, peak |i| 1.05 A, |i - i_d| <= 0.063 A after 50 ms (0.014 A with the EMF
feed-forward). With the limit lowered to 3, 2.5, 2 V (clipped for 2.9, 4.7, 7.0 s) it still
settles, at 12.8, 12.8, 13.7 s. Sampled at 2.5 ms, or at 10 ms on CS3 with a 50 rad/s current
loop, it settles within 0.2 s of that.

Sample time. The armature pole is ``R_a/L_a = 1076 rad/s``: the master's RK4 at ``h`` is
stable for ``1076 h < 2.78`` (h < 2.6 ms), and the PI design needs ``bandwidth h < 1``
(300 rad/s: h < 3.3 ms). Run it at ``h = 1 ms`` or below.
"""

from __future__ import annotations

import warnings
from dataclasses import fields
from typing import Any, Mapping, Sequence

import numpy as np

from orchestrate.checks import WHOLE_STEPS_REL, check_number
from orchestrate.errors import ParameterTypeError, unknown_key_message
from orchestrate.controllers.dynamic.motor_model import MotorAnalysisError, MotorParams
from orchestrate.controllers.dynamic.backstepping import BacksteppingController, BacksteppingError
from orchestrate.controllers.dynamic.current_loop import ANTI_WINDUP, RATED_VOLTAGE, CurrentLoopDesignError, PIDesign, design_current_pi
from orchestrate.controllers.dynamic.dynamics import DynamicModel
from orchestrate.controllers.dixon.gains import DixonGains
from orchestrate.controllers.block import BlockInfo

__all__ = [
    "CascadeError",
    "CascadeWarning",
    "SampleTimeCheck",
    "effective_dynamic_model",
    "motor_params_of",
    "BacksteppingCurrentController",
    "make_backstepping_current",
    "CASCADE_SIGNALS",
]


class CascadeError(BacksteppingError):
    """A cascade parameter (bandwidth, v_max, sample_time, the plant kind, ...) is unusable."""


class CascadeWarning(UserWarning):
    """The cascade runs at a step other than the one its PI was designed for."""


class SampleTimeCheck:
    """Warn once (a :class:`CascadeWarning`) when a law designed for ``sample_time`` runs otherwise.

    A law designed for a sample time runs in continuous mode, or at a step ``h`` that differs from it
    by more than ``WHOLE_STEPS_REL h`` (1e-9 h, the whole-steps rule of :mod:`orchestrate.checks`), or a
    continuous design (``sample_time`` None) runs sampled.

    Parameters
    ----------
    continuous : str
        The message for continuous mode; ``{sample_time}`` is formatted in.
    sampled : str
        The message for a sampled step; ``{sample_time}`` and ``{h}`` are formatted in.
    """

    def __init__(self, continuous: str, sampled: str) -> None:
        self.messages = continuous, sampled
        self.warned = False

    def check(self, sample_time: float | None, h: float | None = None) -> None:
        """Warn (once) if a law for ``sample_time`` runs in continuous mode (``h`` None) or at step ``h`` [s].

        Parameters
        ----------
        sample_time : float or None
            The sample time the law was designed for [s] (None: continuous).
        h : float, optional
            The step it runs at [s]; None in continuous mode.
        """
        if self.warned:
            return
        if h is None:
            if sample_time is None:
                return
        elif sample_time is not None and abs(h - sample_time) <= WHOLE_STEPS_REL * h:   # one step, as step_count decides
            return
        self.warned = True
        message = self.messages[h is not None].format(sample_time=sample_time, h=h)
        warnings.warn(message, CascadeWarning, stacklevel=3)


#: Recorded signals of :class:`BacksteppingCurrentController` (commands first).
CASCADE_SIGNALS: tuple[str, ...] = (
    "V_R", "V_L", "i_R_ref", "i_L_ref", "tau_R", "tau_L", "eta1", "eta2", "V2", "w", "z1", "z2", "zd1", "zd2",
    "delta_d", "V", "v_c", "omega_c", "v_c_dot", "omega_c_dot", "eta_i_R", "eta_i_L", "V3", "V_R_unsat", "V_L_unsat")

_GAIN_NAMES = tuple(f.name for f in fields(DixonGains))


def effective_dynamic_model(params: MotorParams) -> DynamicModel:
    """The :class:`DynamicModel` whose ``M v' + V_m v + F v = B tau`` is the MotorDriven body (wheel torques ``tau``).

    ``m -> m + 2J/r^2``, ``I -> I + 2 J L^2/r^2`` (:attr:`MotorParams.mass_matrix`) and
    ``d -> m d / (m + 2J/r^2)`` so that ``V_m`` keeps the body's ``m d`` (``Components.DiffDriveBody``).
    """
    M = params.mass_matrix
    mv, mi = float(M[0, 0]), float(M[1, 1])
    return DynamicModel(m=mv, I=mi, d=params.m * params.d / mv, r=params.r, L=params.L,
                        f_v=params.f_v, f_omega=params.f_omega)


def motor_params_of(plant, start_values: Mapping[str, float] | None = None, who: str = "controller") -> MotorParams:
    """:meth:`MotorParams.from_plant` with a one-line :class:`CascadeError` for a missing or non-motor plant."""
    if plant is None:
        raise CascadeError(f"the {who} needs the plant to read its motor parameters")
    kind = getattr(getattr(plant, "interface", None), "kind", None)
    if kind is not None and kind != "motor_driven":
        raise CascadeError(f"the {who} commands armature voltages: it needs a motor_driven plant, "
                           f"got a {kind} plant ({plant.path.name})")
    try:
        return MotorParams.from_plant(plant, start_values)
    except MotorAnalysisError as exc:
        raise CascadeError(str(exc)) from None


def _positive(value: Any, name: str) -> float:
    return check_number(value, name, low=0, low_open=True, error=CascadeError)


class BacksteppingCurrentController(BlockInfo):
    """The PI cascade of the module docstring as a co-simulation controller block.

    Parameters
    ----------
    gains : kinematic gains (13)-(17) (:class:`DixonGains`).
    motor : the plant's :class:`MotorParams` (``MotorParams.from_plant(plant)``).
    setpoint : ``(x_d, y_d, theta_d)`` [m, m, rad].
    ka : ``K_a = diag(KA1, KA2)`` [N.s/m, N.m.s/rad] or one number; ``None``: ``k M`` (effective ``M``).
    bandwidth : closed current-loop -3 dB bandwidth [rad/s] (>= 10 x the outer rate).
    phase_margin : minimum phase margin of the current loop [deg].
    sample_time : ``None`` (continuous PI design) or the sampled run's step ``h`` [s] (ZOH design).
    v_max : armature voltage limit [V] (12 V rated).
    emf_feedforward : add ``K_e B^T v`` to the PI output (and design for the ``1/(L_a s + R_a)`` plant).
    anti_windup : ``"back-calculation"`` (default), ``"clamping"`` or ``"none"``.

    Reads ``(x, y, theta, v, omega, i_R, i_L)``, commands ``(V_R, V_L)`` [V]. States
    ``[phi, x_R, x_L]``: oscillator phase [rad], PI integrators [V]. Signals
    (:data:`CASCADE_SIGNALS`): voltages, current references ``i_R_ref, i_L_ref`` [A], the
    torque command ``tau_R, tau_L`` [N.m], ``eta1, eta2, V2`` and the kinematic signals of
    :class:`~.backstepping.BacksteppingController`, the current errors ``eta_i_R, eta_i_L`` [A],
    ``V3 = V2 + L_a |eta_i|^2/2`` and the unsaturated PI outputs ``V_R_unsat, V_L_unsat`` [V].
    """

    measured_roles: tuple[str, ...] = ("x", "y", "theta", "v", "omega", "i_R", "i_L")
    command_names: tuple[str, ...] = ("V_R", "V_L")
    signal_names: tuple[str, ...] = CASCADE_SIGNALS
    n_states: int = 3

    def __init__(self, gains: DixonGains | None, motor: MotorParams, setpoint: Sequence[float] = (0.0, 0.0, 0.0), *,
                 ka: Sequence[float] | float | None = None, bandwidth: float = 300.0, phase_margin: float = 60.0,
                 sample_time: float | None = None, v_max: float = RATED_VOLTAGE, emf_feedforward: bool = False,
                 anti_windup: str = "back-calculation"):
        if not isinstance(motor, MotorParams):
            raise ParameterTypeError(f"motor must be a MotorParams, got {type(motor).__name__}")
        if not isinstance(emf_feedforward, bool):
            raise CascadeError(f"emf_feedforward must be true or false, got {emf_feedforward!r}")
        if anti_windup not in ANTI_WINDUP:
            raise CascadeError(f"anti_windup must be one of {', '.join(ANTI_WINDUP)}, got {anti_windup!r}")
        self.motor = motor
        self.model = effective_dynamic_model(motor)
        self.torque = BacksteppingController(gains, self.model, setpoint, ka=ka)
        self.gains, self.setpoint, self.ka = self.torque.gains, self.torque.setpoint, self.torque.ka
        self.v_max = _positive(v_max, "v_max")
        self.bandwidth = _positive(bandwidth, "bandwidth")
        self.sample_time = None if sample_time is None else _positive(sample_time, "sample_time")
        self.emf_feedforward = emf_feedforward
        self.outer_rate = max(float(self.gains.k), float(self.ka[0] / self.model.m), float(self.ka[1] / self.model.I))
        try:
            self.design: PIDesign = design_current_pi(motor, self.bandwidth, _positive(phase_margin, "phase_margin"),
                                                      sample_time=self.sample_time, emf_feedforward=emf_feedforward,
                                                      outer_bandwidth=self.outer_rate)
        except CurrentLoopDesignError as exc:
            raise CascadeError(f"current loop: {exc}") from None
        self.pi = self.design.current_pi(v_max=self.v_max, anti_windup=anti_windup)
        self._kt = motor.torque_constant
        self._ke = motor.emf_constant
        self._r, self._L, self._La = motor.r, motor.L, motor.L_a
        self._row = np.empty(len(self.torque.signal_names))
        self._cache_key: tuple | None = None
        self._cache: tuple[np.ndarray, np.ndarray] | None = None
        self._sample_check = SampleTimeCheck(
            "cascade PI designed for sample time {sample_time:g} s runs in continuous mode: omit sample_time for the "
            "continuous design",
            "cascade PI designed for sample time {sample_time!r} s runs at h = {h:g} s: pass sample_time = {h:g} for "
            "the ZOH design")
        self.info: dict[str, Any] = {
            "law": "backstepping-current", "ka": self.ka.tolist(), "model": self.model.as_dict(),
            "motor": motor.as_dict(), "v_max": self.v_max, "emf_feedforward": emf_feedforward,
            "anti_windup": anti_windup, "outer_rate": self.outer_rate,
            "current_pi": {k: v for k, v in self.design.summary().items() if k != "modes"}}

    def __repr__(self) -> str:
        return (f"BacksteppingCurrentController({self.gains!r}, setpoint={self.setpoint!r}, ka={self.ka.tolist()!r}, "
                f"bandwidth={self.bandwidth!r}, sample_time={self.sample_time!r}, v_max={self.v_max!r}, "
                f"emf_feedforward={self.emf_feedforward!r})")

    # -- the law ------------------------------------------------------------------------
    def _error_and_feedforward(self, t: float, measured: np.ndarray, xc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(e = i_d - i, v_ff)`` [A, V]; fills ``self._row`` with the torque-level signals."""
        key = (t, measured.tobytes(), xc.tobytes())
        if key == self._cache_key:
            return self._cache  # type: ignore[return-value]
        row = self.torque.signals(t, measured[:5], xc[:1], out=self._row)
        i = measured[5:7]
        e = np.array([row[0] / self._kt - float(i[0]), row[1] / self._kt - float(i[1])])
        if self.emf_feedforward:
            v, om = float(measured[3]), float(measured[4])
            ff = np.array([self._ke * (v + self._L * om) / self._r, self._ke * (v - self._L * om) / self._r])
        else:
            ff = np.zeros(2)
        self._cache_key, self._cache = key, (e, ff)
        return e, ff

    # -- block interface ------------------------------------------------------------------
    def initial_state(self) -> np.ndarray:
        """``[phase0, 0, 0]``."""
        return np.concatenate([self.torque.initial_state(), self.pi.initial_state()])

    def signals(self, t: float, measured: np.ndarray, xc: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Fill ``out`` with the signal row at ``t``; ``out[:2] = (V_R, V_L)`` [V], ``|V| <= v_max``."""
        if out is None:
            out = np.empty(len(self.signal_names))
        measured = np.asarray(measured, dtype=float)
        xc = np.asarray(xc, dtype=float)
        e, ff = self._error_and_feedforward(t, measured, xc)
        row = self._row
        u = self.pi.unsaturated(e, xc[1:3], ff)
        out[0], out[1] = min(max(u[0], -self.v_max), self.v_max), min(max(u[1], -self.v_max), self.v_max)
        out[2], out[3] = row[0] / self._kt, row[1] / self._kt
        out[4:20] = row[:16]
        out[20], out[21] = e
        out[22] = row[4] + 0.5 * self._La * (e[0] * e[0] + e[1] * e[1])
        out[23], out[24] = u
        return out

    def derivative(self, t: float, measured: np.ndarray, xc: np.ndarray) -> np.ndarray:
        """``[phi', x_R', x_L']`` [rad/s, V/s]: (15) and the PI with anti-windup."""
        self._sample_check.check(self.sample_time)
        measured = np.asarray(measured, dtype=float)
        xc = np.asarray(xc, dtype=float)
        e, ff = self._error_and_feedforward(t, measured, xc)
        return np.concatenate([self.torque.derivative(t, measured[:5], xc[:1]), self.pi.derivative(e, xc[1:3], ff)])

    def advance(self, t: float, h: float, measured: np.ndarray, xc: np.ndarray) -> np.ndarray:
        """``[phi, x_R, x_L]`` at ``t + h``: phase in closed form, PI integrators exactly with ``e`` held."""
        self._sample_check.check(self.sample_time, h)
        measured = np.asarray(measured, dtype=float)
        xc = np.asarray(xc, dtype=float)
        e, ff = self._error_and_feedforward(t, measured, xc)
        return np.concatenate([self.torque.advance(t, h, measured[:5], xc[:1]), self.pi.advance(e, xc[1:3], h, ff)])


def make_backstepping_current(params: Mapping[str, Any], setpoint, plant,
                              start_values: Mapping[str, float] | None = None) -> BacksteppingCurrentController:
    """Factory for ``orchestrate.scenario.run.CONTROLLERS["backstepping-current"]``: ``(params, setpoint, plant, start_values)``.

    ``params`` (the scenario's ``[controller]`` table without ``type``): the kinematic gains
    ``k, alpha0, alpha1, delta_min, phase0``; ``ka``; ``bandwidth`` [rad/s] (default 300);
    ``phase_margin`` [deg] (60); ``v_max`` [V] (12); ``emf_feedforward`` (false); ``anti_windup``;
    ``sample_time`` [s] (default none = continuous PI design; give the scenario's ``step`` for a
    sampled run). The motor parameters are the plant's start values with ``start_values`` applied.
    """
    p = dict(params)
    opts = {n: p.pop(n) for n in ("ka", "bandwidth", "phase_margin", "sample_time", "v_max", "emf_feedforward",
                                  "anti_windup") if n in p}
    gains = {n: p.pop(n) for n in _GAIN_NAMES if n in p}
    if p:
        known = _GAIN_NAMES + ("ka", "bandwidth", "phase_margin", "sample_time", "v_max", "emf_feedforward",
                               "anti_windup")
        raise CascadeError(f"backstepping-current controller: {unknown_key_message(sorted(p)[0], known)}")
    motor = motor_params_of(plant, start_values, "backstepping-current controller")
    return BacksteppingCurrentController(DixonGains(**gains), motor, setpoint, **opts)
