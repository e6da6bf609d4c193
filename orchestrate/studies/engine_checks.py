"""The pieces of ``compare --engines`` that judge: an engine's record, the comparison of two records,
the tube around the master's and the deviation checked against it (``docs/engines.md``).

:func:`compare_runs` compares two records on the reference's grid and refuses one it cannot
compare whole; :func:`tube_of` is ``TUBE_STEPS * h * max |ds/dt|`` of the master's record plus the
displacement of an engine's start-up commands (:class:`Coupling`); :func:`checked_deviation` is what
the tube is checked against.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from orchestrate.errors import WmrCosimError
from orchestrate.ssp.export import COMMANDS, POSE
from orchestrate.units import ROLE_UNIT

__all__ = ["EngineError", "EngineRun", "ENGINES", "SIGNALS", "UNITS", "TUBE_STEPS", "EXPLAINED_TOL", "Coupling",
           "compare_runs", "tube_of", "checked_deviation"]

ENGINES: tuple[str, ...] = ("master", "libcosim", "fmpy")
#: The signals compared: the pose the plant outputs and the commands the plant is given.
SIGNALS: tuple[str, ...] = POSE + COMMANDS
#: Each compared signal's unit (the project's role table).
UNITS = {s: ROLE_UNIT[s] for s in SIGNALS}
#: Tube half-width in steps' worth of each signal's largest rate (module docstring).
TUBE_STEPS = 3.0
#: The master with an engine's coupling (:class:`JacobiHold`) against that engine: the same plant FMU
#: stepped by the same doStep sequence and the same law in the same arithmetic; what is left is the
#: plant's own integrator (error-controlled to 1e-9) seeing inputs written through another path.
EXPLAINED_TOL = 1e-9


class EngineError(WmrCosimError, RuntimeError):
    """An engine could not run the loop, or its record cannot be compared (one line)."""


@dataclass
class EngineRun:
    """One engine's record on the grid ``t_i``: the pose after the step to ``t_i``, and the commands
    the plant holds over the next step."""

    name: str
    time: np.ndarray
    values: dict[str, np.ndarray]
    meta: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Coupling:
    """How a Jacobi engine starts the loop (after the start both hand the plant the controller's sample
    of the step before).

    Attributes
    ----------
    engine : str
        Whose coupling.
    first_command : tuple of float or None
        ``(v, omega)`` the plant holds over ``[t_0, t_1]``; None: the controller's first sample (of
        ``first_pose``), as a controller that samples during its initialization gives.
    first_pose : tuple of float or None
        The pose the controller's first sample (at ``t_0``) sees; None: the plant's ``p_0``.
    startup : int
        Steps whose commands are not the delayed law's: 1 (only ``[t_0, t_1]``) or 2 (also
        ``[t_1, t_2]``, when the first sample saw another pose).
    """

    engine: str
    first_command: tuple[float, float] | None
    first_pose: tuple[float, float, float] | None
    startup: int

def compare_runs(reference: EngineRun, other: EngineRun, *, skip: int = 1) -> dict[str, float]:
    """``{signal: max |other - reference|}`` over the rows of ``other``, each at a time of ``reference``
    (to 1e-9 of a step); ``other`` must cover the reference's span: its rows are the reference's times
    without a gap, to the reference's last, from at most ``skip`` rows after its first.

    Parameters
    ----------
    reference, other : EngineRun
        The records (times strictly increasing, at least two rows each).
    skip : int
        Leading rows of ``reference`` that ``other`` may lack: 1, an engine's record starts at ``t_1``,
        one step after the master's; :func:`checked_deviation` asks for more.

    Returns
    -------
    dict of str to float
        The largest deviation of each signal (``inf`` where one is not finite).

    Raises
    ------
    EngineError
        A signal missing or of another length than its times; fewer than two rows, a time not finite
        or not increasing; no common time, a row of ``other`` at a time the reference lacks, or a
        record that does not cover the reference's span (truncated, a gap, a late start).
    """
    for run in (reference, other):
        for s in SIGNALS:
            if s not in run.values or len(run.values[s]) != len(run.time):
                raise EngineError(f"{run.name}: signal {s} missing or not one value per time")
        t = np.asarray(run.time, dtype=float)
        if len(t) < 2:
            raise EngineError(f"{run.name}: fewer than two rows ({len(t)})")
        if not np.all(np.isfinite(t)):
            raise EngineError(f"{run.name}: a time is not finite (row {int(np.argmin(np.isfinite(t)))})")
        if not np.all(np.diff(t) > 0):
            raise EngineError(f"{run.name}: times not strictly increasing (row {int(np.argmin(np.diff(t) > 0)) + 1})")
    ref_t, t = np.asarray(reference.time, dtype=float), np.asarray(other.time, dtype=float)
    h = float(np.min(np.diff(ref_t)))
    idx = np.clip(np.searchsorted(ref_t, t), 0, len(ref_t) - 1)
    below = np.clip(idx - 1, 0, len(ref_t) - 1)          # the nearer of the two neighbours
    idx = np.where(np.abs(ref_t[below] - t) < np.abs(ref_t[idx] - t), below, idx)
    near = np.abs(ref_t[idx] - t) <= 1e-9 * h
    if not np.any(near):
        raise EngineError(f"{other.name} and {reference.name} share no time")
    if not np.all(near):
        raise EngineError(f"{other.name}: a row at t={t[np.argmin(near)]:g} s, a time {reference.name} lacks")
    if np.any(np.diff(idx) != 1):
        k = int(np.argmax(np.diff(idx) != 1))
        raise EngineError(f"{other.name} lacks rows of {reference.name} between t={t[k]:g} and {t[k + 1]:g} s")
    if idx[-1] != len(ref_t) - 1:
        raise EngineError(f"{other.name} ends at t={t[-1]:g} s, {reference.name} at {ref_t[-1]:g} s: truncated")
    if idx[0] > skip:
        raise EngineError(f"{other.name} starts at t={t[0]:g} s, {idx[0]} rows after {reference.name} "
                          f"(at most {skip})")
    out = {}
    for s in SIGNALS:
        d = np.abs(np.asarray(other.values[s], dtype=float) - np.asarray(reference.values[s], dtype=float)[idx])
        out[s] = float(np.max(d)) if np.all(np.isfinite(d)) else math.inf
    return out


def tube_of(master: EngineRun, run: EngineRun, h: float, coupling: Coupling | None = None) -> dict[str, float]:
    """The tube of ``run`` around ``master`` (module docstring): ``TUBE_STEPS * h * max |ds/dt|`` of the
    master's record, plus for the pose the direct displacement of the coupling's start-up commands,
    ``h * sum |u_engine - u_master|`` over them (the first, over ``[t_0, t_1]``, is not in the engine's
    record: it is the coupling's first command).

    Parameters
    ----------
    master, run : EngineRun
        The master's record (rows from ``t_0``) and the engine's (rows from ``t_1``).
    h : float
        The communication step [s].
    coupling : Coupling, optional
        The engine's start; None: no start-up allowance.

    Returns
    -------
    dict of str to float
        The half-width of each signal's tube.
    """
    startup = 0 if coupling is None else coupling.startup
    if len(master.time) < startup + 2:
        raise EngineError(f"{master.name}: {len(master.time)} rows, too few for a tube")
    out = {s: TUBE_STEPS * h * float(np.max(np.abs(np.diff(master.values[s])) / np.diff(master.time)))
           for s in SIGNALS}
    if coupling is not None:
        first = coupling.first_command
        err = {c: (0.0 if first is None else abs(first[k] - float(master.values[c][0])))
               for k, c in enumerate(COMMANDS)}
        for k in range(startup - 1):                                        # the recorded start-up commands
            for c in COMMANDS:
                err[c] += abs(float(run.values[c][k]) - float(master.values[c][k + 1]))
        out["x"] += h * err["v"]
        out["y"] += h * err["v"]
        out["theta"] += h * err["omega"]
    return out


def checked_deviation(master: EngineRun, run: EngineRun, startup: int = 0) -> dict[str, float]:
    """``{signal: max |run - master|}``: the pose over every row, the commands after the engine's
    ``startup`` steps (from ``t_startup`` on, where its controller has sampled a true pose).

    Parameters
    ----------
    master, run : EngineRun
        The records.
    startup : int
        As :attr:`Coupling.startup`.

    Returns
    -------
    dict of str to float
        The deviation the tube is checked against.
    """
    full = compare_runs(master, run)
    if startup <= 1:
        return full
    late = EngineRun(run.name, run.time[startup - 1:], {s: v[startup - 1:] for s, v in run.values.items()})
    commands = compare_runs(master, late, skip=startup)
    return {s: (full[s] if s in POSE else commands[s]) for s in SIGNALS}
