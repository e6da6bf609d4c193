"""Run an SSP system through the project's master: ``wmr-cosim run LOOP.ssp`` and ``simulate LOOP.ssp``.

    res = run_ssp("LOOP.ssp", out=Path("results/loop"))      # closed loop: result.csv, summary.json, plots
    res = simulate_system("SPLIT.ssp", stop_time=2.0)         # open loop: a SimulationResult

The plant is the system's plant components (:class:`~orchestrate.ssp.system.SystemPlant`), the
controller its controller FMU (:class:`~orchestrate.ssp.system.FmuController`) or, in a system without
one, the law of a scenario's ``[controller]`` table made for the system plant (a model-based law reads
its parameters from the components). The master runs them unchanged (sampled mode, the Python loop), and
the result store writes what it writes for one plant (:mod:`orchestrate.results.store`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Callable, Mapping, Sequence

from orchestrate.cosim.isolated import simulate_isolated
from orchestrate.cosim.master import SimulationError, simulate
from orchestrate.cosim.open_loop import InputTable
from orchestrate.results.result import SimulationResult
from orchestrate.results.store import ResultStore
from orchestrate.scenario.registry import controller_params, make_controller
from orchestrate.scenario.run import prepare_out
from orchestrate.scenario.scenario import Scenario, default_scenario
from orchestrate.ssp.read import SspError, SystemDescription
from orchestrate.ssp.system import SspSystem, open_system
from orchestrate.units import si_unit

__all__ = ["run_ssp", "simulate_system", "experiment"]

POSE = ("x", "y", "theta")


def experiment(description: SystemDescription, start_time: float | None, stop_time: float | None,
               fallback_stop: float) -> tuple[float, float]:
    """``(start, stop)`` [s]: the arguments, else the SSP's ``DefaultExperiment``, else 0 and ``fallback_stop``.

    Parameters
    ----------
    description : the SSP's system description (:func:`~orchestrate.ssp.read.read_ssp`).
    start_time, stop_time : the caller's, None for the SSP's.
    fallback_stop : the stop time when neither gives one.

    Returns
    -------
    tuple of float
    """
    ssd = description
    start = start_time if start_time is not None else ssd.start_time if ssd.start_time is not None else 0.0
    stop = stop_time if stop_time is not None else ssd.stop_time if ssd.stop_time is not None else start + fallback_stop
    return float(start), float(stop)


def _pose_at_start(system: SspSystem, initial: Sequence[float] | None) -> list[float] | None:
    """The run's initial pose (SI): ``initial``, else the start values the system gives its pose outputs."""
    if initial is not None:
        return [float(v) for v in initial]
    maps = {m.role: m for m in system.plant.interface.outputs}
    try:
        return [system.plant.start_value(maps[r].name) * maps[r].scale for r in POSE]
    except (KeyError, LookupError, RuntimeError, ValueError):
        return None


def _driving_controller(system, name: str, sc: Scenario, scenario_law: bool,
                        controller_parameters: Mapping[str, float] | None):
    """The controller that drives ``system``: its controller FMU (with ``controller_parameters`` set), else the
    scenario's law.

    Parameters
    ----------
    system : the opened SSP system (:func:`open_system`).
    name : the SSP's file name, for the message.
    sc : the scenario whose ``[controller]`` drives a system without a controller FMU.
    scenario_law : the scenario's law was asked for: refused (:class:`SspError`) with a controller FMU.
    controller_parameters : values of the controller FMU's parameters; unused without one.

    Returns
    -------
    Controller
        The system's controller FMU or the scenario's law.
    """
    controller = system.controller
    if controller is None:
        return make_controller(controller_params(sc), sc.setpoint, system.plant, {})
    if scenario_law:
        raise SspError(f"{name} has a controller FMU (component '{controller.component}'): the "
                       f"scenario's law (--controller) drives a system without one")
    if controller_parameters:
        controller.set_parameters(controller_parameters)
    return controller


