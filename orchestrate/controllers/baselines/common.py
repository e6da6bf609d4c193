"""Comparison controllers for the kinematic setpoint problem, and what they share.

Five published regulators of the unicycle ``x' = v cos(theta), y' = v sin(theta), theta' = omega``,
each a controller block with the same protocol as :class:`~orchestrate.controllers.dixon.regulator.DixonRegulator`
(reads the pose ``x, y, theta`` [m, m, rad], commands ``v, omega`` [m/s, rad/s]):

=====================  ===========================================  ==========================================
name                   law                                          claimed convergence
=====================  ===========================================  ==========================================
``aicardi``            :class:`.aicardi.AicardiRegulator`           asymptotic, Lyapunov V non-increasing
                       (Aicardi, Casalino, Bicchi, Balestrino 1995) (discontinuous at the goal)
``mcloskey_murray``    :class:`.mcloskey_murray.McCloskeyMurrayRegulator`  rho-exponential (homogeneous,
                       (M'Closkey & Murray 1997)                    time-periodic, continuous)
``canudas_sordalen``   :class:`.canudas_sordalen.CanudasSordalenRegulator` exponential (piecewise smooth)
                       (Canudas de Wit & Sordalen 1992)
``teel``               :class:`.teel.TeelRegulator`                 asymptotic, polynomial rate (smooth,
                       (Teel, Murray & Walsh 1995)                  time-periodic)
``samson``             :class:`.samson.SamsonRegulator`             asymptotic, polynomial rate (continuous,
                       (Samson 1995)                                time-periodic; W = k2 x3^2 + x2^2 non-increasing)
=====================  ===========================================  ==========================================

This module holds what they share: the goal frame, angle wrapping, the chained form
of the unicycle (the same coordinates as Dixon's (5)-(9)), the gains base class, the stateless
block base classes (gains, setpoint and ``goal_radius`` set-up, ``repr``) and :func:`make_baseline`. The law modules import from here, never the reverse
(the registry imports them lazily).
"""

from __future__ import annotations

import importlib
import math
from dataclasses import fields
from typing import Any, Sequence

import numpy as np

from orchestrate.checks import check_number, check_numbers
from orchestrate.controllers.dixon.regulator import SetpointError, StepError
from orchestrate.controllers.dixon.gains import GainError
from orchestrate.controllers.block import BlockInfo
from orchestrate.errors import ParameterTypeError, unknown_key_message

__all__ = [
    "BASELINES",
    "SetpointError",
    "GainError",
    "wrap_angle",
    "check_setpoint",
    "check_gain",
    "PositiveGains",
    "goal_frame",
    "chained_coordinates",
    "pose_from_chained",
    "chained_inputs_to_velocities",
    "StatelessBlock",
    "GoalRadiusBlock",
    "make_baseline",
]

#: Baseline name -> ``"module:Class"`` (relative to this package), for :func:`make_baseline`.
BASELINES: dict[str, str] = {
    "aicardi": "aicardi:AicardiRegulator",
    "mcloskey_murray": "mcloskey_murray:McCloskeyMurrayRegulator",
    "canudas_sordalen": "canudas_sordalen:CanudasSordalenRegulator",
    "teel": "teel:TeelRegulator",
    "samson": "samson:SamsonRegulator",
}


def wrap_angle(a: float) -> float:
    """``a`` wrapped into ``(-pi, pi]`` [rad]."""
    w = math.remainder(a, 2.0 * math.pi)  # [-pi, pi]
    return math.pi if w == -math.pi else w


def check_setpoint(setpoint: Sequence[float]) -> tuple[float, float, float]:
    """``(x_d, y_d, theta_d)`` as three finite floats, else :class:`SetpointError` (one line; a string
    such as ``"000"`` is no setpoint)."""
    return check_numbers(setpoint, "setpoint (x_d, y_d, theta_d)", n=3, error=SetpointError)  # type: ignore[return-value]


def check_gain(name: str, value: Any, *, positive: bool = True) -> float:
    """A gain as a finite float (``> 0`` when ``positive``), else :class:`GainError` naming it."""
    return check_number(value, f"gain {name}", low=0 if positive else None, low_open=True, error=GainError)


class PositiveGains:
    """Base of each baseline's frozen gains dataclass: every field finite and ``> 0``.

    Its ``__post_init__`` (run by the dataclass ``__init__``) passes every field, in field
    order, through :func:`check_gain`, so a bad one raises :class:`GainError` naming it.
    """

    def __post_init__(self) -> None:
        for f in fields(self):  # type: ignore[arg-type]
            check_gain(f.name, getattr(self, f.name))


def goal_frame(measured: Sequence[float], setpoint: Sequence[float]) -> tuple[float, float, float]:
    """Pose in the goal frame: ``(X, Y) = R(-theta_d) (p - p_d)`` [m] and ``phi = theta - theta_d`` [rad], unwrapped."""
    xd, yd, thd = setpoint
    dx, dy = float(measured[0]) - xd, float(measured[1]) - yd
    c, s = math.cos(thd), math.sin(thd)
    return c * dx + s * dy, -s * dx + c * dy, float(measured[2]) - thd


