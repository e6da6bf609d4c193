r"""PI current (torque) loop of each drive motor: design with python-control, and the PI block.

    design = design_current_pi(params, bandwidth=300.0, phase_margin=60.0)           # continuous
    design = design_current_pi(params, 300.0, 60.0, sample_time=1e-3)                # sampled at h
    pi = design.current_pi()                 # CurrentPI: saturated at +-12 V, anti-windup
    V = pi.update(i_ref, i_meas, h)          # sampled use (the object keeps its integrators)

Plant of one loop. With identical PIs on both wheels the two loops split exactly into the
common and differential modes of :mod:`orchestrate.controllers.dynamic.motor_model` (``d = 0``): the closed
loop is ``T_c`` for equal references, ``T_D`` for opposite ones, ``(T_c + T_D)/2`` from
``i_R_ref`` to ``i_R`` with ``i_L_ref = 0``. The design uses the common-mode plant
``G(s) = (J_e s + b_e)/Delta(s)`` (``mode="common"``); the margins of both modes are reported.

Design rule (IMC / pole-zero cancellation; python-control models throughout):

* PI ``C(s) = Kp + Ki/s``; its zero ``Ki/Kp`` is put on the electrical pole ``p_e`` of ``G``
  (about ``R_a/L_a``), so ``L(s) = C G ~ (Kp/L_a)/s`` around crossover and
  ``T ~ 1/(1 + s L_a/Kp)``: no overshoot, phase margin near 90 deg.
* ``Kp`` is then solved (Brent) so that the closed loop's -3 dB bandwidth
  (``control.bandwidth``; :func:`loop_bandwidth` for discrete loops) equals the requested one.
* ``phase_margin`` is a *floor*, checked with :func:`loop_margins`: a PI adds at most 90 deg
  of lag and the plant lags only ``atan(w_c/p_e)`` (16 deg at 300 rad/s), so a margin as low
  as 60 deg is not reachable at these bandwidths (with this plant even ``w h = 0.9`` keeps
  75 deg). :class:`CurrentLoopDesignError` if it is not met, or if ``w h >= 1``.
* Sampled (``sample_time = h``): the plant is the ZOH discretization ``c2d(G, h, "zoh")`` and
  the PI is the one :class:`CurrentPI` implements with the error held over the step,
  ``C(z) = Kp + Ki h/(z - 1)``; the zero cancels the discrete pole, ``Ki = Kp (1 - e^{-p_e h})/h``.
  Use it for sampled control: the continuous gains run at h = 1 ms (``p_e h ~ 1``, the zero no
  longer cancels) give a 36 % shorter rise time than designed on the FMU.

Without EMF feed-forward the back EMF of an accelerating robot is a ramp disturbance that a PI
follows with a constant error: the current settles at ``w_c/(w_c + p_m)`` of its reference
(``p_m`` the mechanical pole, ~16 rad/s: about 95 % at 300 rad/s) and creeps to 100 % only
with the friction time constant. ``emf_feedforward=True`` designs for the feed-forward
``V += k N w_meas``, which removes the back EMF exactly: ``G = 1/(L_a s + R_a)`` for every
wheel and every operating point, and ``T`` is first order.

Anti-windup (rated voltage ``v_max = 12 V``), ``u = Kp e + x + v_ff``, ``V = sat(u)``:

* ``"back-calculation"`` (default): ``x' = Ki e + (sat(u) - u)/T_t``, ``T_t = Kp/Ki`` unless given;
* ``"clamping"``: ``x' = 0`` while ``u`` is beyond a limit and ``e`` drives it further, else ``Ki e``;
* ``"none"``: ``x' = Ki e`` (for comparison: winds up).

:meth:`CurrentPI.advance` integrates these exactly over ``[t, t + h]`` with the error held
(piecewise linear / exponential), so the sampled PI is the continuous law under a ZOH'd
measurement -- the same "exact update" contract as the other controller blocks.

Cascade: the torque command ``tau_d`` of the backstepping controller becomes
``i_d = tau_d/(eta N k)`` (:func:`torque_to_current`); a cascade block keeps the PI integrators
among its states and calls :meth:`CurrentPI.command` / :meth:`CurrentPI.advance` /
:meth:`CurrentPI.derivative` with the error ``i_d - i``. :class:`CurrentLoopBlock` is the
current loop alone as a controller block (``docs/architecture.md``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq

from orchestrate.checks import is_number
from orchestrate.errors import WmrCosimError
from orchestrate.controllers.dynamic.motor_model import MODES, mode_state_space
from orchestrate.controllers.block import BlockInfo

__all__ = [
    "RATED_VOLTAGE",
    "ANTI_WINDUP",
    "CurrentLoopDesignError",
    "PIDesign",
    "design_current_pi",
    "loop_bandwidth",
    "loop_margins",
    "rise_time",
    "CurrentPI",
    "CurrentLoopBlock",
    "design_plant",
    "pi_closed_loop",
    "torque_to_current",
]

#: Rated armature voltage of the drive motors [V] (12 V gearmotors, ``BaseClasses.MotorParameters``).
RATED_VOLTAGE = 12.0
ANTI_WINDUP = ("back-calculation", "clamping", "none")


class CurrentLoopDesignError(WmrCosimError, ValueError):
    """The requested current loop cannot be met (bandwidth, margin, sampling) or an option is invalid."""


# --------------------------------------------------------------------------------------
# design
# --------------------------------------------------------------------------------------
def loop_bandwidth(sys: control.LTI, dbdrop: float = -3.0) -> float:
    """First frequency [rad/s] where ``|sys|`` falls ``dbdrop`` dB below its DC gain.

    Continuous systems: ``control.bandwidth``. Discrete systems are evaluated at
    ``z = exp(j w h)`` for ``w < pi/h`` (python-control 0.10.2's ``bandwidth`` evaluates a
    discrete system at ``z = j w``, which is wrong for ``dt > 0``).
    """
    if sys.isctime():
        return float(control.bandwidth(sys, dbdrop))
    h = float(sys.dt)
    sys = control.ss(sys)
    level = abs(complex(np.squeeze(sys.dcgain()))) * 10 ** (dbdrop / 20)
    w = np.geomspace(1e-4 / h, math.pi / h, 2000)
    mag = np.abs(_response(sys, w))
    below = np.flatnonzero(mag < level)
    if below.size == 0:
        return math.inf
    i = below[0]
    if i == 0:
        return float(w[0])
    f = lambda x: abs(_response(sys, x)[0]) - level  # noqa: E731
    return float(brentq(f, w[i - 1], w[i], xtol=1e-12, rtol=1e-13))


@dataclass(frozen=True)
class PIDesign:
    """A designed current PI and its loop, measured with python-control.

    ``kp`` [V/A], ``ki`` [V/(A s)]; ``bandwidth`` [rad/s] (-3 dB of ``closed_loop``),
    ``crossover`` [rad/s] (gain crossover of ``loop``), ``phase_margin`` [deg],
    ``gain_margin`` (factor, ``inf`` if none); ``sample_time`` [s] or ``None`` (continuous).
    ``plant``, ``controller``, ``loop = controller*plant``, ``closed_loop = loop/(1+loop)``
    are python-control state spaces (discrete with ``dt = sample_time`` when sampled;
    ``control.tf(design.closed_loop)`` for the transfer function).
    ``modes`` holds bandwidth and margins of the same PI on the common and differential modes.
    """

    kp: float
    ki: float
    bandwidth: float
    crossover: float
    phase_margin: float
    gain_margin: float
    requested_bandwidth: float
    required_phase_margin: float
    sample_time: float | None
    mode: str
    emf_feedforward: bool
    plant: control.StateSpace = field(repr=False)
    controller: control.StateSpace = field(repr=False)
    loop: control.StateSpace = field(repr=False)
    closed_loop: control.StateSpace = field(repr=False)
    modes: dict[str, dict[str, float]] = field(default_factory=dict, repr=False)

    def step_response(self, t: NDArray[np.float64] | None = None) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Unit step response ``(t, i)`` of the closed loop (default grid: ``20/bandwidth``, or its samples)."""
        t = _time_grid(self.bandwidth, self.sample_time) if t is None else np.asarray(t, dtype=float)
        return t, np.asarray(control.step_response(self.closed_loop, t).outputs, dtype=float).ravel()

    def step_info(self) -> dict[str, float]:
        """``control.step_info`` of the closed loop's unit step over ``20/bandwidth`` (final value 1)."""
        t, y = self.step_response()
        return {k: float(v) for k, v in control.step_info(y, t, final_output=1.0).items()}

    @property
    def rise_time(self) -> float:
        """10-90 % rise time [s] of the unit step (to the reference 1), crossings interpolated linearly.

        ``control.step_info`` takes the first sample past each level, which quantizes a sampled
        loop's rise time to ``h`` (10 % of it at h = 1 ms).
        """
        t, y = self.step_response(None if self.sample_time is None else
                                  np.arange(0.0, 20.0 / self.bandwidth, self.sample_time))
        return rise_time(t, y, 1.0)

    def current_pi(self, v_max: float = RATED_VOLTAGE, anti_windup: str = "back-calculation",
                   tracking_time: float | None = None, channels: int = 2) -> "CurrentPI":
        """The :class:`CurrentPI` with these gains."""
        return CurrentPI(self.kp, self.ki, v_max=v_max, anti_windup=anti_windup,
                         tracking_time=tracking_time, channels=channels)

    def summary(self) -> dict[str, Any]:
        """The numbers (JSON-friendly)."""
        return {"kp": self.kp, "ki": self.ki, "zero": self.ki / self.kp, "bandwidth": self.bandwidth,
                "crossover": self.crossover, "phase_margin": self.phase_margin,
                "gain_margin": self.gain_margin, "requested_bandwidth": self.requested_bandwidth,
                "required_phase_margin": self.required_phase_margin, "sample_time": self.sample_time,
                "mode": self.mode, "emf_feedforward": self.emf_feedforward,
                "rise_time": self.rise_time, "modes": self.modes}


