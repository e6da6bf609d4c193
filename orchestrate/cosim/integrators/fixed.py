"""The fixed-step methods: one classical RK4 step and one explicit Euler step, inputs held.

    rk4_step(f, t, x, h, stages)      # -> x(t + h), f(t, x, out) writes xdot into out

Neither controls its error: the result depends on the step, which is the communication step (or
the output interval) of the run. RK4 is the exact arithmetic of the project's pinned records and
of the native C loop (``cosim/c/native_loop.c``), so its order of operations must not change.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

__all__ = ["rk4_step", "euler_step", "Stages", "make_stages"]

#: ``f(t, x, out)``: the state derivatives at ``(t, x)`` written into ``out`` (the inputs held).
Derivative = Callable[[float, np.ndarray, np.ndarray], np.ndarray]
Stages = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def make_stages(nx: int) -> Stages:
    """The five work vectors of :func:`rk4_step` (k1..k4 and the trial state), allocated once."""
    return tuple(np.empty(nx) for _ in range(5))


def rk4_step(f: Derivative, t: float, x: np.ndarray, h: float, stages: Stages) -> np.ndarray:
    """One classical Runge-Kutta step of size ``h`` from ``(t, x)``: a new array ``x(t + h)``.

    Parameters
    ----------
    f : ``f(t, x, out)`` writing the state derivatives into ``out``.
    t : start of the step [s].
    x : states at ``t`` (not modified).
    h : step [s].
    stages : work vectors from :func:`make_stages` (overwritten).

    Returns
    -------
    numpy.ndarray
        The states at ``t + h``; the order of operations is that of the native loop's C, so the two
        give the same bits.
    """
    k1, k2, k3, k4, xt = stages
    f(t, x, k1)
    np.multiply(k1, 0.5 * h, out=xt); xt += x; f(t + 0.5 * h, xt, k2)
    np.multiply(k2, 0.5 * h, out=xt); xt += x; f(t + 0.5 * h, xt, k3)
    np.multiply(k3, h, out=xt); xt += x; f(t + h, xt, k4)
    k2 += k3; k2 *= 2.0; k1 += k2; k1 += k4; k1 *= h / 6.0
    return x + k1


def euler_step(f: Derivative, t: float, x: np.ndarray, h: float, stages: Stages) -> np.ndarray:
    """One explicit Euler step ``x + h f(t, x)`` (first order; ``stages[0]`` is the work vector)."""
    k1 = stages[0]
    f(t, x, k1)
    k1 *= h
    return x + k1
