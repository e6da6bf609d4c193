r"""A sensor between plant and controller: pose noise, wheel-encoder odometry, delay, a slower controller.

    block = SensedBlock(DixonRegulator(DixonGains(delta_min=1e-2)),
                        SensorConfig(noise=(1e-3, 1e-3), delay=0.02, encoder_ticks=512,
                                     controller_period=0.05, seed=7), step=0.01)

:class:`SensedBlock` wraps any controller block that measures the pose ``x, y, theta`` (the
Dixon law, the baselines, backstepping): the wrapped law sees the pose the sensor reports
instead of the plant's true pose, and the record gets the columns ``x_meas, y_meas, theta_meas``
(what the controller saw) beside the plant's true ``x, y, theta``. Every law gets the same sensor.

What happens at communication sample ``i`` (time ``t_i = t_0 + i h``), in this order:

1. **delay** ``D = d h`` (a whole number ``d`` of communication steps; anything else is refused,
   no interpolation): the pose entering the sensor is the true pose of sample ``i - d``
   (the first pose while ``i < d``), from a ring buffer of the last ``d`` true poses;
2. **encoder odometry** (``encoder_ticks = N`` per wheel revolution): the increment of that pose
   since the previous sample is turned into the rotation of each wheel (a constant-curvature arc
   between the samples, exact for a unicycle under a zero-order hold)

   .. math::  \Delta s = \frac{\Delta x \cos\bar\theta + \Delta y \sin\bar\theta}{\operatorname{sinc}(\Delta\theta/2)},
              \quad \Delta\varphi_{R,L} = (\Delta s \pm L\,\Delta\theta)/r, \quad \bar\theta = \theta + \Delta\theta/2,

   the cumulative wheel angles are quantised to whole ticks (``floor(phi N / 2 pi)``, what an
   incremental encoder counts) and the pose is dead-reckoned from the tick increments by the same
   arc, starting at the true first pose: the pose drifts like a real odometer's, and each wheel's
   counted angle is within ``2 pi / N`` below its true angle. ``r`` is the wheel radius, ``L`` half
   the track;
3. **noise**: ``sigma_pos`` [m] on ``x`` and ``y`` and ``sigma_heading`` [rad] on ``theta``, independent
   standard normal draws that depend only on ``(seed, i)`` (a counter-based stream: draws for
   samples ``[4096 j, 4096 (j+1))`` come from ``numpy.random.default_rng([seed, j])``), so
   repeating a call at the same sample sees the same draw and the same seed gives the same record;
4. **controller period** ``P = m h`` (a whole number of steps, refused otherwise): the wrapped law is
   evaluated at samples ``i = 0, m, 2m, ...`` only and its signals are held (zero-order hold) until
   the next one; its own state is advanced over ``P`` with that measurement held. ``x_meas, ...``
   record the measurement the held commands came from.

The sensor's state (the sample counter, the ring, the odometer, the held signals) is part of the
block's state vector ``xc`` after the wrapped law's own, so :meth:`SensedBlock.signals` is a pure
function of ``(measured, xc)`` and :meth:`SensedBlock.advance` returns the next state. A sensor
samples: it runs in the master's sampled mode only (:attr:`SensedBlock.sampled_only`).

Noise against the floor of Remark 4: the Dixon law divides by ``delta_d^2 >= delta_min^2``, so noise
of the size of ``delta_min`` in the measured pose is amplified into the commands (issue 17: at
``sigma = 1 mm / 1 mrad`` the default ``delta_min = 1e-3`` blows up). :func:`safe_delta_min` is the
rule the robustness study (README, "Robustness: sensors and the delta_d floor") found safe and
:func:`noise_warning` the warning ``run`` prints.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from orchestrate.checks import check_int, check_number, is_number, step_count, whole_steps
from orchestrate.controllers.block import describe
from orchestrate.errors import WmrCosimError

__all__ = ["SensorError", "SensorWarning", "SensorConfig", "SensedBlock", "MEAS_NAMES", "KAPPA_SAFE",
           "safe_delta_min", "noise_warning", "round_up", "arc_wheel_increments", "arc_pose_increment", "DEFAULT_WHEEL_RADIUS",
           "DEFAULT_HALF_AXLE"]

#: The recorded measurement columns (what the controller saw).
MEAS_NAMES = ("x_meas", "y_meas", "theta_meas")
#: The largest phase jump ``k sigma P / delta_min^2`` [rad per controller sample] the warning accepts
#: (:func:`safe_delta_min`; the study found 1 unsafe and 0.3 bounded).
KAPPA_SAFE = 0.1
#: Wheel radius [m] and half track [m] when neither the plant nor the scenario declares them
#: (the project's plants: Pioneer 3-DX, ``modelica/WMR/Plants/BaseClasses/``).
DEFAULT_WHEEL_RADIUS = 0.0975
DEFAULT_HALF_AXLE = 0.165
_CHUNK = 4096                    # noise samples per counter-keyed stream
_POSE = ("x", "y", "theta")


class SensorError(WmrCosimError, ValueError):
    """A sensor setting is out of range, or does not fit the run (delay or period not a whole number of steps)."""


class SensorWarning(UserWarning):
    """The sensor noise is comparable to or above the Dixon law's floor ``delta_min``."""