def rise_time(t: ArrayLike, y: ArrayLike, final: float, limits: tuple[float, float] = (0.1, 0.9)) -> float:
    """Time [s] from ``limits[0]`` to ``limits[1]`` of ``final`` on a rising response, crossings interpolated linearly."""
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float) / final

    def crossing(level: float) -> float:
        above = np.flatnonzero(y >= level)
        if above.size == 0:
            return math.nan
        i = above[0]
        if i == 0:
            return float(t[0])
        return float(t[i - 1] + (level - y[i - 1]) * (t[i] - t[i - 1]) / (y[i] - y[i - 1]))

    return crossing(limits[1]) - crossing(limits[0])


def _time_grid(bandwidth: float, h: float | None) -> np.ndarray:
    span = 20.0 / bandwidth
    if h is None:
        return np.linspace(0.0, span, 4001)
    return np.arange(0.0, span + h / 2, h)


def _pi(kp: float, ki: float, h: float | None) -> control.StateSpace:
    """``Kp + Ki/s``, or ``Kp + Ki h/(z - 1)`` (the sampled :class:`CurrentPI`), as a state space."""
    if h is None:
        return control.ss([[0.0]], [[1.0]], [[ki]], [[kp]], inputs="e", outputs="V", name="PI")
    return control.ss([[1.0]], [[h]], [[ki]], [[kp]], h, inputs="e", outputs="V", name="PI")


