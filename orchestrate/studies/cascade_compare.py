r"""PI cascade vs voltage-level backstepping on one motor-driven scenario: settling, peak voltage, energy.

    rep = compare_cascades({}, "results/cascade-compare")     # the default scenario on MotorDriven_ME3, h = 1 ms
    rep = compare_cascades({"mode": "continuous", "stop_time": 20.0, "k": 2.0}, "out")

``scenario_kwargs`` are :meth:`Scenario.with_overrides` keywords applied to the default scenario
(top-level fields such as ``initial, setpoint, stop_time, step, mode, plant, start_values``; any
other key is a controller parameter shared by both laws, e.g. ``k, alpha0, alpha1, delta_min,
phase0, ka, bandwidth, v_max``), after the defaults ``plant = "MotorDriven_ME3.fmu"``,
``step = 1e-3`` (the PI's sample time must resolve the 1076 rad/s armature pole). In sampled mode
each law gets ``sample_time = step`` (the PI's ZOH design, the voltage law's sampled form).
``laws`` maps a label to ``(controller type, extra parameters)``.

Per law (one row of ``comparison.csv`` / ``comparison.md``; each run's ``result.csv`` and
``summary.json`` in a sub-folder named by the label):

* ``settling_time_s``: :func:`~orchestrate.results.result.settling_time`, 1 cm and 1 deg, to the end of the run;
* ``peak_abs_V_V``: ``max |V_R|, |V_L|`` over the run; ``saturated_s``: time with a voltage at ``v_max``;
* ``peak_abs_i_A``; ``max_current_error_A``: ``max |i_ref - i|`` after the first ``TRACKING_START``
  = 50 ms (the currents start at 0 while ``i_ref(0) != 0``: the first rows only show that step);
* ``energy_net_J = int (V_R i_R + V_L i_L) dt`` (regeneration counted negative),
  ``energy_abs_J = int (|V_R i_R| + |V_L i_L|) dt``, ``energy_drawn_J = int (max(V_R i_R, 0) +
  max(V_L i_L, 0)) dt`` (no credit for regeneration), ``copper_loss_J = int R_a (i_R^2 + i_L^2) dt``.

Integration: in sampled mode ``V`` is held over ``[t_k, t_k + h)`` and the current is taken as
the trapezoid of its two end samples (``P_k = V_k (i_k + i_{k+1})/2``); in continuous mode the
trapezoid rule on the recorded power. Both are second order in ``h`` for smooth currents.
"""

from __future__ import annotations

import csv
import json
import math
import warnings
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from orchestrate.errors import WmrCosimError
from orchestrate.controllers.dynamic.cascade import CascadeWarning, make_backstepping_current
from orchestrate.controllers.dynamic.voltage_backstepping import make_voltage_backstepping
from orchestrate.cosim.master import simulate
from orchestrate.plant.adapter import open_plant
from orchestrate.results.result import settling_time, SimulationResult
from orchestrate.scenario.run import controller_params, ensure_project_fmu
from orchestrate.scenario.scenario import default_scenario, ScenarioError

__all__ = ["CascadeCompareError", "DEFAULT_LAWS", "compare_cascades", "energy_metrics", "cascade_metrics"]


class CascadeCompareError(WmrCosimError, ValueError):
    """A comparison option (law, scenario keyword, plant) is unusable."""


#: label -> (controller type, extra parameters)
DEFAULT_LAWS: dict[str, tuple[str, dict[str, Any]]] = {
    "PI cascade": ("backstepping-current", {}),
    "voltage backstepping": ("backstepping-voltage", {}),
}

#: Start [s] of the window of ``max_current_error_A``.
TRACKING_START = 0.05

COLUMNS: tuple[str, ...] = (
    "law", "controller", "status", "settling_time_s", "final_position_error_m", "final_heading_error_rad",
    "peak_abs_V_V", "saturated_s", "peak_abs_i_A", "max_current_error_A", "energy_net_J", "energy_abs_J",
    "energy_drawn_J", "copper_loss_J", "wall_time_s")


def _factories() -> dict[str, Callable]:

    return {"backstepping-current": make_backstepping_current, "backstepping-voltage": make_voltage_backstepping}