def _number(name: str, value: Any, *, positive: bool = False) -> float:
    return check_number(value, f"sensor {name}", low=0, low_open=positive, error=SensorError)


@dataclass(frozen=True)
class SensorConfig:
    """What the sensor does (SI units). Defaults: a perfect, immediate sensor and a controller at every step.

    Parameters
    ----------
    noise : (sigma_pos [m], sigma_heading [rad]), standard deviations of the Gaussian pose noise.
    encoder_ticks : ticks per wheel revolution of the encoders (``None``: the pose is measured directly).
    delay : measurement delay [s], a whole number of communication steps.
    controller_period : the controller's sample period [s] (``None``: the communication step), a
        whole number of steps.
    seed : seed of every random draw (a non-negative integer).
    wheel_radius, half_axle : ``r`` and ``L`` [m] of the odometry.
    """

    noise: tuple[float, float] = (0.0, 0.0)
    encoder_ticks: int | None = None
    delay: float = 0.0
    controller_period: float | None = None
    seed: int = 0
    wheel_radius: float = DEFAULT_WHEEL_RADIUS
    half_axle: float = DEFAULT_HALF_AXLE

    def __post_init__(self) -> None:
        if not isinstance(self.noise, (tuple, list)) or len(self.noise) != 2:
            raise SensorError(f"sensor noise must be two numbers SIGMA_POS SIGMA_HEADING, got {self.noise!r}")
        object.__setattr__(self, "noise", (_number("noise sigma_pos", self.noise[0]),
                                           _number("noise sigma_heading", self.noise[1])))
        n = self.encoder_ticks
        if n is not None:
            check_int(n, "sensor encoder_ticks", low=1, error=SensorError)
        object.__setattr__(self, "delay", _number("delay", self.delay))
        if self.controller_period is not None:
            object.__setattr__(self, "controller_period",
                               _number("controller_period", self.controller_period, positive=True))
        s = self.seed
        check_int(s, "sensor seed", low=0, error=SensorError)
        object.__setattr__(self, "wheel_radius", _number("wheel_radius", self.wheel_radius, positive=True))
        object.__setattr__(self, "half_axle", _number("half_axle", self.half_axle, positive=True))

    @property
    def active(self) -> bool:
        """Whether the sensor changes anything (noise, encoders, delay or a slower controller)."""
        return (self.noise != (0.0, 0.0) or self.encoder_ticks is not None or self.delay > 0
                or self.controller_period is not None)

    def sample_counts(self, step: float) -> tuple[int, int]:
        """``(d, m)``: the delay and the controller period in communication steps ``step``."""
        d = whole_steps(self.delay, step, "sensor delay", error=SensorError)   # no interpolation
        if self.controller_period is None:
            return d, 1
        if self.controller_period < step and step_count(self.controller_period, step) != 1:
            raise SensorError(f"sensor controller_period {self.controller_period:g} s is shorter than the "
                              f"communication step h = {step:g} s")
        return d, whole_steps(self.controller_period, step, "sensor controller_period", error=SensorError)

    def as_dict(self) -> dict[str, Any]:
        """The configuration for ``summary.json`` (``noise`` as a list, absent settings as None)."""
        out = asdict(self)
        out["noise"] = list(self.noise)
        return out


