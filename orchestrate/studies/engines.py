"""One closed loop, three co-simulation engines: the project's master, libcosim and fmpy's SSP runner.

    report = compare_engines("scenario.toml", "results/engines")
    report.passed, report.max_deviation["libcosim"]["x"]

    wmr-cosim compare --engines [SCENARIO.toml] [--plant FMU] [--controller FMU] --out DIR

The scenario is exported as an SSP 1.0 archive (:mod:`orchestrate.ssp.export`: plant FMU, controller
FMU, connections, parameter values, default experiment) and run

1. **master** -- the project's master on the archive (:mod:`orchestrate.ssp.system`: the plant
   component as its plant, the controller FMU as its block, stepped before the plant), and once more
   on the same plant FMU with the project's Python sampled law (``DixonRegulator``), which must give
   the same record (``master_vs_python_law``);
2. **libcosim** -- the Open Simulation Platform's engine (``libcosimpy``) on the archive
   (``CosimExecution.from_ssp_file``: components, connections, the ``.ssv`` values, the step of the
   default experiment's OSP annotation);
3. **fmpy** -- fmpy's SSP runner ``fmpy.ssp.simulation.simulate_ssp`` on the archive, handed the
   archive's own ``.ssv`` values (read by fmpy's ``read_ssd``) and default experiment.

**The coupling** (which signal is read when; ``docs/engines.md`` says it at length). The controller
FMU samples its inputs when a ``doStep`` starts at a sample instant and holds its outputs until the
next one (``sample_period`` = the step ``h``):

* the master is controller-first (Gauss-Seidel): at ``t_i`` it reads the pose ``p_i``, evaluates the
  law ``u_i = L(p_i)`` and holds it while the plant steps to ``t_{i+1}``;
* libcosim steps every FMU from ``t_i`` with the inputs of ``t_i`` and transfers outputs after
  the step (Jacobi): the plant steps with the controller output read at ``t_i``, the sample of
  ``t_{i-1}``: ``u = L(p_{i-1})``, one step late. Over ``[t_0, t_1]`` the plant holds the controller's
  output after its initialization (libcosim's initialization passes ``p_0`` along the connection
  first): 0 for ``WMR.Control.DixonController``, whose first sample is at ``t_0`` in the first step,
  ``L(p_0)`` for a controller that samples during its initialization;
* fmpy's runner is Jacobi too, but starts every connector at 0: over ``[t_0, t_1]`` the plant gets
  ``v = omega = 0`` and the controller's first sample sees the pose ``(0, 0, 0)``; it labels each
  row with the time at the start of the step it has just taken (the rows are re-labelled here).

:class:`JacobiHold` is the master's law with an engine's coupling (:class:`Coupling`; libcosim's first
command is read from the controller FMU, :func:`controller_initial_outputs`); the master with it gives
libcosim's and fmpy's records to ``EXPLAINED_TOL`` (the same plant FMU, the same law), which is how
each difference is explained, and measured (``explained`` in ``engines.json``).

**The tube.** Against the master, each engine differs by a one-step delay of the commands and its
start-up, an ``O(h)`` perturbation of an exponentially stable loop: every deviation halves with
``h`` (``tests/ssp/test_engines.py``). The tube of a signal ``s`` is ``TUBE_STEPS * h * max |ds/dt|``
over the master's run: a one-step delay moves a command by at most ``h`` times its rate, and the
pose by what that command error integrates to while the loop damps it; ``TUBE_STEPS = 3`` leaves 2.6
times the largest deviation measured (libcosim's ``v`` on the default scenario at ``h`` = 10 ms).
A start-up command is outside any rate bound (0, or fmpy's sample of the pose ``(0, 0, 0)``, which is
not on the trajectory), so the pose's tube adds the displacement of the start-up commands,
``h * sum |u_engine - u_master|`` over them, and fmpy's commands are checked from ``t_0 + 2 h`` on,
once its controller has sampled a true pose.
"""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from orchestrate.controllers.block import BlockInfo
from orchestrate.controllers.dixon.regulator import DixonRegulator
from orchestrate.cosim.master import simulate
from orchestrate.errors import first_line, WmrCosimError
from orchestrate.plant.adapter import open_plant
from orchestrate.results.outdir import FileKinds, OutputFolder
from orchestrate.results.summary import jsonable
from orchestrate.scenario.closed_loop import scenario_gains
from orchestrate.scenario.scenario import Scenario
from orchestrate.ssp.export import (as_scenario, COMMANDS, CONTROLLER, Loop, loop_of_scenario, PLANT, POSE,
                                    read_default_experiment, write_ssp)
