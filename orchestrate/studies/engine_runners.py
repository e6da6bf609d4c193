"""The three engines on an exported loop, each record an :class:`~orchestrate.studies.engine_checks.EngineRun`
on the grid ``t_i`` (``docs/engines.md``): the project's master on the archive (:func:`run_master_ssp`)
and on the loop's plant FMU with the Python law (:func:`run_master`, optionally behind an engine's
coupling), libcosim (:func:`run_libcosim`) and fmpy's SSP runner (:func:`run_fmpy`).
"""

from __future__ import annotations

import multiprocessing
import signal
import sys
from pathlib import Path
from typing import Any

import numpy as np

from orchestrate.controllers.dixon.regulator import DixonRegulator
from orchestrate.cosim.master import simulate
from orchestrate.checks import whole_steps
from orchestrate.docstrings import fill_doc
from orchestrate.errors import first_line
from orchestrate.plant.adapter import open_plant
from orchestrate.scenario.closed_loop import scenario_gains
from orchestrate.scenario.scenario import Scenario
from orchestrate.ssp.export import COMMANDS, CONTROLLER, Loop, PLANT, POSE, read_default_experiment
from orchestrate.studies.engine_checks import Coupling, EngineError, EngineRun, SIGNALS
from orchestrate.studies.engine_coupling import JacobiHold

__all__ = ["run_master", "run_master_ssp", "run_libcosim", "run_fmpy", "check_fmi2_cs"]

#: What the runners on an archive share (:func:`orchestrate.docstrings.fill_doc`): the archive; and the
#: whole interface of libcosim's and fmpy's runners (the archive in, the record on its grid out).
_SSP = """
    ssp : Path
        An archive written by :func:`orchestrate.ssp.export.write_ssp`.
"""
_ARCHIVE_DOC = {"ssp": _SSP, "engine_sections": """
    Parameters
    ----------""" + _SSP + """
    Returns
    -------
    EngineRun
        The pose and the plant's commands on the grid.
"""}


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
    component = next(c for c in loop.components if c.name == PLANT)
    plant = open_plant(component.fmu, sc.interface_path() if component.fmu == sc.plant_path() else None)
    start = {n: v for n, (v, _) in component.parameters.items() if n not in POSE}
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


@fill_doc(_ARCHIVE_DOC)
def run_master_ssp(ssp: Path, loop: Loop) -> EngineRun:
    """The project's master on the archive itself (:func:`orchestrate.ssp.system.open_system`: its plant
    component as the plant, its controller FMU as the block, stepped before the plant; the initial pose
    the archive's ``plant.ssv`` gives), at the loop's step.

    Parameters
    ----------
    %(ssp)s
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


def check_fmi2_cs(loop: Loop) -> None:
    """EngineError unless every FMU of ``loop`` is FMI 2.0 Co-Simulation (what libcosim and fmpy's SSP
    runner step); the model descriptions the loop already read.

    Parameters
    ----------
    loop : Loop
        The loop (:func:`~orchestrate.ssp.export.loop_of_scenario`).
    """
    for c in loop.components:
        md = c.read_model_description()
        if md.fmiVersion != "2.0" or md.coSimulation is None:
            raise EngineError(f"libcosim and fmpy's SSP runner step FMI 2.0 Co-Simulation FMUs; the {c.name} FMU "
                              f"{c.fmu.name} is FMI {md.fmiVersion}")


def _grid(ssp: Path) -> tuple[np.ndarray, float]:
    """The communication grid ``t_0 ... t_N`` of the archive's default experiment, and its step ``h``."""
    start, stop, h = read_default_experiment(ssp)
    n = whole_steps(stop - start, h, "the engines' span", error=EngineError)
    return start + h * np.arange(n + 1), h


