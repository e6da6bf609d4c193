"""A controller block the project did not write: the master may reach it only through the block protocol.

:class:`Wrapped` forwards the protocol's members to an inner block (the Dixon regulator in the tests)
and can inject a fault mid-run: a NaN forward speed from ``nan_from`` on, or an exception from
``fail_at`` on. Any optional member of the protocol (``sampled_only``, ``loop_note``,
``failure_note``, ``kernel_parameters``) is set from a keyword.
"""

from __future__ import annotations

import numpy as np


class Wrapped:
    """A user's block: ``inner``'s members forwarded, plus the optional members given as keywords.

    Parameters
    ----------
    inner
        The block whose law is forwarded.
    nan_from
        From this time on the first command (the forward speed ``v``) is NaN.
    fail_at
        From this time on :meth:`signals` raises ``fail_with``.
    fail_with
        The exception raised from ``fail_at`` on (a division by zero unless given).
    **optional
        Optional protocol members set on the block as given.
    """

    def __init__(self, inner, *, nan_from: float | None = None, fail_at: float | None = None,
                 fail_with: BaseException | None = None, **optional):
        self.inner, self.nan_from, self.fail_at = inner, nan_from, fail_at
        self.fail_with = ZeroDivisionError("float division by zero") if fail_with is None else fail_with
        for name in ("measured_roles", "command_names", "signal_names", "n_states"):
            setattr(self, name, getattr(inner, name))
        for name, value in optional.items():
            setattr(self, name, value)

    def initial_state(self):
        return self.inner.initial_state()

    def signals(self, t, measured, xc, out=None):
        if self.fail_at is not None and t >= self.fail_at:
            raise self.fail_with
        out = self.inner.signals(t, measured, xc, out)
        if self.nan_from is not None and t >= self.nan_from:
            out[0] = np.nan
        return out

    def derivative(self, t, measured, xc):
        return self.inner.derivative(t, measured, xc)

    def advance(self, t, h, measured, xc):
        return self.inner.advance(t, h, measured, xc)
