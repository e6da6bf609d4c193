"""Run a :class:`~orchestrate.scenario.scenario.Scenario`: the one function the CLI and scripts share.

    res = run_scenario(default_scenario().with_overrides(k=2.0))   # writes results/default/
"""

from __future__ import annotations

import os
from dataclasses import asdict
from pathlib import Path
from typing import Callable

import numpy as np

from orchestrate.cosim.master import SimulationError, failure_message, simulate
from orchestrate.cosim.record import NonFiniteError
from orchestrate.plant.adapter import PlantError, open_plant
from orchestrate.results.plots import animate
from orchestrate.results.result import SimulationResult
from orchestrate.scenario.closed_loop import closed_loop_fmu_path, run_closed_loop_fmu, scenario_gains
from orchestrate.scenario.project import ensure_project_fmu
from orchestrate.scenario.registry import CONTROLLERS, controller_params, make_controller
from orchestrate.scenario.scenario import Scenario, ScenarioError

__all__ = ["make_controller", "controller_params", "ensure_project_fmu", "run_scenario", "prepare_out", "CONTROLLERS"]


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


def run_scenario(sc: Scenario, *, progress: bool = True, plots: bool = True,
                 log: Callable[[str], None] | None = None) -> SimulationResult:
    """Open the plant, make the controller, run the master, write results into ``sc.out``.

    Writes ``result.csv``, ``summary.json``, the plots, ``scenario.toml`` and (if
    ``sc.animate``) ``animation.gif``. Raises ScenarioError, PlantError, GainError or
    :class:`~orchestrate.cosim.master.SimulationError` (partial results already written).
    """
    sc.validate()
    if sc.engine == "compiled":
        return _run_compiled(sc, plots=plots)
    path = ensure_project_fmu(sc.plant_path(), progress=log)
    if not path.is_file():
        raise PlantError(f"plant FMU not found: {path}")
    plant = open_plant(path, sc.interface_path())
    controller = make_controller(controller_params(sc), sc.setpoint, plant, sc.start_values)
    out = prepare_out(sc.out_path())
    (out / "scenario.toml").write_text(sc.to_toml())
    meta = {"initial": list(sc.initial), "scenario": str(out / "scenario.toml")}
    if getattr(controller, "info", None):
        meta["backstepping"] = controller.info
    try:
        res = simulate(plant, controller, stop_time=sc.stop_time, step=sc.step, mode=sc.mode,
                       initial_pose=sc.initial, start_values=sc.start_values, integrator=sc.integrator,
                       progress=progress, meta=meta, loop=sc.loop)
    except SimulationError as exc:          # the rows before the failure go to disk, then the error
        exc.result.save(out, plots=plots)
        raise
    res.save(out, plots=plots)
    if sc.animate:
        animate(res, out / "animation.gif")
    return res


def _run_compiled(sc: Scenario, *, plots: bool) -> SimulationResult:
    """``engine = "compiled"``: the Modelica closed loop ``WMR.Examples.KinematicClosedLoop``
    (plant and regulator in one FMU, RK4 at 1 ms inside), one ``doStep`` per communication
    step. The controller runs in continuous time inside the FMU (no zero-order hold), so the
    result matches ``mode = "continuous"`` of the Python master, not ``"sampled"``.
    """
    if Path(sc.plant).name not in ("Kinematic_ME3.fmu", "Kinematic_ME2.fmu", "Kinematic_CS3.fmu", "Kinematic_CS2.fmu"):
        raise ScenarioError("engine 'compiled' runs the Modelica closed loop of the kinematic plant only; "
                            f"plant {sc.plant!r} has no compiled closed loop")
    out = prepare_out(sc.out_path())
    (out / "scenario.toml").write_text(sc.to_toml())
    gains = scenario_gains(sc)
    res = run_closed_loop_fmu(sc, variant="CS3")
    res.meta |= {"engine": "compiled", "mode": "continuous (inside the FMU)", "controller": "WMR.Control.DixonRegulator",
                 "gains": {k: float(v) for k, v in asdict(gains).items()},
                 "plant": str(closed_loop_fmu_path("CS3"))}
    bad = ~np.all(np.isfinite(res.data), axis=1)
    if bad.any() or res.status != "completed":
        first = int(np.argmax(bad)) if bad.any() else len(res)
        cause = res.status.removeprefix("failed: ") if res.status != "completed" else \
            f"non-finite values at t = {res.data[first, 0]:.6g} s"
        # an FMI error status of the closed loop's doStep or a NaN: both what a diverging loop gives
        msg = failure_message(NonFiniteError(cause), gains, sc.step, float(res.data[first - 1, 0]) if first else 0.0)
        res = SimulationResult(res.names, res.data[:first], res.meta, f"failed: {msg}")
        res.save(out, plots=plots)
        raise SimulationError(msg, res)
    res.save(out, plots=plots)
    return res
