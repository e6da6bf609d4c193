"""What a controller block says about itself for a run's metadata (``summary.json``).

The master asks a block only through the protocol of ``docs/architecture.md``; :func:`describe`
is the one optional member: a block that defines ``describe()`` reports its name, setpoint and
gains itself, any other block (a user's own) is reported by its class name.
"""

from __future__ import annotations

from dataclasses import asdict, is_dataclass
from typing import Any

__all__ = ["BlockInfo", "describe"]


class BlockInfo:
    """Mixin: ``describe()`` from the block's ``setpoint`` (x, y, theta) and its ``gains`` dataclass."""

    def describe(self) -> dict[str, Any]:
        """``{"controller", "setpoint", "gains", "delta_min"}`` as far as the block has them."""
        info: dict[str, Any] = {"controller": type(self).__name__}
        setpoint = getattr(self, "setpoint", None)
        if setpoint is not None:
            info["setpoint"] = [float(v) for v in setpoint]
        gains = getattr(self, "gains", None)
        if gains is not None and is_dataclass(gains):
            values = asdict(gains)
            info["gains"] = {k: float(v) for k, v in values.items()}
            info["delta_min"] = float(values.get("delta_min", 0.0))
        return info


def describe(block: Any) -> dict[str, Any]:
    """The block's own ``describe()``, or just its class name for a block without one."""
    method = getattr(block, "describe", None)
    return dict(method()) if callable(method) else {"controller": type(block).__name__}