def pi_closed_loop(kp: float, ki: float, plant: control.LTI, h: float | None) -> control.StateSpace:
    """The current loop closed around ``plant`` by the PI ``kp + ki/s`` (its ZOH form if ``h``), unit feedback.

    Parameters
    ----------
    kp : float
        Proportional gain [V/A].
    ki : float
        Integral gain [V/(A s)].
    plant : control.LTI
        The plant ``V -> i`` (:func:`design_plant`), discrete with period ``h`` if ``h`` is given.
    h : float or None
        The sampling period [s]; None for the continuous loop.

    Returns
    -------
    control.StateSpace
        ``C G / (1 + C G)``, reference current to current.
    """
    return control.feedback(_pi(kp, ki, h) * plant, 1)


def design_plant(params, mode: str, emf_feedforward: bool, h: float | None) -> tuple[control.StateSpace, float]:
    """Plant ``V -> i`` (ZOH-discretized if ``h``), as a state space, and its electrical pole [rad/s].

    State space throughout: a discrete transfer function's rounded coefficients do not keep
    the integrator's root exactly at ``z = 1``, which spoils the closed loop's DC gain at 1e-7.

    Parameters
    ----------
    params : MotorParams
        The drive's parameters.
    mode : str
        ``"common"`` or ``"differential"`` (the wheel mode the loop is designed on).
    emf_feedforward : bool
        The back-EMF cancelled by a feedforward: the plant is the armature's ``R L`` alone.
    h : float or None
        The sampling period [s]; None for the continuous plant.

    Returns
    -------
    tuple of (control.StateSpace, float)
        The plant ``V -> i`` and its slowest electrical pole [rad/s].
    """
    if emf_feedforward:
        G = control.ss(control.tf([1.0], [params.L_a, params.R_a]))
        pole = params.R_a / params.L_a
    else:
        G = mode_state_space(params, mode)[0, 0]
        pole = float(-np.real(G.poles()).min())
    G = control.ss(G.A, G.B, G.C, G.D, inputs="V", outputs="i", name=f"{'RL' if emf_feedforward else mode} V->i")
    return (G if h is None else control.c2d(G, h, "zoh")), pole