def safe_delta_min(sigma_pos: float, sigma_heading: float, k: float, period: float) -> float:
    """The smallest ``delta_min`` the robustness study found safe for this noise [m]:
    ``max(sqrt(k sigma period / KAPPA_SAFE), sigma)``.

    Why: noise ``sigma`` in ``w`` (5)-(6) moves the oscillator's phase, whose rate is ``k w / delta_d^2``
    near the floor (15)-(16), by about ``kappa = k sigma P / delta_min^2`` rad per controller sample
    ``P``. The study (README, "Robustness: sensors and the delta_d floor") found the loop diverging or
    near it (peak ``|v|`` 5 to 1e280 m/s) at ``kappa = 1`` and bounded at ``kappa <= 0.3`` for
    ``k`` in {1, 3}, ``P`` in {1, 10, 20} ms, ``sigma`` in {1e-4, 1e-3, 1e-2} m; ``KAPPA_SAFE = 0.1``
    keeps a margin of 3. ``sigma = max(sigma_pos [m], sigma_heading [rad])`` (both enter ``z`` with unit
    weight); the floor is never below ``sigma`` itself (the precision a noisy sensor allows).

    Parameters
    ----------
    sigma_pos, sigma_heading : noise standard deviations [m], [rad].
    k : the Dixon gain ``k`` of (13) [1/s].
    period : the controller's sample period [s] (the communication step, or the controller period).
    """
    sigma = max(sigma_pos, sigma_heading)
    return max(math.sqrt(k * sigma * period / KAPPA_SAFE), sigma)


def noise_warning(config: SensorConfig, delta_min: float | None, k: float, period: float) -> str | None:
    """The warning ``run`` gives when the noise is comparable to ``delta_min`` or above it, else None.

    "Comparable": ``delta_min`` below :func:`safe_delta_min` (the phase of the oscillator jumps by more
    than ``KAPPA_SAFE`` rad per sample). ``delta_min`` None (a law without the floor) gives no warning.
    """
    sigma = max(config.noise)
    if delta_min is None or sigma == 0.0:
        return None
    safe = safe_delta_min(*config.noise, k, period)
    if delta_min >= safe * (1.0 - 1e-9):
        return None
    jump = k * sigma * period / delta_min ** 2 if delta_min > 0 else math.inf
    return (f"sensor noise sigma = {sigma:g} is comparable to or above delta_min = {delta_min:g}: the oscillator's "
            f"phase jumps by k sigma P / delta_min^2 = {jump:.2g} rad per sample and the Dixon law may blow up; "
            f"the robustness study found delta_min >= max(sqrt(k sigma P / {KAPPA_SAFE:g}), sigma) = {safe:.3g} "
            f"safe (k = {k:g}, P = {period:g} s): --delta-min {round_up(safe):g}")


def round_up(x: float, digits: int = 2) -> float:
    """``x > 0`` rounded up to ``digits`` significant digits (a value exactly representable in them stays)."""
    e = math.floor(math.log10(x)) - digits + 1
    return math.ceil(x / 10.0 ** e - 1e-9) * 10.0 ** e


def arc_wheel_increments(x0: float, y0: float, th0: float, x1: float, y1: float, th1: float,
                         r: float, half_axle: float) -> tuple[float, float]:
    """``(dphi_R, dphi_L)`` [rad]: the wheel rotations that carry the pose ``0`` to ``1`` along a
    constant-curvature arc (the chord along ``theta0 + dtheta/2``, arc length ``chord / sinc(dtheta/2)``)."""
    dth = th1 - th0
    mid = th0 + 0.5 * dth
    chord = (x1 - x0) * math.cos(mid) + (y1 - y0) * math.sin(mid)
    half = 0.5 * dth
    ds = chord * half / math.sin(half) if half != 0.0 else chord
    return (ds + half_axle * dth) / r, (ds - half_axle * dth) / r


