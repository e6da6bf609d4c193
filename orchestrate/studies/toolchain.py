"""Toolchain cross-check: the Python co-simulation against the Modelica closed loop.

    report = compare_toolchain(default_scenario(), "results/toolchain")
    report.passed, report.comparison.signals[0].max_abs_deviation

    wmr-cosim compare --toolchain [SCENARIO.toml] [--out DIR] [--tol REL] [--abs-tol A]
                      [--variant ME3|ME2|CS3|CS2] [--no-plots]

The same scenario (initial pose, setpoint, gains, stop time, step) is run twice. The
controller is implemented twice (Python and Modelica) and the loop is closed differently
(by the Python master around the plant FMU, or inside one FMU by the Modelica model); the
plant is ``WMR.Plants.Kinematic`` in both, exported by the same build:

1. **reference** -- the Python co-simulation: :func:`orchestrate.cosim.master.simulate` in
   ``continuous`` mode on the scenario's kinematic Model Exchange plant FMU (the project's
   ``Kinematic_ME3.fmu`` by default) with the Python :class:`~.controllers.dixon.DixonRegulator`;
   the joint state is integrated by DOP853 at ``rtol = 1e-10``, ``atol = 1e-12``.
2. **result** -- ``WMR.Examples.KinematicClosedLoop`` (``WMR.Plants.Kinematic`` +
   ``WMR.Control.DixonRegulator``, written in Modelica) exported by the project's build:
   its Model Exchange FMU integrated by scipy's DOP853 at the same tolerances through
   :meth:`orchestrate.plant.adapter.Plant.derivatives` (the closed loop has no inputs), or one of
   its Co-Simulation FMUs stepped with ``doStep`` (their own error-controlled integrator inside).

Both are recorded on the grid ``t_i = i * step`` and every shared signal
(:data:`SIGNALS`) is checked against the tube of :func:`orchestrate.results.compare.compare_signals`
around the reference.

**The tube.** Vertical half-width ``max(abs_tol, rel_tol * range(reference signal))``,
no horizontal slack (``time_tol = 0``: both runs are sampled at the same instants and there
is no event to shift). Defaults ``rel_tol = 1e-6``, ``abs_tol = 1e-9``. Why: both runs solve
the same continuous-time ODE with DOP853 at ``rtol = 1e-10``; the closed loop is
exponentially stable (``V = V(0) exp(-2 k t)``), so integration errors are not amplified
without bound, and the largest deviation measured is ``1e-9`` of a signal's range on
ordinary scenarios (1-2 m, any heading, default or paper gains, up to 120 s; ME3 and the
RK4 CS variants alike) and ``4e-8`` on a far start (10 m off, commands of ~100 m/s).
The tube ``1e-6`` is thus 25-1000 times wider than the integration noise and still
100 times narrower than the effect of a modelling slip: a gain off by 1e-4 moves the
signals by ~1e-4 of their range (``tests/studies/test_toolchain.py`` checks that it
fails). ``abs_tol`` only matters for a reference that stays constant (a run started at the
setpoint); it is far above rounding (1e-16) and far below any physical deviation.
"""

from __future__ import annotations

import json
import logging
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from orchestrate.checks import is_number
from orchestrate.controllers.dixon.regulator import DixonRegulator
from orchestrate.cosim.master import simulate, SimulationError
from orchestrate.plant.adapter import open_plant
from orchestrate.results.compare import compare_signals, ComparisonReport, write_report
from orchestrate.results.result import SimulationResult
from orchestrate.results.summary import jsonable
from orchestrate.scenario.closed_loop import (ATOL, closed_loop_fmu_path, CLOSED_LOOP_MODEL,
                                              closed_loop_start_values, RTOL, run_closed_loop_fmu, scenario_gains,
                                              SIGNALS, step_grid, ToolchainError, VARIANTS)
from orchestrate.scenario.run import ensure_project_fmu
from orchestrate.scenario.scenario import as_scenario, Scenario
from orchestrate.textfile import atomic_write_text