def _response(sys: control.LTI, w: ArrayLike) -> NDArray[np.complex128]:
    """``sys(j w)`` (or ``sys(exp(j w h))``) of a SISO state space, vectorized: ``C (s I - A)^-1 B + D``."""
    w = np.atleast_1d(np.asarray(w, dtype=float))
    s = np.exp(1j * w * float(sys.dt)) if sys.isdtime(strict=True) else 1j * w
    A, B, C, D = (np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))
    if A.size == 0:
        return np.full(w.shape, D[0, 0], dtype=complex)
    M = s[:, None, None] * np.eye(A.shape[0]) - A
    x = np.linalg.solve(M, np.broadcast_to(B[:, :1], (w.size,) + B[:, :1].shape))
    return (C[:1] @ x)[:, 0, 0] + D[0, 0]


def _frequency_grid(sys: control.LTI, n: int = 3000) -> np.ndarray:
    """Frequencies [rad/s] covering the loop's dynamics: 1e-2 x its slowest to 1e2 x its fastest corner (or pi/h)."""
    roots = np.abs(np.r_[sys.poles(), sys.zeros()])
    if sys.isdtime(strict=True):
        h = float(sys.dt)
        roots = np.abs(np.log(np.abs(np.r_[sys.poles(), sys.zeros()]) + 1e-300)) / h
        hi = math.pi / h
    roots = roots[(roots > 1e-9) & np.isfinite(roots)]
    lo = 1e-2 * (roots.min() if roots.size else 1.0)
    if not sys.isdtime(strict=True):
        hi = 1e2 * (roots.max() if roots.size else 1.0)
    return np.geomspace(min(lo, hi / 1e6), hi, n)