from orchestrate.textfile import atomic_write_file, atomic_write_text
from orchestrate.units import ROLE_UNIT

__all__ = ["EngineError", "EngineRun", "EnginesReport", "JacobiHold", "ENGINES", "SIGNALS", "UNITS",
           "TUBE_STEPS", "EXPLAINED_TOL", "Coupling", "couplings", "controller_initial_outputs", "tube_of",
           "checked_deviation", "overlay_figure", "ENGINE_KINDS", "run_master", "run_master_ssp", "run_libcosim",
           "run_fmpy", "compare_runs", "compare_engines"]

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
ENGINE_KINDS = FileKinds.of_names(("loop.ssp", "engines.json", "engines.md") +
                                  tuple(f"engines_{s}.png" for s in SIGNALS), last="engines.json")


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


@dataclass
class EnginesReport:
    """The three runs, the deviations from the master, the tube, the verdict and the files written."""

    runs: dict[str, EngineRun]
    #: ``{engine: {signal: max |engine - master|}}`` over every row (and libcosim vs fmpy)
    max_deviation: dict[str, dict[str, float]]
    #: ``{engine: {signal: deviation checked}}`` (:func:`checked_deviation`)
    checked: dict[str, dict[str, float]]
    #: ``{engine: {signal: tube half-width}}`` (:func:`tube_of`)
    tube: dict[str, dict[str, float]]
    explained: dict[str, dict[str, float]]
    step: float
    #: ``{signal: max |master on the SSP - master with the Python law|}``: the controller FMU is the law
    python_law: dict[str, float] = field(default_factory=dict)
    files: dict[str, Path] = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        inside = all(self.checked[e][s] <= self.tube[e][s] for e in self.tube for s in SIGNALS)
        same_law = all(d <= EXPLAINED_TOL for d in self.python_law.values())
        coupling = all(d <= EXPLAINED_TOL for e in self.explained for d in self.explained[e].values())
        return inside and same_law and coupling

    def summary_line(self) -> str:
        worst = {e: max(self.checked[e][s] / self.tube[e][s] for s in SIGNALS) for e in self.tube}
        return (f"{'PASS' if self.passed else 'FAIL'}: " +
                ", ".join(f"{e} at {w:.2g} of its tube" for e, w in worst.items()) +
                f"; coupling explained to {max(max(d.values()) for d in self.explained.values()):.1g}")


# -- the master with an engine's coupling ----------------------------------------------------------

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