logger = logging.getLogger(__name__)

__all__ = [
    "ToolchainError",
    "ToolchainReport",
    "SIGNALS",
    "CLOSED_LOOP_MODEL",
    "DEFAULT_REL_TOL",
    "DEFAULT_ABS_TOL",
    "RTOL",
    "ATOL",
    "closed_loop_fmu_path",
    "closed_loop_start_values",
    "scenario_gains",
    "run_python_cosim",
    "run_closed_loop_fmu",
    "compare_toolchain",
]

#: Tube half-width as a fraction of the reference signal's range (see the module docstring).
DEFAULT_REL_TOL = 1e-6
#: Smallest tube half-width (signal units).
DEFAULT_ABS_TOL = 1e-9


@dataclass
class ToolchainReport:
    """The comparison of both runs plus the runs themselves and the files written."""

    comparison: ComparisonReport
    python: SimulationResult
    modelica: SimulationResult
    files: dict[str, Path] = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        return self.comparison.passed

    def max_deviations(self) -> dict[str, float]:
        """``{signal: max |modelica - python|}`` over the grid."""
        return {s.name: s.max_abs_deviation for s in self.comparison.signals}

    def summary_line(self) -> str:
        return self.comparison.summary_line()


# -- scenario -> both runs -----------------------------------------------------------------

def run_python_cosim(sc: Scenario, *, out_dir: str | Path | None = None, rtol: float = RTOL,
                     atol: float = ATOL) -> SimulationResult:
    """The reference: the scenario in ``continuous`` mode on its kinematic ME plant FMU (DOP853)."""

    gains = scenario_gains(sc)
    path = ensure_project_fmu(sc.plant_path())
    if not path.is_file():
        raise ToolchainError(f"plant FMU not found: {path}")
    plant = open_plant(path, sc.interface_path(), interface_type="auto")
    # the guessed interface looks at names only (a dynamic plant has outputs named v, omega),
    # so the command roles must also be FMU inputs
    inputs_ok = all(plant.variable(m.name).causality == "input" for m in plant.interface.inputs)
    if plant.interface.kind != "kinematic" or plant.kind != "ME" or not inputs_ok:
        what = (f"a {plant.interface.kind} {plant.kind} FMU" if inputs_ok else
                f"an FMU whose {', '.join(plant.input_roles)} are not inputs")
        plant.close()
        raise ToolchainError(f"the toolchain comparison needs a kinematic Model Exchange plant FMU "
                             f"(continuous mode, like WMR.Plants.Kinematic in the closed loop); "
                             f"{path.name} is {what}")
    step_grid(sc)
    meta = {"initial": list(sc.initial), "toolchain": "python co-simulation (reference)"}
    # said once the input is checked: a refused plant is one line of error, not a stage line and an error
    logger.info("compare --toolchain [1/3]: the Python co-simulation (%g s)", sc.stop_time)
    try:
        res = simulate(plant, DixonRegulator(gains, sc.setpoint), stop_time=sc.stop_time, step=sc.step,
                       mode="continuous", initial_pose=sc.initial, start_values=sc.start_values,
                       rtol=rtol, atol=atol, meta=meta)
    except SimulationError as exc:
        if out_dir is not None:
            exc.result.save(out_dir, plots=False)
        raise
    if out_dir is not None:
        res.save(out_dir, plots=False)
    return res


# -- the comparison --------------------------------------------------------------------------

def _python_names(res: SimulationResult) -> dict[str, str]:
    """``{signal: column of the Python result}``: a controller signal named like a plant
    output is recorded as ``<name>_cmd`` (see ``master``)."""
    names = {}
    for s in SIGNALS:
        col = f"{s}_cmd" if s in ("v", "omega") and f"{s}_cmd" in res else s
        if col not in res:
            raise ToolchainError(f"the Python co-simulation recorded no signal '{s}'")
        names[s] = col
    return names