def loop_margins(loop: control.LTI) -> dict[str, float]:
    """Gain margin (factor), phase margin [deg] and their crossover frequencies [rad/s] of a SISO loop.

    Evaluated on the loop's own frequency response (``loop(s)`` of the state space, ``s = j w``
    or ``z = exp(j w h)``), crossings bracketed on a dense grid and refined by Brent; the
    smallest margin over all crossovers is kept. A discrete loop's Nyquist frequency counts
    as a phase crossover when ``L(-1) < 0``. (``control.stability_margins`` converts to a
    transfer function first; for a loop sampled at 0.1 ms with an integrator and a
    near-cancelled slow pole its polynomial coefficients no longer resolve the roots near
    ``z = 1`` and it reports spurious crossovers. Where it is well conditioned the two agree.)
    """
    discrete = loop.isdtime(strict=True)
    h = float(loop.dt) if discrete else 0.0
    loop = control.ss(loop)

    def L(w: float) -> complex:
        return complex(_response(loop, w)[0])

    w = _frequency_grid(loop)
    Lw = _response(loop, w)
    pms, gms = [], []
    logmag = np.log(np.abs(Lw))
    for i in np.flatnonzero(np.sign(logmag[:-1]) != np.sign(logmag[1:])):
        wc = brentq(lambda x: math.log(abs(L(x))), w[i], w[i + 1], xtol=1e-12, rtol=1e-13)
        pm = (math.degrees(np.angle(L(wc))) + 180.0) % 360.0
        pms.append((pm - 360.0 if pm > 180.0 else pm, wc))
    im = Lw.imag
    for i in np.flatnonzero((np.sign(im[:-1]) != np.sign(im[1:])) & (Lw.real[:-1] < 0)):
        wp = brentq(lambda x: L(x).imag, w[i], w[i + 1], xtol=1e-12, rtol=1e-13)
        if L(wp).real < 0:
            gms.append((1.0 / abs(L(wp)), wp))
    if discrete:
        at_nyquist = L(math.pi / h)
        if at_nyquist.real < 0:
            gms.append((1.0 / abs(at_nyquist), math.pi / h))
    g, w_pc = min(gms) if gms else (math.inf, math.nan)
    p, w_gc = min(pms) if pms else (math.inf, math.nan)
    return {"gain_margin": float(g), "phase_crossover": float(w_pc), "phase_margin": float(p), "crossover": float(w_gc)}