class JacobiHold(BlockInfo):
    """A sampled law behind a Jacobi coupling: the command over ``[t_i, t_{i+1}]`` is the law's sample
    of ``t_{i-1}`` (what a master that steps plant and controller together from the same inputs hands
    the plant), and over ``[t_0, t_1]`` the coupling's first command; the first sample sees the
    coupling's first pose (:class:`Coupling`).

    State ``xc = [phi, x, y, theta, t]``: the inner law's phase, pose and time of the last sample
    (``t`` NaN before the first step). ``signals`` evaluates the inner law there; ``advance``
    propagates the inner phase from that sample to ``t`` with that pose held, and takes ``(t, p)``.

    Parameters
    ----------
    inner : DixonRegulator
        The sampled law (13)-(17), (38); its ``signals`` and ``advance`` do all the arithmetic.
    coupling : Coupling
        The engine's start.
    """

    measured_roles: tuple[str, ...] = ("x", "y", "theta")
    command_names: tuple[str, ...] = ("v", "omega")

    def __init__(self, inner: DixonRegulator, coupling: Coupling):
        self.inner = inner
        self.coupling = coupling
        self.signal_names = inner.signal_names
        self.n_states = 5
        self.setpoint, self.gains = inner.setpoint, inner.gains

    def initial_state(self) -> np.ndarray:
        return np.array([float(self.inner.initial_state()[0]), 0.0, 0.0, 0.0, math.nan])

    def signals(self, t: float, measured: np.ndarray, xc: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        if math.isnan(xc[4]):
            first = self.coupling.first_command
            if first is None:
                pose = measured if self.coupling.first_pose is None else np.asarray(self.coupling.first_pose, float)
                return self.inner.signals(t, pose, xc[:1], out)
            out = np.zeros(len(self.signal_names)) if out is None else out
            out[:] = 0.0
            out[0], out[1] = first
            return out
        return self.inner.signals(float(xc[4]), xc[1:4], xc[:1], out)

    def derivative(self, t: float, measured: np.ndarray, xc: np.ndarray) -> np.ndarray:
        raise EngineError("JacobiHold is a sampled block: run it in sampled mode")

    def advance(self, t: float, h: float, measured: np.ndarray, xc: np.ndarray) -> np.ndarray:
        if math.isnan(xc[4]):
            first = self.coupling.first_pose
            pose = np.asarray(measured, dtype=float)[:3] if first is None else np.asarray(first, dtype=float)
            return np.array([float(xc[0]), *pose, t])
        phi = self.inner.advance(float(xc[4]), t - float(xc[4]), xc[1:4], xc[:1])
        return np.array([float(phi[0]), float(measured[0]), float(measured[1]), float(measured[2]), t])


def controller_initial_outputs(loop: Loop, pose: Sequence[float]) -> tuple[float, float]:
    """``(v, omega)`` of the loop's controller FMU right after its initialization with its ``.ssv``
    values and the inputs ``pose`` (fmpy's FMI 2 calls): what libcosim hands the plant over
    ``[t_0, t_1]``, since its initialization passes the plant's initial pose to the controller.

    Parameters
    ----------
    loop : Loop
        The loop (its controller component and start time).
    pose : sequence of float
        ``(x, y, theta)`` at its inputs.

    Returns
    -------
    tuple of float
        The initial commands.
    """
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    comp = next(c for c in loop.components if c.name == CONTROLLER)
    md = read_model_description(str(comp.fmu), validate=False)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipped = extract(str(comp.fmu))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="probe")
    try:
        fmu.instantiate()
        fmu.setupExperiment(startTime=loop.start_time)
        names = list(comp.parameters) + list(POSE)
        values = [v for v, _ in comp.parameters.values()] + [float(p) for p in pose]
        fmu.setReal([vr[n] for n in names], values)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        v, omega = fmu.getReal([vr[c] for c in COMMANDS])
        fmu.terminate()
    finally:
        fmu.freeInstance()
        shutil.rmtree(unzipped, ignore_errors=True)
    return float(v), float(omega)


def couplings(loop: Loop, pose: Sequence[float]) -> dict[str, Coupling]:
    """Each engine's start (module docstring): libcosim's first command is the controller's initial
    output and its first sample sees ``p_0``; fmpy's runner starts every connector at 0.

    Parameters
    ----------
    loop : Loop
        The loop (its controller FMU is probed, :func:`controller_initial_outputs`).
    pose : sequence of float
        The initial pose ``(x, y, theta)``.

    Returns
    -------
    dict of str to Coupling
        ``{"libcosim": ..., "fmpy": ...}``.
    """
    return {"libcosim": Coupling("libcosim", controller_initial_outputs(loop, pose), None, 1),
            "fmpy": Coupling("fmpy", (0.0, 0.0), (0.0, 0.0, 0.0), 2)}


# -- the three engines ------------------------------------------------------------------------------

def _master_law(sc: Scenario) -> DixonRegulator:
    return DixonRegulator(scenario_gains(sc), sc.setpoint)


def run_master(sc: Scenario, loop: Loop, coupling: Coupling | None = None) -> EngineRun:
    """The project's master on the loop's plant FMU with the project's sampled law.

    Parameters
    ----------
    sc : Scenario
        The scenario the loop was made from (gains, setpoint, initial pose, start values).
    loop : Loop
        The exported loop (its plant FMU, step and stop time).
    coupling : Coupling, optional
        None: the master's own coupling; else that engine's (:class:`JacobiHold`).

    Returns
    -------
    EngineRun
        Rows ``t_0 ... t_N``.
    """
    law = _master_law(sc)
    block = law if coupling is None else JacobiHold(law, coupling)
    plant_fmu = next(c.fmu for c in loop.components if c.name == PLANT)
    plant = open_plant(plant_fmu, sc.interface_path() if plant_fmu == sc.plant_path() else None)
    start = {n: v for n, (v, _) in next(c for c in loop.components if c.name == PLANT).parameters.items()
             if n not in POSE}
    try:
        res = simulate(plant, block, stop_time=loop.stop_time, step=loop.step, mode="sampled",
                       initial_pose=sc.initial, start_values=start or None, start_time=loop.start_time)
    finally:
        plant.close()
    return _master_run("master" if coupling is None else f"master ({coupling.engine} coupling)", res,
                       {"law": "orchestrate DixonRegulator (Python, sampled)"})


