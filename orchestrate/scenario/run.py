"""Run a :class:`~orchestrate.scenario.scenario.Scenario`: the one function the CLI and scripts share.

    res = run_scenario(default_scenario().with_overrides(k=2.0))   # writes results/default/
"""

from __future__ import annotations

import importlib
import re
from pathlib import Path

import numpy as np
from typing import Any, Callable

from orchestrate.controllers.baselines.common import BASELINES
from orchestrate.cosim.master import simulate
from orchestrate.plant.adapter import PlantError, open_plant
from orchestrate.results.result import SimulationResult
from orchestrate.scenario.scenario import PROJECT_FMU_DIR, Scenario, ScenarioError

__all__ = ["make_controller", "controller_params", "ensure_project_fmu", "run_scenario", "CONTROLLERS"]


def _dixon(params: dict[str, Any], setpoint, plant=None, start_values=None):
    """``compiled = true``: the same law as a C kernel (bit-identical, ~5x cheaper per step)."""
    from orchestrate.controllers.dixon.regulator import DixonRegulator
    from orchestrate.controllers.dixon.gains import DixonGains

    params = dict(params)
    if params.pop("compiled", False):
        from orchestrate.controllers.dixon.compiled import CompiledDixonRegulator

        return CompiledDixonRegulator(DixonGains(**params), setpoint)
    return DixonRegulator(DixonGains(**params), setpoint)


def _lazy(module: str, factory: str) -> Callable:
    """``module.factory(params, setpoint, plant, start_values)``, imported on first use."""
    def make(params: dict[str, Any], setpoint, plant=None, start_values=None):
        return getattr(importlib.import_module(module), factory)(params, setpoint, plant, start_values)
    make.__name__ = factory
    return make


#: Controllers whose inner loop is designed for the sampling period: they get ``sample_time = step``
#: in sampled mode (a zero-order-hold design), none in continuous mode.
SAMPLED_DESIGNS = ("backstepping-current", "backstepping-voltage")


def _baseline(name: str) -> Callable:
    def factory(params: dict[str, Any], setpoint, plant=None, start_values=None):
        from orchestrate.controllers.baselines.common import make_baseline

        return make_baseline(name, setpoint, **params)
    return factory


#: Controller types a scenario's ``[controller] type`` can name -> factory(params, setpoint, plant, start_values).
CONTROLLERS: dict[str, Callable] = {
    "dixon": _dixon,
    "backstepping": _lazy("orchestrate.controllers.dynamic.backstepping", "make_backstepping"),
    "backstepping-current": _lazy("orchestrate.controllers.dynamic.cascade", "make_backstepping_current"),
    "backstepping-voltage": _lazy("orchestrate.controllers.dynamic.voltage_backstepping", "make_voltage_backstepping"),
    **{name: _baseline(name) for name in BASELINES},
}


def make_controller(spec: dict[str, Any], setpoint, plant=None, start_values: dict[str, float] | None = None) -> Any:
    """Build the controller block a scenario's ``[controller]`` table describes.

    ``plant`` lets a model-based controller read the plant's own parameters (one source of truth),
    with the scenario's ``start_values`` applied, so the controller's model matches the plant as run.
    """
    params = dict(spec)
    kind = params.pop("type", "dixon")
    if kind not in CONTROLLERS:
        raise ScenarioError(f"unknown controller type {kind!r}; known: {', '.join(CONTROLLERS)}")
    try:
        return CONTROLLERS[kind](params, setpoint, plant, start_values)
    except TypeError as exc:  # unknown gain name
        raise ScenarioError(f"controller {kind!r}: {exc}") from None


_PROJECT_FMU = re.compile(r"^(?P<model>\w+)_(?P<variant>ME3|ME2|CS3|CS2)\.fmu$")


