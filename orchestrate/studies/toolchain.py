"""Toolchain cross-check: the Python co-simulation against the Modelica closed loop.

    report = compare_toolchain(default_scenario(), "results/toolchain")
    report.passed, report.comparison.signals[0].max_abs_deviation

    wmr-cosim compare --toolchain [SCENARIO.toml] [--out DIR] [--tol REL] [--abs-tol A]
                      [--variant ME3|ME2|CS3|CS2] [--no-plots]
    python -m orchestrate.studies.toolchain [SCENARIO.toml] ...      (the same, without the CLI)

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
   its Co-Simulation FMUs stepped with ``doStep`` (internal RK4, 1 ms).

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
signals by ~1e-4 of their range (``tests/test_toolchain_compare.py`` checks that it
fails). ``abs_tol`` only matters for a reference that stays constant (a run started at the
setpoint); it is far above rounding (1e-16) and far below any physical deviation.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from orchestrate.errors import first_line, parse_args, report_error
from orchestrate.results.compare import ComparisonReport, CompareError, compare_signals, write_report
from orchestrate.results.result import SimulationResult
from orchestrate.scenario.scenario import PROJECT_FMU_DIR, Scenario, ScenarioError, default_scenario, load_scenario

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
    "cli_compare_toolchain",
]

#: Signals compared: every signal the Python co-simulation of the kinematic plant records.
SIGNALS: tuple[str, ...] = ("x", "y", "theta", "v", "omega", "w", "z1", "z2", "zd1", "zd2", "delta_d", "V")

#: Short name (``fmus/<short>_<variant>.fmu``, ``DEFAULT_MODELS``) of the Modelica closed loop.
CLOSED_LOOP_MODEL = "KinematicClosedLoop"

#: Tube half-width as a fraction of the reference signal's range (see the module docstring).
DEFAULT_REL_TOL = 1e-6
#: Smallest tube half-width (signal units).
DEFAULT_ABS_TOL = 1e-9

#: Integration tolerances of both continuous-time runs (DOP853).
RTOL = 1e-10
ATOL = 1e-12

_VARIANTS = ("ME3", "ME2", "CS3", "CS2")
_POSE = ("x0", "y0", "theta0")
_SETPOINT = ("x_d", "y_d", "theta_d")


class ToolchainError(ValueError):
    """The scenario cannot be run by both toolchains (wrong plant or controller, bad option): one-line cause."""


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

def _as_scenario(scenario: Scenario | str | Path | None) -> Scenario:
    if scenario is None:
        return default_scenario()
    if isinstance(scenario, Scenario):
        scenario.validate()
        return scenario
    return load_scenario(scenario)


def scenario_gains(sc: Scenario):
    """The :class:`~.controllers.gains.DixonGains` of the scenario's ``[controller]`` table."""
    from orchestrate.controllers.dixon.gains import DixonGains

    from orchestrate.scenario.run import controller_params

    params = controller_params(sc)
    params.pop("compiled", None)       # the C kernel of the same law: same gains
    kind = params.pop("type", "dixon")
    if kind != "dixon":
        raise ToolchainError(f"the Modelica closed loop implements the 'dixon' controller only, "
                             f"the scenario asks for {kind!r}")
    try:
        return DixonGains(**params)
    except TypeError as exc:  # unknown gain name
        raise ToolchainError(f"controller 'dixon': {exc}") from None


def closed_loop_start_values(sc: Scenario) -> dict[str, float]:
    """FMU start values of ``KinematicClosedLoop`` for the scenario: pose, setpoint, gains."""
    from dataclasses import asdict

    values = dict(zip(_POSE, map(float, sc.initial)))
    values |= dict(zip(_SETPOINT, map(float, sc.setpoint)))
    values |= {k: float(v) for k, v in asdict(scenario_gains(sc)).items()}
    return values


def closed_loop_fmu_path(variant: str = "ME3", fmu_dir: str | Path | None = None) -> Path:
    """``<fmu_dir>/KinematicClosedLoop_<variant>.fmu``; in the project's ``fmus/`` a missing one is built."""
    from orchestrate.scenario.run import ensure_project_fmu

    if variant not in _VARIANTS:
        raise ToolchainError(f"variant must be one of {', '.join(_VARIANTS)}, got {variant!r}")
    path = Path(fmu_dir if fmu_dir is not None else PROJECT_FMU_DIR) / f"{CLOSED_LOOP_MODEL}_{variant}.fmu"
    path = ensure_project_fmu(path)
    if not path.is_file():
        raise ToolchainError(f"closed-loop FMU not found: {path} (run `wmr-cosim build`)")
    return path


