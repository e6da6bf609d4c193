"""Run a :class:`~orchestrate.scenario.scenario.Scenario`: the one function the CLI and scripts share.

    res = run_scenario(default_scenario().with_overrides(k=2.0))   # writes results/default/
"""

from __future__ import annotations

import logging
import os
import warnings
from dataclasses import asdict
from pathlib import Path
from typing import Callable, Sequence


from orchestrate.checks import ArgumentTypeError
from orchestrate.cosim.isolated import run_isolated, simulate_isolated
from orchestrate.cosim.master import SimulationError, failure_message, simulate
from orchestrate.cosim.record import NonFiniteError
from orchestrate.plant.adapter import PlantError, open_plant
from orchestrate.plant.record import recording_interface
from orchestrate.results.result import SimulationResult
from orchestrate.results.summary import exceeds
from orchestrate.results.store import ResultStore
from orchestrate.scenario.closed_loop import closed_loop_fmu_path, scenario_gains, stream_closed_loop_fmu
from orchestrate.scenario.project import ensure_project_fmu
from orchestrate.scenario.registry import CONTROLLERS, controller_params, make_controller, with_sensors
from orchestrate.scenario.scenario import Scenario, ScenarioError

logger = logging.getLogger(__name__)

__all__ = ["make_controller", "controller_params", "ensure_project_fmu", "run_scenario", "prepare_out", "CONTROLLERS",
           "CommandLimitWarning", "limits_message"]


class CommandLimitWarning(UserWarning):
    """A run's peak command exceeded the scenario's ``[limits]`` (the robot could not follow it)."""


def limits_message(summary: dict) -> str | None:
    """The one-line warning for a run whose peak commands exceed its limits (``summary["limits"]``,
    :func:`~orchestrate.results.summary.limits_report`), or None when they do not.

    The start-up command of the kinematic law is ``|u_a(0)| ~ k (|w| + w^2) / alpha0`` (14), (40):
    a larger ``alpha0`` or ``phase0 = "aligned"`` (z_d(0) along z(0)) lowers it; a zero-order hold
    at a large step overshoots it, and a small ``delta_min`` lets ``k w / delta_d^2`` grow near the end.
    """
    lim = summary.get("limits")
    if not lim or not lim["exceeded"]:
        return None
    parts = [f"peak |{name}| = {peak:.3g} {unit} exceeds {key} = {limit:g} {unit}"
             for name, peak, key, limit, unit in (("v", lim["peak_v"], "v_max", lim["v_max"], "m/s"),
                                                  ("omega", lim["peak_omega"], "omega_max", lim["omega_max"], "rad/s"))
             if exceeds(peak, limit)]
    return (f"{' and '.join(parts)}: a robot of these limits cannot follow the commands; lower them with a "
            f"larger alpha0, phase0 = \"aligned\", a smaller step or a larger --delta-min "
            f"(or give the robot's own [limits] / --limits V_MAX OMEGA_MAX)")


def _warn_limits(res: SimulationResult) -> None:
    """Warn once (:class:`CommandLimitWarning`) if the run's peaks exceed its limits."""
    message = limits_message(res.summary())
    if message is not None:
        warnings.warn(message, CommandLimitWarning, stacklevel=3)


