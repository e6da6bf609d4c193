"""Actuator limits as a wrapper block: any kinematic law with ``|v| <= v_max`` and ``|omega| <= omega_max`` enforced.

    block = SaturatedBlock(DixonRegulator(DixonGains()), v_max=0.5, omega_max=1.5)

The wrapper clips the first two entries of the inner block's signal row (the commands ``v, omega``,
commands come first in the protocol of ``docs/architecture.md``) and passes everything else through:
the inner block's state, its ``derivative`` and ``advance`` are the inner block's own. The recorded
``v, omega`` are therefore the commands the plant received.

Clipping is a last resort in the controller benchmark: none of the laws' convergence proofs covers a
saturated input (Dixon et al. 2000, Theorem 1 assumes the commands (13)-(14) are applied as computed), so
a clipped run is reported as ``limited``. :attr:`SaturatedBlock.clipped_rows` counts the rows in which a
command was actually clipped.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from orchestrate.checks import check_number
from orchestrate.controllers.block import describe
from orchestrate.errors import WmrCosimError

__all__ = ["LimitError", "SaturatedBlock", "check_limits"]


class LimitError(WmrCosimError, ValueError):
    """An actuator limit is not a positive finite number."""


def check_limits(v_max: Any, omega_max: Any) -> tuple[float, float]:
    """``(v_max, omega_max)`` as positive finite floats [m/s, rad/s], else :class:`LimitError` (one line)."""
    out = []
    for name, value in (("v_max", v_max), ("omega_max", omega_max)):
        out.append(check_number(value, f"actuator limit {name}", low=0, low_open=True, error=LimitError))
    return out[0], out[1]


class SaturatedBlock:
    """``inner`` with its commands ``v, omega`` clipped to ``[-v_max, v_max]``, ``[-omega_max, omega_max]``."""

    def __init__(self, inner: Any, v_max: float, omega_max: float):
        if tuple(inner.command_names) != ("v", "omega"):
            raise LimitError(f"actuator limits apply to a (v, omega) law, not to commands {inner.command_names}")
        self.inner = inner
        self.v_max, self.omega_max = check_limits(v_max, omega_max)
        self.measured_roles = inner.measured_roles
        self.command_names = inner.command_names
        self.signal_names = inner.signal_names
        self.n_states = inner.n_states
        self.clipped_rows = 0

    def __repr__(self) -> str:
        return f"SaturatedBlock({self.inner!r}, v_max={self.v_max!r}, omega_max={self.omega_max!r})"

    def initial_state(self) -> np.ndarray:
        return self.inner.initial_state()

    def derivative(self, t: float, measured: np.ndarray, xc: np.ndarray) -> np.ndarray:
        return self.inner.derivative(t, measured, xc)

    def advance(self, t: float, h: float, measured: np.ndarray, xc: np.ndarray) -> np.ndarray:
        return self.inner.advance(t, h, measured, xc)

    def signals(self, t: float, measured: np.ndarray, xc: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        out = self.inner.signals(t, measured, xc, out)
        v, om = out[0], out[1]
        out[0] = min(max(v, -self.v_max), self.v_max)
        out[1] = min(max(om, -self.omega_max), self.omega_max)
        if out[0] != v or out[1] != om:
            self.clipped_rows += 1
        return out

    def describe(self) -> dict[str, Any]:
        """The inner block's account plus ``limits = [v_max, omega_max]``."""
        return describe(self.inner) | {"limits": [self.v_max, self.omega_max]}