def _master_run(name: str, res, meta: dict[str, Any]) -> EngineRun:
    """The master's record as an :class:`EngineRun`: the pose, and the commands the plant held (the
    ``<command>_cmd`` column where the record has one, e.g. after a limiter).

    Parameters
    ----------
    name : str
        The run's name.
    res : SimulationResult
        The master's record.
    meta : dict
        What the run says of itself (the status is added).

    Returns
    -------
    EngineRun
    """
    cols = {s: (f"{s}_cmd" if s in COMMANDS and f"{s}_cmd" in res else s) for s in SIGNALS}
    return EngineRun(name, np.asarray(res.time), {s: np.asarray(res[c]) for s, c in cols.items()},
                     {"status": res.status} | meta)


def run_master_ssp(ssp: Path, loop: Loop) -> EngineRun:
    """The project's master on the archive itself (:func:`orchestrate.ssp.system.open_system`: its plant
    component as the plant, its controller FMU as the block, stepped before the plant; the initial pose
    the archive's ``plant.ssv`` gives), at the loop's step.

    Parameters
    ----------
    ssp : Path
        An archive written by :func:`orchestrate.ssp.export.write_ssp`.
    loop : Loop
        The loop it holds (its step, start and stop time).

    Returns
    -------
    EngineRun
        Rows ``t_0 ... t_N``.
    """
    from orchestrate.ssp.system import open_system
    system = open_system(ssp)
    try:
        ctrl = system.controller
        if ctrl is None:
            raise EngineError(f"{ssp}: the project's master found no controller component")
        ctrl.start_time, ctrl.step = loop.start_time, loop.step
        maps = {m.role: m for m in system.plant.interface.outputs}
        pose = [system.plant.start_value(maps[r].name) * maps[r].scale for r in POSE]
        res = simulate(system.plant, ctrl, stop_time=loop.stop_time, step=loop.step, mode="sampled",
                       start_time=loop.start_time, initial_pose=pose, loop="python")
    finally:
        system.close()
    return _master_run("master", res, {"engine": "the project's master on the SSP (orchestrate.ssp), controller "
                                                 "FMU stepped before the plant"})


def _fmi2_cs_only(loop: Loop) -> None:
    from fmpy import read_model_description
    for c in loop.components:
        md = read_model_description(str(c.fmu), validate=False)
        if md.fmiVersion != "2.0" or md.coSimulation is None:
            raise EngineError(f"libcosim and fmpy's SSP runner step FMI 2.0 Co-Simulation FMUs; the {c.name} FMU "
                              f"{c.fmu.name} is FMI {md.fmiVersion}")


def _grid(start: float, stop: float, h: float) -> np.ndarray:
    n = int(round((stop - start) / h))
    return start + h * np.arange(n + 1)


def run_libcosim(ssp: Path) -> EngineRun:
    """libcosim on the archive ``ssp``: one row after each step, at ``t_1 ... t_N``.

    libcosim applies an ``.ssv`` value only to a parameter or an input (it logs a warning for any
    other and goes on): the plant's initial pose, start values of its outputs, is read from the
    archive's ``plant.ssv`` (by fmpy's reader) and set with ``real_initial_value``.

    Parameters
    ----------
    ssp : Path
        An archive written by :func:`orchestrate.ssp.export.write_ssp`.

    Returns
    -------
    EngineRun
        The pose and the plant's commands on the grid.
    """
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    start, stop, h = read_default_experiment(ssp)
    log_output_level(CosimLogLevel.ERROR)
    try:
        ex = CosimExecution.from_ssp_file(str(ssp))
    except AssertionError:
        raise EngineError(f"libcosim could not load {ssp} (its log above says why)") from None
    slaves = {s.name.decode(): s.index for s in ex.slave_infos()}
    refs = {n: {v.name.decode(): v.reference for v in ex.slave_variables(i)} for n, i in slaves.items()}
    for name, value in _ssv_values(ssp, PLANT).items():
        if name in refs[PLANT]:
            ex.real_initial_value(slaves[PLANT], refs[PLANT][name], value)
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    grid = _grid(start, stop, h)
    pose_refs = [refs[PLANT][s] for s in POSE]
    cmd_refs = [refs[CONTROLLER][s] for s in COMMANDS]
    rows = np.empty((len(grid) - 1, len(SIGNALS)))
    for i in range(len(grid) - 1):
        if not ex.step():
            raise EngineError(f"libcosim failed at t={grid[i]:g} s")
        rows[i, :3] = obs.last_real_values(slaves[PLANT], pose_refs)
        rows[i, 3:] = obs.last_real_values(slaves[CONTROLLER], cmd_refs)
    return EngineRun("libcosim", grid[1:], {s: rows[:, k] for k, s in enumerate(SIGNALS)},
                     {"engine": "libcosimpy 0.0.6 (libcosim), fixed-step Jacobi"})