def design_current_pi(params, bandwidth: float = 300.0, phase_margin: float = 60.0, *,
                      sample_time: float | None = None, mode: str = "common", emf_feedforward: bool = False,
                      outer_bandwidth: float = 1.0, min_separation: float = 10.0) -> PIDesign:
    """Design the per-wheel PI current loop for a closed-loop ``bandwidth`` [rad/s] (module docstring).

    Parameters
    ----------
    params : :class:`~orchestrate.controllers.dynamic.motor_model.MotorParams` (e.g. ``MotorParams.from_plant(plant)``).
    bandwidth : -3 dB bandwidth of the closed current loop [rad/s], met to 1e-9 relative.
    phase_margin : smallest acceptable phase margin [deg] of the loop.
    sample_time : ``None`` for the continuous PI, else the sampling period ``h`` [s] (ZOH design).
    mode : plant the gains are designed on, ``"common"`` or ``"differential"``.
    emf_feedforward : design for the loop with back-EMF feed-forward (plant ``1/(L_a s + R_a)``).
    outer_bandwidth, min_separation : the outer (kinematic/backstepping) loop's bandwidth [rad/s]
        (about its gain k) and the required ratio ``bandwidth / outer_bandwidth``.
    """
    if mode not in MODES:
        raise CurrentLoopDesignError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
    for name, value in (("bandwidth", bandwidth), ("phase_margin", phase_margin),
                        ("outer_bandwidth", outer_bandwidth), ("min_separation", min_separation)):
        if not (is_number(value) and math.isfinite(value) and value > 0):
            raise CurrentLoopDesignError(f"{name} must be a positive number, got {value!r}")
    if phase_margin >= 180:
        raise CurrentLoopDesignError(f"phase margin must be below 180 deg, got {phase_margin}")
    if bandwidth < min_separation * outer_bandwidth:
        raise CurrentLoopDesignError(f"current-loop bandwidth {bandwidth:g} rad/s is less than {min_separation:g}x "
                                     f"the outer loop's {outer_bandwidth:g} rad/s")
    h = None if sample_time is None else float(sample_time)
    if h is not None and not (math.isfinite(h) and h > 0):
        raise CurrentLoopDesignError(f"sample time must be a positive number of seconds, got {sample_time!r}")
    if h is not None and bandwidth * h >= 1.0:
        raise CurrentLoopDesignError(f"bandwidth x sample time = {bandwidth * h:.3g} must be < 1 "
                                     f"(fewer than 2 pi samples per period at the bandwidth)")

    G, pole = design_plant(params, mode, emf_feedforward, h)
    ratio = pole if h is None else -math.expm1(-pole * h) / h      # Ki/Kp: zero on the (discrete) pole

    def bw_error(kp: float) -> float:
        return loop_bandwidth(pi_closed_loop(kp, ratio * kp, G, h)) / bandwidth - 1.0

    kp0 = bandwidth * params.L_a
    lo, hi = kp0 / 4, kp0 * 4
    try:
        while bw_error(lo) > 0 and lo > kp0 * 1e-4:
            lo /= 4
        while bw_error(hi) < 0 and hi < kp0 * 1e3:
            hi *= 4
        kp = brentq(bw_error, lo, hi, xtol=1e-14, rtol=1e-12)
    except ValueError:
        raise CurrentLoopDesignError(f"no PI gain gives a {bandwidth:g} rad/s closed-loop bandwidth"
                                     + ("" if h is None else f" at h = {h:g} s")) from None
    ki = ratio * kp
    C = _pi(kp, ki, h)
    L = C * G
    T = control.feedback(L, 1)
    marg = loop_margins(L)
    pm = marg["phase_margin"]
    bw = loop_bandwidth(T)
    if not _stable(T):
        raise CurrentLoopDesignError("the designed current loop is unstable")
    if pm < phase_margin:
        raise CurrentLoopDesignError(f"phase margin {pm:.1f} deg is below the required {phase_margin:g} deg "
                                     f"(bandwidth {bandwidth:g} rad/s" + ("" if h is None else f", h = {h:g} s") + ")")
    modes = {}
    for m in MODES:
        Lm = C * design_plant(params, m, emf_feedforward, h)[0]
        Tm = control.feedback(Lm, 1)
        modes[m] = {"bandwidth": loop_bandwidth(Tm), **loop_margins(Lm), "stable": bool(_stable(Tm))}
    return PIDesign(kp=float(kp), ki=float(ki), bandwidth=bw, crossover=marg["crossover"], phase_margin=pm,
                    gain_margin=marg["gain_margin"],
                    requested_bandwidth=float(bandwidth), required_phase_margin=float(phase_margin),
                    sample_time=h, mode=mode, emf_feedforward=emf_feedforward, plant=G, controller=C,
                    loop=L, closed_loop=T, modes=modes)


def _stable(sys: control.LTI) -> bool:
    poles = sys.poles()
    return bool(np.all(np.abs(poles) < 1.0) if sys.isdtime(strict=True) else np.all(np.real(poles) < 0))


def torque_to_current(tau: ArrayLike, params) -> NDArray[np.float64]:
    """Armature current reference [A] for a wheel torque [N.m]: ``i = tau / (eta N k)``."""
    return np.asarray(tau, dtype=float) / (params.eta * params.N * params.k)


# --------------------------------------------------------------------------------------
# the PI block
# --------------------------------------------------------------------------------------
def _advance_back_calculation(u: float, a: float, U: float, T: float, h: float) -> float:
    """``u(h)`` of ``u' = a + (sat_U(u) - u)/T`` from ``u(0) = u`` (``a = Ki e`` constant), exactly.

    Inside ``|u| <= U`` the command ramps at ``a``; beyond a limit ``s = u -+ U`` obeys
    ``s' = a - s/T``, i.e. ``s(t) = aT + (s0 - aT) exp(-t/T)``. At most three pieces
    (ramp to a limit, or decay back from beyond one, then ramp to the other limit).
    """
    tau = h
    for _ in range(4):
        if tau <= 0.0:
            return u
        if u > U or (u >= U and a > 0):
            lim = U
        elif u < -U or (u <= -U and a < 0):
            lim = -U
        else:                                            # linear zone: ramp
            if a == 0.0:
                return u
            target = U if a > 0 else -U
            t_hit = (target - u) / a
            if t_hit >= tau:
                return u + a * tau
            u, tau = target, tau - t_hit
            continue
        s0, c = u - lim, a * T                           # beyond the limit lim
        inward = c < 0 if lim > 0 else c > 0
        t_exit = T * math.log1p(s0 / -c) if inward else math.inf
        if t_exit >= tau:
            return lim + c + (s0 - c) * math.exp(-tau / T)
        u, tau = lim, tau - t_exit                       # back on the limit, drifting inward
    return u


