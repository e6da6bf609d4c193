"""A progress bar for the studies' ``progress(done, total)`` callbacks: tqdm on stderr, drawn only on a
terminal (never into a pipe or a CI log) and off with ``--quiet``."""

from __future__ import annotations

import sys
from typing import Callable

__all__ = ["RunCounter"]


class RunCounter:
    """``progress(done, total)`` drawn as a tqdm bar of runs on stderr; a context manager that closes it.

    Parameters
    ----------
    label : what is counted (the bar's description), e.g. ``"sweep"``.
    quiet : no bar at all.
    """

    def __init__(self, label: str, quiet: bool = False):
        self.label = label
        self.quiet = quiet
        self._bar = None

    def __call__(self, done: int, total: int) -> None:
        if self.quiet:
            return
        if self._bar is None:
            from tqdm import tqdm         # imported at the first finished run: a quiet or short study pays nothing

            # disable=None: no bar when stderr is not a terminal
            self._bar = tqdm(total=total, desc=self.label, unit="run", file=sys.stderr, disable=None, leave=False)
        self._bar.update(done - self._bar.n)

    @property
    def callback(self) -> Callable[[int, int], None] | None:
        """``self``, or None when quiet (the study then skips the call)."""
        return None if self.quiet else self

    def __enter__(self) -> "RunCounter":
        return self

    def __exit__(self, *exc) -> None:
        if self._bar is not None:
            self._bar.close()