def arc_pose_increment(th0: float, dphi_r: float, dphi_l: float, r: float,
                       half_axle: float) -> tuple[float, float, float]:
    """``(dx, dy, dtheta)`` of the arc the wheel rotations ``dphi_R, dphi_L`` [rad] drive from heading ``th0``."""
    ds = 0.5 * r * (dphi_r + dphi_l)
    dth = 0.5 * r * (dphi_r - dphi_l) / half_axle
    half = 0.5 * dth
    chord = ds * math.sin(half) / half if half != 0.0 else ds
    mid = th0 + half
    return chord * math.cos(mid), chord * math.sin(mid), dth


class SensedBlock:
    """``inner`` (a controller block measuring ``x, y, theta``) behind the sensor ``config`` at step ``step``.

    State vector: ``[inner state | i | ring (3 d) | odometer (prev pose 3, wheel angles 2, pose 3) |
    held inner signals | held measurement (3)]``; see the module docstring for what each does.
    """

    sampled_only = True
    #: Why the native loop does not run this block (:mod:`orchestrate.controllers.block`, ``loop_note``).
    loop_note = ("the native loop has no sensor block (noise, encoders, delay, controller period): "
                 "the Python loop runs it")
    #: The sensor's part of the likely cause of a run that diverged (``failure_note``).
    failure_note = "with a sensor in the loop, also its noise against delta_min or its delay and period"

    def __init__(self, inner: Any, config: SensorConfig, step: float):
        if not (is_number(step) and math.isfinite(step) and step > 0):
            raise SensorError(f"sensor step must be a positive number of seconds, got {step!r}")
        missing = [r for r in _POSE if r not in inner.measured_roles]
        if missing:
            raise SensorError(f"a pose sensor needs a controller that measures x, y, theta; "
                              f"{type(inner).__name__} does not measure {', '.join(missing)}")
        self.inner, self.config, self.step = inner, config, float(step)
        self.delay_steps, self.period_steps = config.sample_counts(self.step)
        self.measured_roles = tuple(inner.measured_roles)
        self.command_names = tuple(inner.command_names)
        self.signal_names = tuple(inner.signal_names) + MEAS_NAMES
        self._pose_idx = [self.measured_roles.index(r) for r in _POSE]
        self._n_in = int(inner.n_states)
        self._n_sig = len(inner.signal_names)
        d = self.delay_steps
        self._i = self._n_in                      # offsets into xc
        self._ring = self._i + 1
        self._odo = self._ring + 3 * d
        self._held = self._odo + 8
        self.n_states = self._held + self._n_sig + 3
        self.info = getattr(inner, "info", None)
        self._chunk: tuple[int, np.ndarray] | None = None   # memo of the draws of one counter-keyed stream

    def __repr__(self) -> str:
        return f"SensedBlock({self.inner!r}, {self.config!r}, step={self.step!r})"

    # -- the sensor --------------------------------------------------------------------
    def noise_at(self, i: int) -> np.ndarray:
        """The three standard normal draws of sample ``i`` (a function of ``(seed, i)`` only)."""
        j = i // _CHUNK
        if self._chunk is None or self._chunk[0] != j:
            rng = np.random.default_rng([self.config.seed, j])
            self._chunk = (j, rng.standard_normal((_CHUNK, 3)))
        return self._chunk[1][i - j * _CHUNK]

    def _sense(self, measured: np.ndarray, xc: np.ndarray) -> tuple[list[float], np.ndarray]:
        """``(measurement, next sensor state)`` at the sample ``xc`` counts; the state without the held signals."""
        cfg = self.config
        i = int(xc[self._i])
        true = [float(measured[k]) for k in self._pose_idx]
        d = self.delay_steps
        sensor = np.array(xc[self._i:self._held], dtype=float)
        sensor[0] = i + 1
        if d:
            ring = xc[self._ring:self._odo].reshape(d, 3) if i else np.tile(true, (d, 1))
            seen = [float(v) for v in ring[0]]
            sensor[1:1 + 3 * d] = np.concatenate([ring[1:].ravel(), true])
        else:
            seen = true
        if cfg.encoder_ticks is not None:
            o = 1 + 3 * d
            if i == 0:
                prev, phi, pose = seen, [0.0, 0.0], list(seen)
            else:
                odo = xc[self._odo:self._held]
                prev, phi, pose = odo[0:3].tolist(), odo[3:5].tolist(), odo[5:8].tolist()
            r, L = cfg.wheel_radius, cfg.half_axle
            dr, dl = arc_wheel_increments(*prev, *seen, r, L)
            tick = 2.0 * math.pi / cfg.encoder_ticks
            new_phi = [phi[0] + dr, phi[1] + dl]
            qr = (math.floor(new_phi[0] / tick) - math.floor(phi[0] / tick)) * tick
            ql = (math.floor(new_phi[1] / tick) - math.floor(phi[1] / tick)) * tick
            dx, dy, dth = arc_pose_increment(pose[2], qr, ql, r, L)
            pose = [pose[0] + dx, pose[1] + dy, pose[2] + dth]
            sensor[o:o + 8] = seen + new_phi + pose
            seen = pose
        sp, sh = cfg.noise
        if sp or sh:
            n = self.noise_at(i)
            seen = [seen[0] + sp * float(n[0]), seen[1] + sp * float(n[1]), seen[2] + sh * float(n[2])]
        return seen, sensor

    def _inner_measured(self, measured: np.ndarray, seen: list[float]) -> np.ndarray:
        m = np.array(measured, dtype=float)
        m[self._pose_idx] = seen
        return m

    # -- block interface ----------------------------------------------------------------
    def initial_state(self) -> np.ndarray:
        """The wrapped law's initial state, then the sensor's (sample 0; filled from the first pose)."""
        return np.concatenate([np.asarray(self.inner.initial_state(), dtype=float),
                               np.zeros(self.n_states - self._n_in)])

    def signals(self, t: float, measured: np.ndarray, xc: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """The wrapped law's signals (fresh at a controller sample, else held) and ``x_meas, y_meas, theta_meas``."""
        if out is None:
            out = np.empty(len(self.signal_names))
        i = int(xc[self._i])
        if i % self.period_steps == 0:
            seen, _ = self._sense(measured, xc)
            self.inner.signals(t, self._inner_measured(measured, seen), xc[:self._n_in], out=out[:self._n_sig])
            out[self._n_sig:] = seen
        else:
            out[:] = xc[self._held:]
        return out

    def advance(self, t: float, h: float, measured: np.ndarray, xc: np.ndarray) -> np.ndarray:
        """The state at ``t + h``: the sensor one sample on; at a controller sample the wrapped law
        advanced over the controller period with its measurement held, and its signals held."""
        if abs(h - self.step) > 1e-12 * self.step:
            raise SensorError(f"the sensor block was built for the communication step {self.step:g} s, "
                              f"the run steps {h:g} s")
        i = int(xc[self._i])
        seen, sensor = self._sense(measured, xc)
        nxt = np.array(xc, dtype=float)
        nxt[self._i:self._held] = sensor
        if i % self.period_steps == 0:
            m = self._inner_measured(measured, seen)
            inner_xc = xc[:self._n_in]
            held = np.empty(self._n_sig)
            self.inner.signals(t, m, inner_xc, out=held)
            nxt[:self._n_in] = self.inner.advance(t, self.period_steps * h, m, inner_xc)
            nxt[self._held:self._held + self._n_sig] = held
            nxt[self._held + self._n_sig:] = seen
        return nxt

    def derivative(self, t: float, measured: np.ndarray, xc: np.ndarray) -> np.ndarray:
        raise SensorError("a sensor samples the pose at the communication step: it runs in sampled mode only")

    def describe(self) -> dict[str, Any]:
        """The wrapped law's account plus ``sensors`` (the configuration, the seed, the steps)."""
        return describe(self.inner) | {"sensors": self.config.as_dict() | {
            "delay_steps": self.delay_steps, "controller_period_steps": self.period_steps}}