def _held_integral(res: SimulationResult, power: Callable[[np.ndarray, np.ndarray], np.ndarray],
                   sampled: bool) -> float:
    """``int power(V, i) dt`` over both wheels (module docstring)."""
    t = res.time
    total = 0.0
    for side in ("R", "L"):
        V, i = res[f"V_{side}"], res[f"i_{side}"]
        if sampled:
            total += float(np.sum(power(V[:-1], 0.5 * (i[:-1] + i[1:])) * np.diff(t)))
        else:
            p = power(V, i)
            total += float(np.sum(0.5 * (p[:-1] + p[1:]) * np.diff(t)))
    return total


def energy_metrics(res: SimulationResult, R_a: float, sampled: bool) -> dict[str, float]:
    """Net, absolute and drawn electrical energy and the copper loss [J] of a run (module docstring)."""
    loss = 0.0
    t = res.time
    for side in ("R", "L"):
        i2 = res[f"i_{side}"] ** 2
        loss += float(np.sum(0.5 * (i2[:-1] + i2[1:]) * np.diff(t)))
    return {"energy_net_J": _held_integral(res, lambda V, i: V * i, sampled),
            "energy_abs_J": _held_integral(res, lambda V, i: np.abs(V * i), sampled),
            "energy_drawn_J": _held_integral(res, lambda V, i: np.maximum(V * i, 0.0), sampled),
            "copper_loss_J": R_a * loss}


def cascade_metrics(res: SimulationResult, R_a: float, v_max: float, sampled: bool) -> dict[str, Any]:
    """The row of one run: settling (1 cm, 1 deg), final errors, peak voltage and current, energies."""
    e = res.errors()
    V = np.maximum(np.abs(res["V_R"]), np.abs(res["V_L"]))
    h = np.diff(res.time)
    at_limit = V[:-1] >= v_max * (1 - 1e-12)
    late = res.time >= min(TRACKING_START, float(res.time[-1]))
    return {
        "status": res.status,
        "settling_time_s": settling_time(res.time, e["position_err"], e["theta_err"]),
        "final_position_error_m": float(e["position_err"][-1]),
        "final_heading_error_rad": float(abs(e["theta_err"][-1])),
        "peak_abs_V_V": float(V.max()),
        "saturated_s": float(np.sum(h[at_limit])),
        "peak_abs_i_A": float(max(np.abs(res["i_R"]).max(), np.abs(res["i_L"]).max())),
        "max_current_error_A": float(max(np.abs(res["i_R_ref"] - res["i_R"])[late].max(),
                                         np.abs(res["i_L_ref"] - res["i_L"])[late].max())),
        **energy_metrics(res, R_a, sampled),
    }


