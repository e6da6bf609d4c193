"""rumoca (a Modelica compiler written in Rust, from PyPI) as a cross-check back end.

rumoca 0.10.2 parses, flattens and simulates the library's source itself; none of the
project's compiler (pymoca, CasADi, the FMU writer) is involved. Its session API:
``rumoca.Session(roots=[library])`` makes the library resolvable, ``session.loads(source,
model=...)`` compiles the generated wrapper, and ``model.simulate(t=(0, T), dt=h,
config=SimConfig(rtol=..., atol=...))`` integrates it (state events located by root finding, the
time events of a held input's ``sample`` hit exactly) and samples every variable on ``i * h``, with
extra rows at events.

**Only the named library.** A root is searched recursively and every ``.mo`` file in it is merged
by its ``within`` clause, so a root one level up (the folder holding the library) would also merge
every folder and file beside the library: a sibling that defines a class of the same name stops
the compile (``Duplicate class ... found in``). The root is therefore the library itself -- its
package folder or its single ``.mo`` file (rumoca accepts both as a root) -- and nothing else;
``Session.load(file)`` is not used, as it scans the file's folder too.

**The grid.** At an event rumoca records a row before and one after it (a few 1e-18 s apart), and a
state event between grid points adds rows off the grid. The back end returns one row per grid
point ``i * h`` (and one at the stop time when it is not on the grid): the last one recorded
there, the values after the event -- what the project's open-loop master records there after
writing that instant's inputs.
"""

from __future__ import annotations

import math
import time as _time
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from orchestrate.errors import first_line
from orchestrate.studies.toolchains.base import (BackendError, BackendRun, BackendUnavailable, CompilerBackend,
                                                 INSTANCE, InputSignal, WRAPPER_NAME, wrapper_source)

__all__ = ["RumocaBackend", "grid_rows", "grid_times"]


def _rumoca():
    try:
        import rumoca
    except ImportError as exc:   # a dependency of the project: only a broken install gets here
        raise BackendUnavailable(f"rumoca is not importable ({first_line(exc)}); "
                                 f"reinstall the project: pip install -e .") from None
    return rumoca


def _diagnostics(exc: Exception) -> str:
    diags = getattr(exc, "diagnostics", None) or []
    for d in diags:
        if getattr(d, "level", "") == "error":
            where = f"{Path(d.file).name}:{d.line}: " if getattr(d, "file", None) else ""
            return where + first_line(d.message)
    return first_line(exc)


class RumocaBackend(CompilerBackend):
    """:class:`CompilerBackend` on rumoca's Python API."""

    name = "rumoca"
    #: rumoca's error-controlled explicit Runge-Kutta: on the closed loop its default (BDF)
    #: solver reaches 3e-7 of the range at rtol 1e-10 and stops on an internal consistency
    #: check at 1e-12 (RigidBody), the explicit one reaches 1.7e-8 at 1e-10 and 1.3e-10 at 1e-12.
    solver = "rk-like"

    @classmethod
    def version(cls) -> str:
        return str(_rumoca().version())

    def simulate(self, library: Path, model: str, outputs: Sequence[str], *, inputs: Mapping[str, InputSignal],
                 parameters: Mapping[str, float] | None, stop_time: float, step: float,
                 rtol: float, atol: float, hold: bool = False) -> BackendRun:
        rumoca = _rumoca()
        library = Path(library).resolve()
        source = wrapper_source(model, inputs, parameters, hold=float(step) if hold else None)
        t0 = _time.perf_counter()
        try:
            # the package folder or the single .mo file itself: nothing beside it is read
            session = rumoca.Session(roots=[str(library)])
            compiled = session.loads(source, model=WRAPPER_NAME, filename=f"{WRAPPER_NAME}.mo")
            res = compiled.simulate((0.0, float(stop_time)), dt=float(step),
                                    config=rumoca.SimConfig(solver=self.solver, rtol=float(rtol),
                                                                    atol=float(atol)))
        except rumoca.RumocaError as exc:
            raise BackendError(f"rumoca: {model}: {_diagnostics(exc)}") from None
        seconds = _time.perf_counter() - t0
        if getattr(res, "termination", None) not in (None, "", "completed", "finished"):
            raise BackendError(f"rumoca: {model}: simulation ended early: {res.termination}")
        try:
            rows = grid_rows(np.asarray(res.time, dtype=float), stop_time, step)
        except BackendError as exc:
            raise BackendError(f"rumoca: {model}: {exc}") from None
        names = set(res.names)
        signals = {}
        for out in outputs:
            key = f"{INSTANCE}.{out}"
            if key not in names:
                raise BackendError(f"rumoca: {model}: the simulation has no variable '{out}' "
                                   f"(has: {', '.join(sorted(names)[:12])})")
            signals[out] = np.asarray(res[key], dtype=float)[rows]
        return BackendRun(grid_times(stop_time, step), signals, source, seconds)


def grid_times(stop_time: float, step: float) -> np.ndarray:
    """The grid ``i * step`` from 0 up to ``stop_time``, and ``stop_time`` itself when it is not on it."""
    step = float(step)
    n = int(math.floor(stop_time / step + 1e-9))
    grid = np.arange(n + 1) * step
    return grid if stop_time - grid[-1] <= 1e-9 * step else np.append(grid, float(stop_time))


def grid_rows(time: np.ndarray, stop_time: float, step: float) -> np.ndarray:
    """Index of the last row at each point of :func:`grid_times` (``i * step``, and the stop time).

    Parameters
    ----------
    time : the recorded times, non-decreasing (a grid point repeated at an event, rows between
        grid points at state events).
    stop_time, step : the grid [s].

    Returns
    -------
    The row indices; :class:`BackendError` when ``time`` is not a finite non-decreasing record
    with a row within ``1e-9 * step`` of every grid point.
    """
    t = np.asarray(time, dtype=float)
    if t.ndim != 1 or t.size == 0 or not np.all(np.isfinite(t)):
        raise BackendError(f"the result's time is not a finite 1-D record (shape {t.shape})")
    if np.any(np.diff(t) < 0):
        raise BackendError("the result's time decreases")
    grid = grid_times(stop_time, step)
    slack = 1e-9 * float(step)
    rows = np.searchsorted(t, grid + slack, side="right") - 1
    off = (rows < 0) | (np.abs(t[np.maximum(rows, 0)] - grid) > slack)
    if np.any(off):
        raise BackendError(f"the result has no row at t = {grid[np.argmax(off)]:.6g} s (grid step {step:g} s)")
    return rows