@fill_doc(_ARCHIVE_DOC)
def run_libcosim(ssp: Path) -> EngineRun:
    """libcosim on the archive ``ssp``: one row after each step, at ``t_1 ... t_N``, in a child process.

    libcosim and the FMUs it loads run in a process forked for the run (:func:`_libcosim_rows` there),
    which sends the record back through a pipe: an FMU that crashes libcosim (a segmentation fault, an
    abort) or calls ``exit()`` ends the comparison with one line instead of taking the study's process
    with it, and libcosim's own memory never outlives the run (in the study's process it sometimes
    aborted the interpreter at exit). An interrupt here stops the child.

    %(engine_sections)s
    """
    ctx = multiprocessing.get_context("fork")
    receive, send = ctx.Pipe(duplex=False)
    for stream in (sys.stdout, sys.stderr):        # not written twice by the child
        stream.flush()
    child = ctx.Process(target=_libcosim_child, args=(Path(ssp), send), name="wmr-libcosim", daemon=True)
    child.start()
    send.close()
    try:
        kind, value = receive.recv()
    except EOFError:                               # the child ended without its answer
        kind = None
    except BaseException:                          # an interrupt here: the child goes too
        child.kill()
        raise
    finally:
        receive.close()
        child.join()
    if kind is None:
        raise EngineError(f"libcosim ended on {Path(ssp).name} without a result: {_ending(child.exitcode)}")
    if kind == "error":
        raise EngineError(value)
    return value


def _ending(code: int | None) -> str:
    """How a process ended, from its exit code (``-N``: signal N)."""
    if code is not None and code < 0:
        try:
            return f"killed by {signal.Signals(-code).name} (a crash inside libcosim or an FMU)"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit code {code} (an FMU called exit()?)"


def _libcosim_child(ssp: Path, send) -> None:
    """The forked child of :func:`run_libcosim`: its record, or its error's one line, through ``send``."""
    try:
        message = ("run", _libcosim_rows(ssp))
    except EngineError as exc:
        message = ("error", str(exc))
    except BaseException as exc:  # noqa: BLE001 -- reported in the parent as one line
        message = ("error", f"libcosim failed: {first_line(exc)}")
    send.send(message)
    send.close()


@fill_doc(_ARCHIVE_DOC)
def _libcosim_rows(ssp: Path) -> EngineRun:
    """:func:`run_libcosim`'s work, in the process that calls it (the child :func:`run_libcosim` forks).

    libcosim applies an ``.ssv`` value only to a parameter or an input (it logs a warning for any
    other and goes on): the plant's initial pose, start values of its outputs, is read from the
    archive's ``plant.ssv`` (by fmpy's reader) and set with ``real_initial_value``.

    %(engine_sections)s
    """
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    grid, _ = _grid(ssp)
    log_output_level(CosimLogLevel.ERROR)
    try:
        ex = CosimExecution.from_ssp_file(str(ssp))
    except AssertionError:
        raise EngineError(f"libcosim could not load {ssp} (its log above says why)") from None
    slaves = {s.name.decode(): s.index for s in ex.slave_infos()}
    refs = {n: {v.name.decode(): v.reference for v in ex.slave_variables(i)} for n, i in slaves.items()}
    for name, value in _ssv_values(_read_ssd(ssp), PLANT, ssp).items():
        if name in refs[PLANT]:
            ex.real_initial_value(slaves[PLANT], refs[PLANT][name], value)
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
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


def _read_ssd(ssp: Path):
    """fmpy's reading of the archive's ``SystemStructure.ssd`` (its ``.ssv`` values resolved), once per run."""
    from fmpy.ssp.ssd import read_ssd
    try:
        return read_ssd(str(ssp))
    except Exception as exc:  # fmpy raises plain exceptions on a bad archive or XML
        raise EngineError(f"fmpy cannot read {ssp.name}: {first_line(exc)}") from None


def _ssv_values(ssd, component: str, ssp: Path) -> dict[str, float]:
    """``{name: value}`` of a component's ``.ssv`` bindings in ``ssd`` (fmpy's reading of ``ssp``)."""
    for c in ssd.system.elements:
        if c.name == component:
            return {p.name: float(p.value) for b in c.parameterBindings for s in b.parameterValues
                    for p in s.parameters}
    raise EngineError(f"{ssp}: no component '{component}'")


@fill_doc(_ARCHIVE_DOC)
def run_fmpy(ssp: Path) -> EngineRun:
    """fmpy's SSP runner on the archive: handed its ``.ssv`` values and default experiment.

    ``simulate_ssp`` labels each row with the time at the start of the step it took; the rows are
    re-labelled with the time at its end (``t_1 ... t_N``), where the pose is.

    %(engine_sections)s
    """
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import Parameter, ParameterSet
    grid, h = _grid(ssp)
    start = float(grid[0])
    pset = ParameterSet(name="loop")
    ssd = _read_ssd(ssp)                # one reading for both components' values
    for comp in (PLANT, CONTROLLER):
        for name, value in _ssv_values(ssd, comp, ssp).items():
            pset.parameters.append(Parameter(name=f"{comp}.{name}", type="Real", value=repr(value)))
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