def prepare_out(out: Path) -> Path:
    """Create the output folder ``out`` (and its parents); one-line :class:`ScenarioError` if it cannot be.

    Parameters
    ----------
    out : Path
        The folder a run writes into.

    Returns
    -------
    Path
        ``out``, an existing folder this process may write into.

    Raises
    ------
    ScenarioError
        ``out`` is an existing file, lies under a file, has a name the file system refuses,
        cannot be created or is not writable (e.g. ``/proc/self``).
    """
    if out.exists() and not out.is_dir():
        raise ScenarioError(f"output folder {out} exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ScenarioError(f"cannot create output folder {out}: {exc.strerror or exc}") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise ScenarioError(f"output folder {out} is not writable")
    return out


def amplifier_limit(plant, start_values=None) -> dict[str, float]:
    """``{"V_max": limit}`` [V] for a plant that reports its applied (amplifier-limited) voltages and
    declares the limit as a parameter (with the scenario's ``start_values``), else ``{}``; the motors
    plot marks it (:func:`orchestrate.results.plots.draw_motors`)."""
    if "V_R_applied" not in plant.output_roles:
        return {}
    name = plant.interface.parameters.get("V_max", "V_max")
    try:
        return {"V_max": float((start_values or {}).get(name, plant.start_value(name)))}
    except PlantError:
        return {}


def run_scenario(sc: Scenario, *, progress: bool = True, plots: bool = True,
                 log: Callable[[str], None] | None = None, keep: bool = True,
                 formats: Sequence[str] = ("csv",), isolate: bool = False) -> SimulationResult:
    """Open the plant, make the controller, run the master, stream the results into ``sc.out``.

    The output folder is locked for the run (:class:`~orchestrate.results.store.OutputLockedError`
    if another run holds it); ``result.csv`` grows chunk by chunk while the run goes, and at the
    end ``result.csv``, ``summary.json`` (``status`` completed | failed | interrupted | terminated,
    ``rows``), the plots, ``scenario.toml`` and (if ``sc.animate``) ``animation.gif`` replace an
    earlier run's files as one set -- also when the run fails or a signal stops it.

    Parameters
    ----------
    sc : Scenario
    progress, plots : the progress bar; the PNG plots.
    log : where messages of the FMU build go.
    keep : return the whole record (default). ``False`` (the CLI): memory independent of the stop
        time; the result holds the last row, and its ``summary()`` is the one written to disk.
    formats : ``"csv"`` (``result.csv``) and/or ``"mat"`` (``result.mat``, the MAT v4 result layout of
        Dymola and OpenModelica; see :class:`~orchestrate.results.store.ResultStore`).
    isolate : run the simulation in a child process (:mod:`orchestrate.cosim.isolated`; the CLI does):
        Ctrl-C and SIGTERM end a run stuck inside an FMU call, and a crash or an ``exit()`` inside the
        FMU ends it as a failure naming the FMU and the FMI function, the rows so far kept.

    Returns
    -------
    SimulationResult
        The record (with ``keep=False`` its last row only) and the run's metadata.

    Raises
    ------
    ScenarioError, PlantError, GainError, OutputLockedError, StoreWriteError, or
    :class:`~orchestrate.cosim.master.SimulationError` (the rows before it already on disk).
    """
    if not isinstance(sc, Scenario):
        raise ArgumentTypeError(f"run_scenario needs a Scenario (orchestrate.load_scenario(path) or Scenario(...)), "
                                f"got {type(sc).__name__}")
    sc.validate()
    if sc.engine == "compiled":
        return _run_compiled(sc, plots=plots, formats=formats, keep=keep, isolate=isolate)
    path = ensure_project_fmu(sc.plant_path(), progress=log)
    plant = open_plant(path, sc.interface_path())      # one line naming the file if it is missing or broken
    try:                                     # bad gains are refused before anything is written
        controller = with_sensors(make_controller(controller_params(sc), sc.setpoint, plant, sc.start_values),
                                  sc, plant)
        if sc.record_names:          # the variables of [record]: more outputs of the same plant
            plant.set_interface(recording_interface(plant, sc.record_names,
                                                    taken=getattr(controller, "signal_names", ())))
    except BaseException:
        plant.close()
        raise
    out = prepare_out(sc.out_path())
    logger.debug("run: %s (%s, FMI %s) under %s, %g s in steps of %g s (%s mode), into %s", path.name, plant.kind,
                 plant.fmi_version, type(controller).__name__, sc.stop_time, sc.step, sc.mode, out)
    with ResultStore(out, plots=plots, animate=sc.animate, formats=formats, record=SimulationResult) as store:
        store.add_text("scenario.toml", sc.to_toml())
        meta = {"initial": list(sc.initial), "scenario": str(out / "scenario.toml"), "limits": sc.command_limits()}
        if getattr(controller, "info", None):
            meta["backstepping"] = controller.info
        if limit := amplifier_limit(plant, sc.start_values):
            meta["amplifier"] = limit
        store.meta = meta
        try:
            res = (simulate_isolated if isolate else simulate)(
                           plant, controller, stop_time=sc.stop_time, step=sc.step, mode=sc.mode,
                           initial_pose=sc.initial, start_values=sc.start_values, solver=sc.solver,
                           relative_tolerance=sc.relative_tolerance,
                           progress=progress, meta=meta, loop=sc.loop, sink=store, keep=keep)
        except SimulationError as exc:       # the rows before the failure are on disk, then the error
            store.finish(exc.result.status, exc.result.meta)
            if not keep:
                exc.result.totals = store.acc.summary(exc.result.status, exc.result.meta)
            raise       # no limit warning: the error's one line names the cause (summary.json has the peaks)
        store.finish(res.status, res.meta)
    if not keep:
        res.totals = store.acc.summary(res.status, res.meta)
    _warn_limits(res)
    return res


def _run_compiled(sc: Scenario, *, plots: bool, formats: Sequence[str], keep: bool,
                  isolate: bool = False) -> SimulationResult:
    """``engine = "compiled"``: the Modelica closed loop ``WMR.Examples.KinematicClosedLoop``
    (plant and regulator in one FMU, an error-controlled integrator inside), one ``doStep`` per communication
    step. The controller runs in continuous time inside the FMU (no zero-order hold), so the
    result matches ``mode = "continuous"`` of the Python master, not ``"sampled"``.
    """
    if Path(sc.plant).name not in ("Kinematic_ME3.fmu", "Kinematic_ME2.fmu", "Kinematic_CS3.fmu", "Kinematic_CS2.fmu"):
        raise ScenarioError("engine 'compiled' runs the Modelica closed loop of the kinematic plant only; "
                            f"plant {sc.plant!r} has no compiled closed loop")
    out = prepare_out(sc.out_path())
    with ResultStore(out, plots=plots, formats=formats, record=SimulationResult) as store:
        store.add_text("scenario.toml", sc.to_toml())
        gains = scenario_gains(sc)
        try:
            if isolate:
                res = run_isolated(lambda sink: stream_closed_loop_fmu(sc, sink, variant="CS3", keep=False),
                                   sink=store, keep=keep, fmu=closed_loop_fmu_path("CS3").name, fmi3=True)
            else:
                res = stream_closed_loop_fmu(sc, store, variant="CS3", keep=keep)
        except SimulationError as exc:       # the child was stopped or crashed: its rows are on disk
            store.finish(exc.result.status, exc.result.meta)
            if not keep:
                exc.result.totals = store.acc.summary(exc.result.status, exc.result.meta)
            raise
        res.meta |= {"engine": "compiled", "mode": "continuous (inside the FMU)", "controller": "WMR.Control.DixonRegulator",
                     "gains": {k: float(v) for k, v in asdict(gains).items()},
                     "plant": str(closed_loop_fmu_path("CS3")), "limits": sc.command_limits()}
        if res.status != "completed":
            # an FMI error status of the closed loop's doStep or a NaN: both what a diverging loop gives
            t_last = float(res.data[-1, 0]) if len(res.data) else 0.0
            msg = failure_message(NonFiniteError(res.status.removeprefix("failed: ")), gains, sc.step, t_last)
            res = SimulationResult(res.names, res.data, res.meta, f"failed: {msg}")
        store.finish(res.status, res.meta)
    if not keep:
        res.totals = store.acc.summary(res.status, res.meta)
    if res.status != "completed":
        raise SimulationError(res.status[len("failed: "):], res)
    _warn_limits(res)
    return res
