"""The record's row checks, shared by the master's Python loop and its C loop (``native_loop``)."""

from __future__ import annotations

import numpy as np

from orchestrate.errors import WmrCosimError

__all__ = ["NonFiniteError", "check_row"]


class NonFiniteError(WmrCosimError, ArithmeticError):
    """A recorded value, or the plant's state, is NaN or infinite."""


def check_row(row: np.ndarray, names: tuple[str, ...], t: float) -> None:
    """Raise :class:`NonFiniteError` naming the non-finite columns of ``row`` (time ``t``).

    Called when the row's sum is not finite: a NaN/Inf entry, or -- harmlessly -- finite entries
    whose sum overflows (then nothing is raised).
    """
    if not np.all(np.isfinite(row)):
        bad = [names[i] for i in np.flatnonzero(~np.isfinite(row))]
        raise NonFiniteError(f"non-finite value in {', '.join(bad)} at t = {t:.6g} s")