def _ssv_values(ssp: Path, component: str) -> dict[str, float]:
    """``{name: value}`` of a component's ``.ssv`` bindings in the archive, as fmpy's ``read_ssd`` reads them."""
    from fmpy.ssp.ssd import read_ssd
    ssd = read_ssd(str(ssp))
    for c in ssd.system.elements:
        if c.name == component:
            return {p.name: float(p.value) for b in c.parameterBindings for s in b.parameterValues
                    for p in s.parameters}
    raise EngineError(f"{ssp}: no component '{component}'")


def run_fmpy(ssp: Path) -> EngineRun:
    """fmpy's SSP runner on the archive: handed its ``.ssv`` values and default experiment.

    ``simulate_ssp`` labels each row with the time at the start of the step it took; the rows are
    re-labelled with the time at its end (``t_1 ... t_N``), where the pose is.

    Parameters
    ----------
    ssp : Path
        An archive written by :func:`orchestrate.ssp.export.write_ssp`.

    Returns
    -------
    EngineRun
        The pose and the plant's commands on the grid.
    """
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import Parameter, ParameterSet
    start, stop, h = read_default_experiment(ssp)
    pset = ParameterSet(name="loop")
    for comp in (PLANT, CONTROLLER):
        for name, value in _ssv_values(ssp, comp).items():
            pset.parameters.append(Parameter(name=f"{comp}.{name}", type="Real", value=repr(value)))
    grid = _grid(start, stop, h)
    # fmpy's loop adds h to a float until it passes stop: ask for the grid's last step start + h/2
    try:
        rec = simulate_ssp(str(ssp), start_time=start, stop_time=float(grid[-2]) + 0.5 * h, step_size=h,
                           parameter_set=pset)
    except Exception as exc:  # fmpy raises plain exceptions (an FMU's failed call, a bad archive)
        raise EngineError(f"fmpy's SSP runner failed on {ssp.name}: {first_line(exc)}") from None
    if len(rec) != len(grid) - 1:
        raise EngineError(f"fmpy's SSP runner returned {len(rec)} rows, expected {len(grid) - 1}")
    names = {s: f"{PLANT}.{s}" for s in POSE} | {s: f"{PLANT}.{s}" for s in COMMANDS}
    return EngineRun("fmpy", grid[1:], {s: np.asarray(rec[n], dtype=float) for s, n in names.items()},
                     {"engine": "fmpy.ssp.simulation.simulate_ssp, fixed-step Jacobi, connectors start at 0"})


# -- the comparison ---------------------------------------------------------------------------------

def compare_runs(reference: EngineRun, other: EngineRun) -> dict[str, float]:
    """``{signal: max |other - reference|}`` over the times both recorded (to 1e-9 of a step).

    Parameters
    ----------
    reference, other : EngineRun
        The records.

    Returns
    -------
    dict of str to float
        The largest deviation of each signal (``inf`` where one is not finite).

    Raises
    ------
    EngineError
        No common time, or a signal missing or of another length than its times.
    """
    for run in (reference, other):
        for s in SIGNALS:
            if s not in run.values or len(run.values[s]) != len(run.time):
                raise EngineError(f"{run.name}: signal {s} missing or not one value per time")
    if len(reference.time) < 2:
        raise EngineError(f"{reference.name}: fewer than two rows")
    h = float(np.min(np.diff(reference.time)))
    idx = np.searchsorted(reference.time, other.time)
    idx = np.clip(idx, 0, len(reference.time) - 1)
    near = np.abs(reference.time[idx] - other.time) <= 1e-9 * h
    if not np.any(near):
        raise EngineError(f"{other.name} and {reference.name} share no time")
    out = {}
    for s in SIGNALS:
        d = np.abs(other.values[s][near] - reference.values[s][idx[near]])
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
    return {s: (full[s] if s in POSE else compare_runs(master, late)[s]) for s in SIGNALS}