def run_ssp(path: str | Path, *, sc: Scenario | None = None, out: Path | None = None,
            stop_time: float | None = None, step: float | None = None, relative_tolerance: float | None = None,
            initial: Sequence[float] | None = None, controller_parameters: Mapping[str, float] | None = None,
            scenario_law: bool = False,
            progress: bool = True, plots: bool = True, animate: bool = False,
            formats: Sequence[str] = ("csv",), keep: bool = True, isolate: bool = False,
            log: Callable[[str], None] | None = None) -> SimulationResult:
    """Run the SSP's system in closed loop with the master; stream the record into ``out``.

    Parameters
    ----------
    path : the ``.ssp`` file.
    sc : the scenario whose ``[controller]`` drives a system without a controller FMU, and whose step
        is the default (default: the shipped default scenario). Its plant is not used.
    out : output folder (default ``results/<ssp stem>``).
    stop_time, step : run length and communication step [s]; default the SSP's ``DefaultExperiment``
        stop time (else the scenario's) and the scenario's step.
    relative_tolerance : handed to every FMU at initialization (their own integrators), default theirs.
    initial : the initial pose (x, y, theta) [m m rad], set on the plant's pose outputs; default the SSP's.
    controller_parameters : values of the controller FMU's parameters over the SSP's (``k``, ``x_d``, ...);
        without a controller FMU they are not used (the scenario's law has its own).
    scenario_law : the scenario's law was asked for (``--controller``): refused (SspError) for a system
        with a controller FMU.
    progress, plots, animate, formats, keep, isolate : as for :func:`~orchestrate.scenario.run.run_scenario`.
    log : where a one-line note goes (the controller used).

    Returns
    -------
    SimulationResult

    Raises
    ------
    SspError (the SSP refused, one line), PlantError, GainError, OutputLockedError, or
    :class:`~orchestrate.cosim.master.SimulationError` with the rows before it on disk.
    """
    sc = sc if sc is not None else default_scenario()
    system = open_system(path)
    try:
        controller = _driving_controller(system, Path(path).name, sc, scenario_law, controller_parameters)
        start, stop = experiment(system.description, None, stop_time, sc.stop_time)
        h = float(step if step is not None else sc.step)
        if system.controller is not None:
            system.controller.start_time, system.controller.step = start, h
            system.controller.tolerance = relative_tolerance
        pose = _pose_at_start(system, initial)
        if log is not None:
            log(f"{Path(path).name}: {len(system.description.components)} FMUs, controller "
                f"{'FMU' if system.controller is not None else sc.controller.get('type', 'dixon')}")
        target = prepare_out(out if out is not None else Path("results") / Path(path).stem)
    except BaseException:
        system.close()
        raise
    meta = {"ssp": str(Path(path).absolute()), "components": [c.name for c in system.description.components],
            "coupling": "Jacobi: each connection's value at the start of a step held over it"}
    if pose is not None:
        meta["initial"] = pose
    with ResultStore(target, plots=plots, animate=animate, formats=formats, record=SimulationResult) as store:
        store.meta = meta
        try:
            res = (simulate_isolated if isolate else simulate)(
                system.plant, controller, stop_time=stop, step=h, start_time=start,
                initial_pose=initial, relative_tolerance=relative_tolerance, progress=progress, meta=meta,
                loop="python", sink=store, keep=keep)
        except SimulationError as exc:
            store.finish(exc.result.status, exc.result.meta)
            if not keep:
                exc.result.totals = store.acc.summary(exc.result.status, exc.result.meta)
            raise
        finally:
            system.close()
        store.finish(res.status, res.meta)
    if not keep:
        res.totals = store.acc.summary(res.status, res.meta)
    return res


def simulate_system(path: str | Path, *, start_time: float | None = None, stop_time: float | None = None,
                    output_interval: float | None = None, start_values: Mapping[str, float] | None = None,
                    relative_tolerance: float | None = None, isolate: bool = False,
                    progress: bool | Callable[[float], None] = False) -> SimulationResult:
    """The SSP's system open loop (every component is plant; free inputs keep their start values).

    Parameters
    ----------
    path : the ``.ssp`` file.
    start_time, stop_time : [s]; default the SSP's ``DefaultExperiment``, else 0 and start + 1.
    output_interval : the communication step [s]; default (stop - start) / 500.
    start_values : by ``component.variable`` (FMU units), over the SSP's parameter values.
    relative_tolerance : handed to every FMU at initialization.
    isolate : run in a child process (the CLI does).
    progress : the master's progress bar (``True``) or a callable given the simulated time, as for one
        FMU (:func:`~orchestrate.cosim.open_loop.simulate_fmu`).

    Returns
    -------
    SimulationResult
        ``time``, the system's outputs (see :mod:`orchestrate.ssp.system`), then its free inputs.
    """
    system = open_system(path, controller=False)
    try:
        start, stop = experiment(system.description, start_time, stop_time, 1.0)
        h = float(output_interval) if output_interval else (stop - start) / 500
        if not (math.isfinite(h) and h > 0):
            raise SspError(f"output interval must be a positive number of seconds, got {output_interval}")
        plant = system.plant
        starts = {m.role: plant.start_value(m.name) * m.scale for m in plant.interface.inputs}
        table = InputTable(plant.input_roles, {}, {}, starts)
    except BaseException:
        system.close()
        raise
    meta = {"ssp": str(Path(path).absolute()), "components": [c.name for c in system.description.components],
            "fmi_type": "CoSimulation", "outputs": list(plant.output_roles),
            "output_units": {m.role: si_unit(m.unit) for m in plant.interface.outputs if m.unit and si_unit(m.unit)}}
    try:
        return (simulate_isolated if isolate else simulate)(
            plant, table, stop_time=stop, step=h, start_time=start, start_values=dict(start_values or {}),
            relative_tolerance=relative_tolerance, meta=meta, loop="python", progress=progress)
    finally:
        system.close()