def _grid(sc: Scenario) -> tuple[int, float]:
    n = int(round(sc.stop_time / sc.step))
    if abs(n * sc.step - sc.stop_time) > 1e-9 * sc.stop_time:
        raise ToolchainError(f"stop time {sc.stop_time} is not a whole number of steps {sc.step}")
    return n, float(sc.step)


def run_python_cosim(sc: Scenario, *, out_dir: str | Path | None = None, rtol: float = RTOL,
                     atol: float = ATOL) -> SimulationResult:
    """The reference: the scenario in ``continuous`` mode on its kinematic ME plant FMU (DOP853)."""
    from orchestrate.controllers.dixon.regulator import DixonRegulator
    from orchestrate.cosim.master import simulate
    from orchestrate.plant.adapter import open_plant
    from orchestrate.scenario.run import ensure_project_fmu

    gains = scenario_gains(sc)
    path = ensure_project_fmu(sc.plant_path())
    if not path.is_file():
        raise ToolchainError(f"plant FMU not found: {path}")
    plant = open_plant(path, sc.interface, interface_type="auto")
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
    _grid(sc)
    meta = {"initial": list(sc.initial), "toolchain": "python co-simulation (reference)"}
    return simulate(plant, DixonRegulator(gains, sc.setpoint), stop_time=sc.stop_time, step=sc.step,
                    mode="continuous", initial_pose=sc.initial, start_values=sc.start_values,
                    rtol=rtol, atol=atol, out_dir=out_dir, plots=False, meta=meta)


def _closed_loop_interface():
    from orchestrate.plant.interface import PlantInterface, RoleMap

    return PlantInterface("closed_loop", (), tuple(RoleMap(n, n) for n in SIGNALS), "orchestrate.studies.toolchain")


def run_closed_loop_fmu(sc: Scenario, *, variant: str = "ME3", fmu: str | Path | None = None,
                        start_values: Mapping[str, float] | None = None, rtol: float = RTOL,
                        atol: float = ATOL) -> SimulationResult:
    """Simulate ``KinematicClosedLoop`` for the scenario; columns ``time`` + :data:`SIGNALS`.

    ``variant="ME3"`` or ``"ME2"``: scipy DOP853 on :meth:`Plant.derivatives` (``rtol``, ``atol``),
    read off its dense output at ``t_i = i * step``. ``"CS3"``/``"CS2"``: ``doStep`` of
    ``step`` seconds (the FMU's internal RK4 takes 1 ms steps), from the C loop of
    :func:`~orchestrate.cosim.native_loop.run_fixed_inputs` when it can be built. ``start_values`` override
    the ones :func:`closed_loop_start_values` derives from the scenario.
    """
    from scipy.integrate import solve_ivp

    from orchestrate.cosim.master import NonFiniteError
    from orchestrate.cosim.native_loop import native_support, run_fixed_inputs
    from orchestrate.plant.adapter import Plant

    n, h = _grid(sc)
    path = Path(fmu) if fmu is not None else closed_loop_fmu_path(variant)
    kind = variant[:2]
    plant = Plant(path, _closed_loop_interface(), interface_type=kind)
    sv = closed_loop_start_values(sc) | dict(start_values or {})
    grid = np.arange(n + 1) * h
    data = np.full((n + 1, 1 + len(SIGNALS)), np.nan)
    data[:, 0] = grid
    status = "completed"
    no_u = np.zeros(0)
    try:
        plant.initialize(sv)
        if kind == "ME":
            x0 = plant.states()
            sol = solve_ivp(lambda t, x: plant.derivatives(t, x, no_u), (0.0, grid[-1]), x0,
                            method="DOP853", t_eval=grid, rtol=rtol, atol=atol)
            rows = sol.y.shape[1]
            for i in range(rows):
                plant.outputs_at(grid[i], sol.y[:, i], no_u, out=data[i, 1:])
            if not sol.success:
                status = f"failed: {sol.message}"
        elif native_support(plant, None) is None:   # the same doStep/GetFloat64 loop in C, bit-identical
            try:
                run_fixed_inputs(plant, data, h, n)
            except NonFiniteError:
                pass   # it stops at the first non-finite row, like the rows the caller checks for
        else:
            plant.outputs(out=data[0, 1:])
            for i in range(n):
                plant.do_step(grid[i], h, no_u)
                plant.outputs(out=data[i + 1, 1:])
    finally:
        plant.close()
    meta = {"plant": str(path), "toolchain": f"Modelica closed loop {variant}", "start_values": sv,
            "setpoint": [float(v) for v in sc.setpoint], "initial": list(sc.initial),
            "delta_min": sv["delta_min"], "step": h, "stop_time": float(sc.stop_time),
            "integrator": f"DOP853 rtol={rtol:g} atol={atol:g}" if kind == "ME" else "doStep (RK4 1 ms)"}
    return SimulationResult(("time",) + SIGNALS, data, meta, status)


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
        if not (isinstance(tol, (int, float)) and math.isfinite(tol) and tol >= 0):
            raise ToolchainError(f"{name} must be a finite number >= 0, got {tol!r}")
    if variant not in _VARIANTS:
        raise ToolchainError(f"variant must be one of {', '.join(_VARIANTS)}, got {variant!r}")
    sc = _as_scenario(scenario)
    if sc.start_values:
        raise ToolchainError(f"scenario start_values ({', '.join(sc.start_values)}) name plant FMU variables "
                             f"that have no counterpart in the closed-loop FMU; remove them")
    out = Path(out_dir) if out_dir is not None else None
    ref = run_python_cosim(sc, out_dir=None if out is None else out / "python")
    res = run_closed_loop_fmu(sc, variant=variant)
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
        files["toolchain"].write_text(json.dumps({
            "passed": report.passed,
            "scenario": {"initial": list(sc.initial), "setpoint": list(sc.setpoint), "stop_time": sc.stop_time,
                         "step": sc.step, "controller": dict(sc.controller), "plant": sc.plant},
            "closed_loop_start_values": res.meta["start_values"],
            "variant": variant, "rel_tol": rel_tol, "abs_tol": abs_tol, "time_tol": 0.0,
            "modelica_status": res.status,
            "max_abs_deviation": {k: _finite(v) for k, v in
                                  ((s.name, s.max_abs_deviation) for s in report.signals)},
        }, indent=2) + "\n")
    return ToolchainReport(report, ref, res, files)