def overlay_figure(signal: str, runs: dict[str, EngineRun], tubes: dict[str, dict[str, float]]):
    """The overlay of ``signal`` by every engine (top) and each engine's deviation from the master with
    its tube (bottom); axes labelled with units.

    Parameters
    ----------
    signal : str
        One of :data:`SIGNALS`.
    runs : dict of str to EngineRun
        The records, ``"master"`` among them.
    tubes : dict
        ``{engine: {signal: half-width}}``.

    Returns
    -------
    matplotlib.figure.Figure
        The figure (not drawn to a file).
    """
    from matplotlib.figure import Figure
    fig = Figure(figsize=(8, 5.5))
    top, bottom = fig.subplots(2, 1, sharex=True)
    master = runs["master"]
    for name, run in runs.items():
        top.plot(run.time, run.values[signal], lw=1.0, ls="-" if name == "master" else "--", label=name)
    top.set_ylabel(f"{signal} [{UNITS[signal]}]")
    top.legend(loc="best")
    top.set_title(f"{signal}: the project's master, libcosim and fmpy's SSP runner on one loop")
    for name, run in runs.items():
        if name == "master":
            continue
        ref = np.interp(run.time, master.time, master.values[signal])
        line, = bottom.plot(run.time, run.values[signal] - ref, lw=1.0, label=f"{name} - master")
        tube = tubes[name][signal]
        bottom.axhline(tube, color=line.get_color(), lw=0.6, ls=":", label=f"{name} tube ±{tube:.2g} {UNITS[signal]}")
        bottom.axhline(-tube, color=line.get_color(), lw=0.6, ls=":")
    bottom.set_ylabel(f"deviation [{UNITS[signal]}]")
    bottom.set_xlabel("time t [s]")
    bottom.legend(loc="best")
    fig.tight_layout()
    return fig


def _plot(path: Path, signal: str, runs: dict[str, EngineRun], tubes: dict[str, dict[str, float]]) -> None:
    fig = overlay_figure(signal, runs, tubes)
    atomic_write_file(path, lambda p: fig.savefig(p, dpi=100))


def _markdown(report: EnginesReport, title: str) -> str:
    lines = [f"# The closed loop on three engines: {title}", "",
             f"Step h = {report.step:g} s. Tube of each engine around the project's master: "
             f"{TUBE_STEPS:g} h max|ds/dt| of the master's run, plus for the pose the displacement of each engine's "
             f"start-up commands; fmpy's commands are checked from t_0 + 2 h on "
             f"(docs/engines.md).", "", f"Verdict: {report.summary_line()}", "",
             "| engine | " + " | ".join(f"{s} [{UNITS[s]}]" for s in SIGNALS) + " |",
             "|---|" + "---|" * len(SIGNALS)]
    for e in report.tube:
        lines.append(f"| {e}: deviation checked | " + " | ".join(f"{report.checked[e][s]:.3g}" for s in SIGNALS) + " |")
        lines.append(f"| {e}: tube | " + " | ".join(f"{report.tube[e][s]:.3g}" for s in SIGNALS) + " |")
    for e, d in report.max_deviation.items():
        lines.append(f"| {e}: max deviation, every row | " + " | ".join(f"{d[s]:.3g}" for s in SIGNALS) + " |")
    lines += ["", "The master with each engine's coupling (JacobiHold) against that engine, every row "
              f"(each must be below {EXPLAINED_TOL:g}):", "",
              "| engine | " + " | ".join(f"{s} [{UNITS[s]}]" for s in SIGNALS) + " |", "|---|" + "---|" * len(SIGNALS)]
    for e, d in report.explained.items():
        lines.append(f"| {e} | " + " | ".join(f"{d[s]:.2g}" for s in SIGNALS) + " |")
    lines += ["", "The project's master on the SSP (its controller FMU) against the master with the Python law "
              f"(must be below {EXPLAINED_TOL:g}): " + ", ".join(f"{s} {report.python_law[s]:.2g}" for s in SIGNALS)]
    return "\n".join(lines) + "\n"