class CurrentPI:
    """PI current controller for ``channels`` wheels: ``V = sat(Kp e + x + v_ff)``, ``|V| <= v_max``.

    Pure methods (state ``x`` [V] passed in, numpy arrays of one entry per channel):
    :meth:`command`, :meth:`derivative` (continuous form), :meth:`advance` (exact over ``h``
    with ``e`` held). :meth:`update` is the stateful sampled form on :attr:`state`.
    """

    def __init__(self, kp: float, ki: float, *, v_max: float = RATED_VOLTAGE, anti_windup: str = "back-calculation",
                 tracking_time: float | None = None, channels: int = 2):
        for name, value in (("kp", kp), ("ki", ki), ("v_max", v_max)):
            if not (math.isfinite(value) and value > 0):
                raise CurrentLoopDesignError(f"{name} must be a positive number, got {value!r}")
        if anti_windup not in ANTI_WINDUP:
            raise CurrentLoopDesignError(f"anti_windup must be one of {', '.join(ANTI_WINDUP)}, got {anti_windup!r}")
        self.kp, self.ki, self.v_max = float(kp), float(ki), float(v_max)
        self.anti_windup = anti_windup
        self.tracking_time = float(kp / ki if tracking_time is None else tracking_time)
        if not (math.isfinite(self.tracking_time) and self.tracking_time > 0):
            raise CurrentLoopDesignError(f"tracking time must be a positive number of seconds, got {tracking_time!r}")
        self.channels = int(channels)
        self.state = np.zeros(self.channels)

    n_states = property(lambda self: self.channels)

    def initial_state(self) -> NDArray[np.float64]:
        return np.zeros(self.channels)

    def unsaturated(self, error: ArrayLike, x: ArrayLike, feedforward: ArrayLike = 0.0) -> NDArray[np.float64]:
        """``u = Kp e + x + v_ff`` [V] before the limit."""
        return self.kp * np.asarray(error, dtype=float) + np.asarray(x, dtype=float) + feedforward

    def command(self, error: ArrayLike, x: ArrayLike, feedforward: ArrayLike = 0.0) -> NDArray[np.float64]:
        """Armature voltage ``V = sat(Kp e + x + v_ff)`` [V] for the current error ``e = i_ref - i`` [A]."""
        return np.clip(self.unsaturated(error, x, feedforward), -self.v_max, self.v_max)

    def derivative(self, error: ArrayLike, x: ArrayLike, feedforward: ArrayLike = 0.0) -> NDArray[np.float64]:
        """``x'`` [V/s] of the integrators (continuous mode)."""
        e = np.asarray(error, dtype=float)
        a = self.ki * e
        if self.anti_windup == "none":
            return a.copy() if a.ndim else np.array(a)
        u = self.unsaturated(e, x, feedforward)
        if self.anti_windup == "back-calculation":
            return a + (np.clip(u, -self.v_max, self.v_max) - u) / self.tracking_time
        frozen = ((u >= self.v_max) & (a > 0)) | ((u <= -self.v_max) & (a < 0))
        return np.where(frozen, 0.0, a)

    def advance(self, error: ArrayLike, x: ArrayLike, h: float, feedforward: ArrayLike = 0.0) -> NDArray[np.float64]:
        """Integrator state after ``h`` [s] with ``e`` and ``v_ff`` held: the exact solution of :meth:`derivative`."""
        e = np.broadcast_to(np.asarray(error, dtype=float), np.shape(x))
        x = np.asarray(x, dtype=float)
        a = self.ki * e
        if self.anti_windup == "none":
            return x + h * a
        u0 = np.broadcast_to(self.unsaturated(e, x, feedforward), x.shape)
        U = self.v_max
        if self.anti_windup == "clamping":
            up = np.where(u0 >= U, 0.0, np.minimum(h * a, U - u0))
            down = np.where(u0 <= -U, 0.0, np.maximum(h * a, -U - u0))
            return x + np.where(a > 0, up, np.where(a < 0, down, 0.0))
        u1 = np.array([_advance_back_calculation(float(ui), float(ai), U, self.tracking_time, h)
                       for ui, ai in zip(u0.ravel(), a.ravel())]).reshape(x.shape)
        return x + (u1 - u0)

    def reset(self, state: ArrayLike | None = None) -> None:
        """Set the integrators (default zero)."""
        self.state = np.zeros(self.channels) if state is None else np.array(state, dtype=float).reshape(self.channels)

    def update(self, i_ref: ArrayLike, i_meas: ArrayLike, h: float, feedforward: ArrayLike = 0.0) -> NDArray[np.float64]:
        """Sampled PI: the voltage to hold over the next ``h`` [s]; then advances :attr:`state` over ``h``."""
        e = np.asarray(i_ref, dtype=float) - np.asarray(i_meas, dtype=float)
        v = self.command(e, self.state, feedforward)
        self.state = self.advance(e, self.state, h, feedforward)
        return v