def _finite(v: float) -> float | None:
    return float(v) if v is not None and math.isfinite(v) else None


# -- command line --------------------------------------------------------------------------

class _OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line on stderr (exit code 2)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message}\n")


def cli_compare_toolchain(argv: Sequence[str] | None = None) -> int:
    """``wmr-cosim compare --toolchain [SCENARIO] ...``: 0 every signal inside the tube, 1 not, 2 bad input."""
    from orchestrate.controllers.dixon.gains import GainError
    from orchestrate.plant.interface import InterfaceError
    from orchestrate.cosim.master import SimulationError
    from orchestrate.plant.adapter import PlantError

    p = _OneLineParser(
        prog="wmr-cosim compare --toolchain",
        description="Run a scenario in the Python co-simulation and as the Modelica closed-loop FMU "
                    "(WMR.Examples.KinematicClosedLoop) and check every signal inside a tube.")
    p.add_argument("--toolchain", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("scenario", nargs="?", type=Path, help="scenario TOML (default: the shipped default scenario)")
    p.add_argument("--out", type=Path, default=Path("results/toolchain"), help="report folder (default results/toolchain)")
    p.add_argument("--tol", type=float, default=DEFAULT_REL_TOL,
                   help=f"rel_tol: tube half-width / range of the reference signal (default {DEFAULT_REL_TOL:g})")
    p.add_argument("--abs-tol", type=float, default=DEFAULT_ABS_TOL, dest="abs_tol",
                   help=f"smallest tube half-width (default {DEFAULT_ABS_TOL:g})")
    p.add_argument("--variant", choices=_VARIANTS, default="ME3", help="closed-loop FMU to simulate (default ME3)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG overlays")
    args = parse_args(p, argv)
    if isinstance(args, int):
        return args
    try:
        report = compare_toolchain(args.scenario, args.out, rel_tol=args.tol, abs_tol=args.abs_tol,
                                   variant=args.variant, plots=not args.no_plots)
    except SimulationError as exc:  # the Python run itself failed: the check cannot pass
        print(f"wmr-cosim: toolchain comparison failed: {first_line(exc)}", file=sys.stderr)
        return 1
    except (ToolchainError, ScenarioError, GainError, PlantError, InterfaceError, CompareError, OSError) as exc:
        return report_error(exc)
    for s in report.comparison.signals:
        print(f"{'PASS' if s.passed else 'FAIL'}  {s.name:<8} max|dev| = {s.max_abs_deviation:.3g} "
              f"(tube ±{s.tube_width:.3g}){'' if s.passed else ': ' + s.reason}")
    print(report.summary_line())
    print(f"report: {report.files['markdown']}")
    return 0 if report.passed else 1


if __name__ == "__main__":
    sys.exit(cli_compare_toolchain())