def compare_cascades(scenario_kwargs: Mapping[str, Any] | None = None, out_dir: str | Path = "results/cascade-compare",
                     *, laws: Mapping[str, tuple[str, Mapping[str, Any]]] | None = None) -> dict[str, Any]:
    """Run each law on the same scenario; write ``comparison.csv``, ``comparison.md`` (+ per-run results).

    Returns ``{"rows": [row per law], "scenario": {...}, "files": [...]}`` (rows keyed by :data:`COLUMNS`).
    """
    import logging
    import time


    factories = _factories()
    laws = dict(DEFAULT_LAWS if laws is None else laws)
    for label, spec in laws.items():
        if not (isinstance(spec, tuple) and len(spec) == 2 and spec[0] in factories):
            raise CascadeCompareError(f"law {label!r} must be (type, params) with type one of {', '.join(factories)}, "
                                      f"got {spec!r}")
    kw = {"plant": "MotorDriven_ME3.fmu", "step": 1e-3} | dict(scenario_kwargs or {})
    try:
        sc = default_scenario().with_overrides(**kw)
    except (ScenarioError, TypeError) as exc:
        raise CascadeCompareError(f"scenario: {exc}") from None
    path = ensure_project_fmu(sc.plant_path())
    if not path.is_file():
        raise CascadeCompareError(f"plant FMU not found: {path}")
    shared = {k: v for k, v in controller_params(sc).items() if k != "type"}
    sampled = sc.mode == "sampled"
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, Any]] = []
    for i, (label, (kind, extra)) in enumerate(laws.items()):
        logging.getLogger(__name__).info("compare-cascades [%d/%d]: %s (%g s)", i + 1, len(laws), label, sc.stop_time)
        params = shared | ({"sample_time": sc.step} if sampled else {}) | dict(extra)
        plant = open_plant(path, sc.interface_path())
        ctrl = factories[kind](params, sc.setpoint, plant, sc.start_values)
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("error", category=_cascade_warning())  # a mismatched sample time is a bug here
            res = simulate(plant, ctrl, stop_time=sc.stop_time, step=sc.step, mode=sc.mode, initial_pose=sc.initial,
                           start_values=sc.start_values, solver=sc.solver,
                           relative_tolerance=sc.relative_tolerance,
                           meta={"initial": list(sc.initial), "law": label, "cascade": ctrl.info})
        wall = time.perf_counter() - t0
        res.save(out / _slug(label), plots=False)
        rows.append({"law": label, "controller": kind}
                    | cascade_metrics(res, ctrl.motor.R_a, ctrl.v_max, sampled) | {"wall_time_s": wall})
    scenario = {"plant": str(path), "initial": list(sc.initial), "setpoint": list(sc.setpoint),
                "stop_time": sc.stop_time, "step": sc.step, "mode": sc.mode, "controller": shared,
                "start_values": dict(sc.start_values)}
    _write_csv(out / "comparison.csv", rows)
    (out / "comparison.md").write_text(_markdown(rows, scenario))
    (out / "comparison.json").write_text(json.dumps({"scenario": scenario, "rows": rows}, indent=2) + "\n")
    return {"rows": rows, "scenario": scenario,
            "files": [str(out / n) for n in ("comparison.csv", "comparison.md", "comparison.json")]}


def _cascade_warning():

    return CascadeWarning


def _slug(label: str) -> str:
    return "".join(c if c.isalnum() else "-" for c in label.lower()).strip("-")


def _write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(COLUMNS)
        for r in rows:
            w.writerow(["" if r.get(c) is None else r.get(c) for c in COLUMNS])


def _fmt(v: Any, spec: str) -> str:
    if v is None:
        return "not settled"
    if isinstance(v, float) and not math.isfinite(v):
        return str(v)
    return f"{v:{spec}}"


def _markdown(rows: list[dict[str, Any]], sc: dict[str, Any]) -> str:
    head = ("| law | settling (1 cm, 1°) [s] | peak abs V [V] | saturated [s] | peak abs i [A] "
            "| max abs(i_ref − i) after 50 ms [A] "
            "| ∫ V·i dt [J] | ∫ abs(V·i) dt [J] | drawn [J] | copper loss [J] | final pos. / heading error |")
    lines = [f"# PI cascade vs voltage-level backstepping ({Path(sc['plant']).name})", "",
             f"Start {sc['initial']} → setpoint {sc['setpoint']}, {sc['stop_time']:g} s, {sc['mode']} "
             f"(h = {sc['step']:g} s); shared controller parameters {sc['controller']}.", "",
             head, "|" + "---|" * 11]
    for r in rows:
        lines.append(
            f"| {r['law']} | {_fmt(r['settling_time_s'], '.3f')} | {r['peak_abs_V_V']:.3f} | {r['saturated_s']:.3g} "
            f"| {r['peak_abs_i_A']:.3f} | {r['max_current_error_A']:.3g} | {r['energy_net_J']:.4g} "
            f"| {r['energy_abs_J']:.4g} | {r['energy_drawn_J']:.4g} | {r['copper_loss_J']:.4g} "
            f"| {r['final_position_error_m']:.2e} m / {r['final_heading_error_rad']:.2e} rad |")
    lines += ["", "Energy: net counts regeneration negative; abs counts it as drawn too; drawn counts only "
              "motoring power (no credit for regeneration). Sampled runs hold V over each step and average the "
              "current over its end samples."]
    return "\n".join(lines) + "\n"