class CurrentLoopBlock(BlockInfo):
    """The two wheels' current loops as a controller block (``docs/architecture.md``).

    ``reference(t) -> (i_R_ref, i_L_ref)`` [A] (or a constant pair). Measures ``i_R, i_L``
    (and ``w_R, w_L`` with ``emf_constant`` = ``k N`` [V.s/rad] for the back-EMF feed-forward),
    commands ``V_R, V_L`` [V]; its states are the two PI integrators [V].
    """

    command_names = ("V_R", "V_L")
    signal_names = ("V_R", "V_L", "i_R_ref", "i_L_ref")
    n_states = 2

    def __init__(self, pi: CurrentPI, reference: Callable[[float], ArrayLike] | Sequence[float],
                 *, emf_constant: float | None = None):
        if pi.channels != 2:
            raise CurrentLoopDesignError(f"the current-loop block needs a two-channel PI, got {pi.channels}")
        self.pi = pi
        if callable(reference):
            self._ref = reference
        else:
            const = np.array(reference, dtype=float).reshape(2)
            self._ref = lambda t: const
        self.emf_constant = emf_constant
        self.measured_roles = ("i_R", "i_L") if emf_constant is None else ("i_R", "i_L", "w_R", "w_L")

    def initial_state(self) -> NDArray[np.float64]:
        return self.pi.initial_state()

    def _parts(self, t: float, measured: NDArray[np.float64]) -> tuple[NDArray, NDArray, Any]:
        ref = np.asarray(self._ref(t), dtype=float)
        ff = 0.0 if self.emf_constant is None else self.emf_constant * measured[2:4]
        return ref, ref - measured[:2], ff

    def signals(self, t: float, measured: NDArray[np.float64], xc: NDArray[np.float64],
                out: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        ref, e, ff = self._parts(t, measured)
        if out is None:
            out = np.empty(4)
        out[:2] = self.pi.command(e, xc, ff)
        out[2:] = ref
        return out

    def derivative(self, t: float, measured: NDArray[np.float64], xc: NDArray[np.float64]) -> NDArray[np.float64]:
        _, e, ff = self._parts(t, measured)
        return self.pi.derivative(e, xc, ff)

    def advance(self, t: float, h: float, measured: NDArray[np.float64], xc: NDArray[np.float64]) -> NDArray[np.float64]:
        _, e, ff = self._parts(t, measured)
        return self.pi.advance(e, xc, h, ff)