def ensure_project_fmu(path: Path, progress: Callable[[str], None] | None = None) -> Path:
    """If ``path`` names one of the project's own FMUs in ``fmus/`` and it is missing, build it."""
    m = _PROJECT_FMU.match(path.name)
    if path.is_file() or m is None or path.resolve().parent != PROJECT_FMU_DIR.resolve():
        return path
    from orchestrate.compiler.pipeline import DEFAULT_MODELS, build_all

    model = m["model"]
    if model not in DEFAULT_MODELS:
        return path
    built = build_all(PROJECT_FMU_DIR.parent / "modelica", PROJECT_FMU_DIR,
                      models={model: DEFAULT_MODELS[model]}, progress=progress)
    return Path(built[model][m["variant"]])


def controller_params(sc: Scenario) -> dict[str, Any]:
    """The scenario's ``[controller]`` table with ``phase0 = "aligned"`` resolved to the angle
    that points z_d(0) along z(0) (:func:`~orchestrate.controllers.dixon.regulator.aligned_phase`)."""
    spec = dict(sc.controller)
    if spec.get("type") in SAMPLED_DESIGNS and sc.mode == "sampled" and sc.engine == "python":
        spec.setdefault("sample_time", sc.step)
    if spec.get("phase0") != "aligned":
        return spec
    from orchestrate.controllers.dixon.regulator import aligned_phase

    return spec | {"phase0": aligned_phase(sc.initial, sc.setpoint)}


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
    plant = open_plant(path, sc.interface)
    controller = make_controller(controller_params(sc), sc.setpoint, plant, sc.start_values)
    out = Path(sc.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "scenario.toml").write_text(sc.to_toml())
    meta = {"initial": list(sc.initial), "scenario": str(out / "scenario.toml")}
    if getattr(controller, "info", None):
        meta["backstepping"] = controller.info
    res = simulate(plant, controller, stop_time=sc.stop_time, step=sc.step, mode=sc.mode,
                   initial_pose=sc.initial, start_values=sc.start_values, integrator=sc.integrator,
                   out_dir=out, plots=plots, progress=progress, meta=meta, loop=sc.loop)
    if sc.animate:
        from orchestrate.results.plots import animate

        animate(res, out / "animation.gif")
    return res


def _run_compiled(sc: Scenario, *, plots: bool) -> SimulationResult:
    """``engine = "compiled"``: the Modelica closed loop ``WMR.Examples.KinematicClosedLoop``
    (plant and regulator in one FMU, RK4 at 1 ms inside), one ``doStep`` per communication
    step. The controller runs in continuous time inside the FMU (no zero-order hold), so the
    result matches ``mode = "continuous"`` of the Python master, not ``"sampled"``.
    """
    from orchestrate.cosim.master import SimulationError
    from orchestrate.studies.toolchain import closed_loop_fmu_path, run_closed_loop_fmu, scenario_gains

    if Path(sc.plant).name not in ("Kinematic_ME3.fmu", "Kinematic_ME2.fmu", "Kinematic_CS3.fmu", "Kinematic_CS2.fmu"):
        raise ScenarioError("engine 'compiled' runs the Modelica closed loop of the kinematic plant only; "
                            f"plant {sc.plant!r} has no compiled closed loop")
    out = Path(sc.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "scenario.toml").write_text(sc.to_toml())
    gains = scenario_gains(sc)
    res = run_closed_loop_fmu(sc, variant="CS3")
    res.meta |= {"engine": "compiled", "mode": "continuous (inside the FMU)", "controller": "WMR.Control.DixonRegulator",
                 "gains": {k: float(getattr(gains, k)) for k in gains.__dataclass_fields__},
                 "plant": str(closed_loop_fmu_path("CS3"))}
    bad = ~np.all(np.isfinite(res.data), axis=1)
    if bad.any():
        first = int(np.argmax(bad))
        res = SimulationResult(res.names, res.data[:first], res.meta, f"failed: non-finite values at t = {res.data[first, 0]:.6g} s")
        res.save(out, plots=plots)
        raise SimulationError(res.status[len("failed: "):], res)
    res.save(out, plots=plots)
    return res