def compare_engines(scenario: Scenario | str | Path | None, out_dir: str | Path | None, *,
                    plant: str | Path | None = None, controller: str | Path | None = None,
                    plots: bool = True, progress: Callable[[str], None] | None = None) -> EnginesReport:
    """Run the scenario's closed loop on the three engines and compare them (module docstring).

    Parameters
    ----------
    scenario : Scenario, str, Path or None
        The scenario (None: the shipped default).
    out_dir : str or Path or None
        Where ``loop.ssp``, ``engines.json``, ``engines.md`` and ``engines_<signal>.png`` go (one set,
        :class:`~orchestrate.results.outdir.OutputFolder`); None writes nothing (the archive goes to a
        temporary folder).
    plant, controller : str or Path, optional
        The FMUs (see :func:`orchestrate.ssp.export.loop_of_scenario`).
    plots : bool
        Write the overlay plots.
    progress : callable, optional
        Told the name of each engine as it starts.

    Returns
    -------
    EnginesReport
        The runs, deviations, tube and verdict.
    """
    sc = as_scenario(scenario)
    loop = loop_of_scenario(sc, plant=plant, controller=controller)
    _fmi2_cs_only(loop)
    say = progress or (lambda _m: None)
    if out_dir is None:
        tmp = Path(tempfile.mkdtemp(prefix="wmr-engines-"))
        try:
            return _compare(sc, loop, tmp / "loop.ssp", None, plots=False, say=say)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    with OutputFolder(out_dir, ENGINE_KINDS) as folder:
        report = _compare(sc, loop, folder.staging / "loop.ssp", folder.staging, plots=plots, say=say)
        folder.commit()
    out = Path(out_dir)
    report.files = {k: out / p.name for k, p in report.files.items()}
    return report


def _compare(sc: Scenario, loop: Loop, ssp: Path, out: Path | None, *, plots: bool,
             say: Callable[[str], None]) -> EnginesReport:
    write_ssp(loop, ssp)
    say("engine: the project's master on the SSP")
    runs = {"master": run_master_ssp(ssp, loop)}
    say("engine: libcosim")
    runs["libcosim"] = run_libcosim(ssp)
    say("engine: fmpy's SSP runner")
    runs["fmpy"] = run_fmpy(ssp)
    say("the master with the Python law, with each engine's coupling")
    python_law = compare_runs(runs["master"], run_master(sc, loop))
    coupled = couplings(loop, sc.initial)
    explained = {e: compare_runs(run_master(sc, loop, coupling=coupled[e]), runs[e]) for e in coupled}
    deviation = {e: compare_runs(runs["master"], runs[e]) for e in ("libcosim", "fmpy")}
    deviation["libcosim vs fmpy"] = compare_runs(runs["libcosim"], runs["fmpy"])
    engines = ("libcosim", "fmpy")
    checked = {e: checked_deviation(runs["master"], runs[e], coupled[e].startup) for e in engines}
    tube = {e: tube_of(runs["master"], runs[e], loop.step, coupled[e]) for e in engines}
    report = EnginesReport(runs, deviation, checked, tube, explained, loop.step, python_law)
    if out is None:
        return report
    files = {"ssp": ssp}
    if plots:
        for s in SIGNALS:
            files[f"plot_{s}"] = out / f"engines_{s}.png"
            _plot(files[f"plot_{s}"], s, runs, report.tube)
    files["markdown"] = atomic_write_text(out / "engines.md", _markdown(report, loop.description))
    files["json"] = atomic_write_text(out / "engines.json", json.dumps({
        "passed": report.passed,
        "step": loop.step, "stop_time": loop.stop_time, "tube_steps": TUBE_STEPS, "explained_tol": EXPLAINED_TOL,
        "scenario": {"initial": list(sc.initial), "setpoint": list(sc.setpoint), "controller": dict(sc.controller)},
        "fmus": {c.name: c.fmu.name for c in loop.components},
        "units": UNITS,
        "couplings": {e: dataclasses.asdict(c) for e, c in coupled.items()},
        "tube": report.tube,
        "checked_deviation": {e: {s: jsonable(v) for s, v in d.items()} for e, d in checked.items()},
        "max_deviation": {e: {s: jsonable(v) for s, v in d.items()} for e, d in deviation.items()},
        "explained": {e: {s: jsonable(v) for s, v in d.items()} for e, d in explained.items()},
        "master_vs_python_law": {s: jsonable(v) for s, v in python_law.items()},
        "engines": {e: r.meta for e, r in runs.items()},
    }, indent=2) + "\n")
    report.files = files
    return report