def chained_coordinates(measured: Sequence[float], setpoint: Sequence[float]) -> tuple[float, float, float]:
    """Chained form ``(x1, x2, x3)`` of the unicycle about the setpoint.

    ``x1 = theta~`` [rad], ``x2 = x~ cos(theta) + y~ sin(theta)``, ``x3 = x~ sin(theta) - y~ cos(theta)`` [m]
    with ``x~ = x - x_d`` etc. and ``theta`` the actual heading (no wrapping), so that
    ``x1' = u1``, ``x2' = u2``, ``x3' = x2 u1`` with ``u1 = omega``, ``u2 = v - omega x3``.
    These are Dixon's ``z1, z2`` (5)-(6) and the term of (9); ``w = 2 x3 - x1 x2``.
    """
    th = float(measured[2])
    dx, dy = float(measured[0]) - setpoint[0], float(measured[1]) - setpoint[1]
    c, s = math.cos(th), math.sin(th)
    return th - setpoint[2], dx * c + dy * s, dx * s - dy * c


def pose_from_chained(x1: float, x2: float, x3: float, setpoint: Sequence[float]) -> tuple[float, float, float]:
    """Inverse of :func:`chained_coordinates`: the pose ``(x, y, theta)`` with chained coordinates ``(x1, x2, x3)``."""
    th = x1 + setpoint[2]
    c, s = math.cos(th), math.sin(th)
    return setpoint[0] + x2 * c + x3 * s, setpoint[1] + x2 * s - x3 * c, th


def chained_inputs_to_velocities(u1: float, u2: float, x3: float) -> tuple[float, float]:
    """``(v, omega) = (u2 + u1 x3, u1)``: the inverse input map, Dixon's (38)."""
    return u2 + u1 * x3, u1


class StatelessBlock(BlockInfo):
    """Controller-block plumbing for a static or explicitly time-varying law (no own state).

    Subclasses set :attr:`gains_type` (the law's frozen gains dataclass) and :attr:`signal_names`
    (commands first) and implement :meth:`signals`.

    Parameters
    ----------
    gains : instance of :attr:`gains_type`, optional
        The law's gains; ``None`` means the dataclass defaults. Any other type raises
        :class:`~orchestrate.errors.ParameterTypeError`.
    setpoint : sequence of 3 floats
        ``(x_d, y_d, theta_d)`` [m, m, rad], checked by :func:`check_setpoint`.
    """

    gains_type: type
    measured_roles: tuple[str, ...] = ("x", "y", "theta")
    command_names: tuple[str, ...] = ("v", "omega")
    signal_names: tuple[str, ...] = ("v", "omega")
    n_states: int = 0

    def __init__(self, gains: Any = None, setpoint: Sequence[float] = (0.0, 0.0, 0.0)):
        self.gains = self.gains_type() if gains is None else gains
        if not isinstance(self.gains, self.gains_type):
            name = self.gains_type.__name__
            article = "an" if name[0] in "AEIOU" else "a"
            raise ParameterTypeError(f"gains must be {article} {name}, got {type(self.gains).__name__}")
        self.setpoint = check_setpoint(setpoint)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.gains!r}, setpoint={self.setpoint!r})"

    def initial_state(self) -> np.ndarray:
        return np.empty(0)

    def derivative(self, t: float, measured: np.ndarray, xc: np.ndarray) -> np.ndarray:
        return np.empty(0)

    def advance(self, t: float, h: float, measured: np.ndarray, xc: np.ndarray) -> np.ndarray:
        if not h >= 0.0:
            raise StepError(f"advance needs a step h >= 0, got {h!r}")
        return xc

    def commands(self, t: float, measured: Sequence[float]) -> tuple[float, float]:
        """``(v, omega)`` at ``t`` for the pose ``measured`` (convenience for analysis and tests)."""
        row = self.signals(t, np.asarray(measured, dtype=float), self.initial_state())
        return float(row[0]), float(row[1])

    def signals(self, t: float, measured: np.ndarray, xc: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        raise NotImplementedError


class GoalRadiusBlock(StatelessBlock):
    """:class:`StatelessBlock` of a law that is discontinuous at the goal and so needs a ``goal_radius``.

    ``goal_radius`` [m] (any finite number, default 1e-9): distance below which the position
    counts as reached; the law's :meth:`signals` decides what it does there.
    """

    def __init__(self, gains: Any = None, setpoint: Sequence[float] = (0.0, 0.0, 0.0),
                 goal_radius: float = 1e-9):
        super().__init__(gains, setpoint)
        self.goal_radius = check_gain("goal_radius", goal_radius, positive=False)


def make_baseline(name: str, setpoint: Sequence[float] = (0.0, 0.0, 0.0), **gains: float):
    """The baseline called ``name`` (a key of :data:`BASELINES`) with gains given by keyword.

    Unknown names or gain names raise :class:`GainError` with one line.
    """
    if name not in BASELINES:
        raise GainError(f"unknown baseline controller {name!r}; known: {', '.join(BASELINES)}")
    module, cls_name = BASELINES[name].split(":")
    cls = getattr(importlib.import_module(f"{__package__}.{module}"), cls_name)
    gains_cls = cls.gains_type
    unknown = set(gains) - set(gains_cls.__dataclass_fields__)
    if unknown:
        raise GainError(f"{name}: {unknown_key_message(sorted(unknown)[0], gains_cls.__dataclass_fields__)}")
    return cls(gains_cls(**gains), setpoint)
