"""The block protocol: everything the co-simulation master may ask a controller block.

The master (:func:`orchestrate.cosim.master.simulate`, its Python loops in
:mod:`orchestrate.cosim.loops` and its C loop in :mod:`orchestrate.cosim.native_loop`) knows a
controller only through the members below; it never tests a block's class. A block that wraps
another (a sensor, a saturation) says through these members what it needs.

Required::

    measured_roles: tuple[str, ...]   # plant output roles it reads, e.g. ("x", "y", "theta"); () = open loop
    command_names: tuple[str, ...]    # plant input roles it writes, e.g. ("v", "omega")
    signal_names: tuple[str, ...]     # its recorded columns, the commands first
    n_states: int                     # the length of its state vector xc
    initial_state() -> ndarray        # xc at the start time
    signals(t, measured, xc, out) -> ndarray   # fills ``out`` (the record row's signals); pure in (measured, xc)
    derivative(t, measured, xc) -> ndarray     # xc' (continuous mode)
    advance(t, h, measured, xc) -> ndarray     # xc(t + h) over [t, t + h], ``measured`` held (sampled mode)

Optional (read with ``getattr``; absent means the default):

``describe() -> dict``
    Its name, setpoint and gains for the run's metadata (:func:`describe`; default: the class name).
    The ``gains`` entry also names the gains in a divergence's message.
``sampled_only: bool``
    True when the block samples at the communication step (a sensor): ``mode = "continuous"`` is
    refused before the run. Default False.
``loop_note: str | None``
    Why the native C loop cannot run this block, in one line: the native loop reports it instead of
    running, and an ``auto`` run on the Python loop records it as the metadata's ``loop_note``.
    Default None (then only :meth:`kernel_parameters` decides).
``kernel_parameters() -> tuple[float, ...]``
    The nine numbers of the compiled Dixon kernel (``dixon_eval``): a block that has it *is* that law
    and the native loop may evaluate it in C (``xc`` is then the one phase ``[phi]``; the record is
    bit-identical to ``signals``/``advance``). A block without it runs on the Python loop.
``failure_note: str | None``
    The block's part of the likely cause of a run that diverged: appended (after ``"; "``) to the
    message that names the gains and the step. Default None.

The master checks the three members it needs to start (``measured_roles``, ``command_names``,
``initial_state``) and refuses anything else in one line; a member a block lacks fails the run
where it is first used.
"""

from __future__ import annotations

from dataclasses import asdict, is_dataclass
from typing import Any

__all__ = ["BlockInfo", "describe"]


class BlockInfo:
    """Mixin: ``describe()`` from the block's ``setpoint`` (x, y, theta) and its ``gains`` dataclass."""

    def describe(self) -> dict[str, Any]:
        """The block's summary for ``summary.json``.

        Returns
        -------
        dict
            ``{"controller", "setpoint", "gains", "delta_min"}`` as far as the block has them.
        """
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