def compare_toolchain(scenario: Scenario | str | Path | None, out_dir: str | Path | None, *,
                      rel_tol: float = DEFAULT_REL_TOL, abs_tol: float = DEFAULT_ABS_TOL,
                      variant: str = "ME3", plots: bool = True) -> ToolchainReport:
    """Run the scenario in the Python co-simulation and as the Modelica closed-loop FMU, compare.

    The Python run is the reference; each signal of :data:`SIGNALS` of the Modelica run must
    stay inside the tube ``max(abs_tol, rel_tol * range)`` around it at every grid point
    (``time_tol = 0``). With ``out_dir``: ``python/result.csv``, ``modelica/result.csv``,
    ``compare.md``, ``compare.json``, ``compare_<signal>.png`` (overlay, tube, deviation) and
    ``toolchain.json`` (scenario, tolerances, verdict, max deviations).
    """
    for name, tol in (("rel_tol", rel_tol), ("abs_tol", abs_tol)):
        if not (is_number(tol) and math.isfinite(tol) and tol >= 0):
            raise ToolchainError(f"{name} must be a finite number >= 0, got {tol!r}")
    if variant not in VARIANTS:
        raise ToolchainError(f"variant must be one of {', '.join(VARIANTS)}, got {variant!r}")
    sc = as_scenario(scenario)
    if sc.start_values:
        raise ToolchainError(f"scenario start_values ({', '.join(sc.start_values)}) name plant FMU variables "
                             f"that have no counterpart in the closed-loop FMU; remove them")
    out = Path(out_dir) if out_dir is not None else None
    ref = run_python_cosim(sc, out_dir=None if out is None else out / "python")
    logger.info("compare --toolchain [2/3]: the Modelica closed-loop FMU (%s)", variant)
    res = run_closed_loop_fmu(sc, variant=variant)
    logger.info("compare --toolchain [3/3]: the comparison%s", " and its report" if out is not None else "")
    if out is not None:
        res.save(out / "modelica", plots=False)
    cols = _python_names(ref)
    ok = np.all(np.isfinite(res.data), axis=1)
    last = len(res) if ok.all() else int(np.argmin(ok))  # rows before the first non-finite one
    if last == 0:
        raise ToolchainError(f"the closed-loop FMU produced no finite row ({res.status})")
    report = compare_signals(
        res.time[:last], {s: res[s][:last] for s in SIGNALS}, ref.time, {cols[s]: ref[cols[s]] for s in SIGNALS},
        signals={s: cols[s] for s in SIGNALS}, rel_tol=rel_tol, abs_tol=abs_tol, time_tol=0.0,
        result_source=f"{CLOSED_LOOP_MODEL}_{variant}.fmu (Modelica closed loop, {res.meta['integrator']})",
        reference_source=f"Python co-simulation, continuous mode, {Path(ref.meta['plant']).name}, "
                         f"DOP853 rtol={RTOL:g} atol={ATOL:g}")
    files: dict[str, Path] = {}
    if out is not None:
        files = write_report(report, out, plots=plots)
        files["toolchain"] = out / "toolchain.json"
        atomic_write_text(files["toolchain"], json.dumps({
            "passed": report.passed,
            "scenario": {"initial": list(sc.initial), "setpoint": list(sc.setpoint), "stop_time": sc.stop_time,
                         "step": sc.step, "controller": dict(sc.controller), "plant": sc.plant},
            "closed_loop_start_values": res.meta["start_values"],
            "variant": variant, "rel_tol": rel_tol, "abs_tol": abs_tol, "time_tol": 0.0,
            "modelica_status": res.status,
            "max_abs_deviation": {k: jsonable(v) for k, v in
                                  ((s.name, s.max_abs_deviation) for s in report.signals)},
        }, indent=2) + "\n")
    return ToolchainReport(report, ref, res, files)


# -- command line --------------------------------------------------------------------------
