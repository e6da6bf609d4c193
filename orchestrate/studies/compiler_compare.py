"""The project's FMUs against an independent Modelica compiler reading the same source.

    report = compare_with_compiler("rumoca", out_dir="results/toolchain-rumoca")
    report.passed, report.models["WMR.Plants.Kinematic"].max_rel_deviation

    wmr-cosim compare --toolchain rumoca [--library DIR --model NAME ...] [--stop-time T] [--out DIR]

``wmr-cosim compare --toolchain`` (no compiler name) compares the Python co-simulation with the
Modelica closed loop, both built by the project's own compiler: it cannot see a defect of that
compiler. Here the *reference* is another compiler (a back end of
:mod:`orchestrate.studies.toolchains`, rumoca by default) that parses, flattens and integrates
the library's ``.mo`` files itself; the *result* is the project's FMU of the same model:

* ``ME3`` -- the FMI 3 Model Exchange FMU integrated by scipy's DOP853 at ``rtol = 1e-12``,
  ``atol = 1e-14`` through :meth:`~orchestrate.plant.adapter.Plant.derivatives`, the inputs
  evaluated at every right-hand-side call (so a time-varying input is seen as continuous, like
  the wrapper's equation ``m.u = a + b*sin(w*time)``);
* ``CS3`` -- the FMI 3 Co-Simulation FMU stepped with ``doStep`` (its internal fixed RK4 of
  1 ms). ``doStep`` holds an input over the communication step, so CS is checked on the
  constant-input cases only (a time-varying input would compare the hold, not the compiler).

Every model runs in *cases*: one with constant inputs, one with time-varying inputs (through
the generated wrapper of :func:`~orchestrate.studies.toolchains.base.wrapper_source`), and one
with parameters moved by tens of percent (FMU start values on one side, wrapper modifiers on
the other). Each output the model declares is compared on the grid ``i * step``.

**The tube.** Every signal of the result must stay within ``max(abs_tol, rel_tol * range)``
of the reference at every grid point (``time_tol = 0``: both are sampled at the same instants
and no model has events). ``rel_tol = 1e-6`` for ME: both sides solve the same ODE with
error-controlled integrators at ``rtol = 1e-12`` (rumoca's explicit Runge-Kutta, DOP853), and
the largest deviation measured over 10 s is ``5e-12`` (Kinematic), ``1.5e-11`` (RigidBody),
``2e-8`` / ``4e-8`` (MotorDriven / MotorDrivenFlat, the stiff armature currents), ``1.2e-10``
(DixonRegulator) and ``1.1e-10`` (KinematicClosedLoop) of a signal's range. The tube is 25
times wider than the worst of these, and a parameter off by ``1e-4`` (or a sign, a missing
term) moves a signal by ``~1e-5`` to ``1e-4`` of its range and fails
(``tests/studies/test_compiler_compare.py`` moves one and checks that it does).
``cs_rel_tol = 1e-4`` for CS: the CS FMU wraps the ME FMU's equations (checked at 1e-6 above)
in a fixed 1 ms RK4, whose global error on the armature currents of the motor-driven plants
(time constant ``L_a / R_a = 0.93 ms``, about one step) is ``9e-6`` of their range (``1.2e-7`` on
their velocities, below ``5e-11`` on every other model); a defect of the wrapper (a wrong step
size, a stale output, inputs applied a step late) moves the signals by ``1e-3`` or more.
``abs_tol = 1e-9`` (signal units) only matters for a signal that stays constant.

``max_rel_deviation`` of a signal is its largest ``|result - reference|`` divided by
``tube half-width / rel_tol`` (its range, or ``|value|`` for a constant signal, floored at
``abs_tol / rel_tol``), over every case and variant; a model's is the largest of its signals'.
"""

from __future__ import annotations

import json
import math
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
from scipy.integrate import solve_ivp

from orchestrate.compiler.pipeline import build_all, DEFAULT_MODELS, library_models
from orchestrate.errors import first_line, WmrCosimError
from orchestrate.plant.adapter import Plant
from orchestrate.plant.interface import PlantInterface, RoleMap
from orchestrate.results.compare import compare_signals, ComparisonReport, write_report
from orchestrate.scenario.project import ensure_project_fmu
from orchestrate.scenario.scenario import PROJECT_FMU_DIR
from orchestrate.studies.toolchains import backend, InputSignal
from orchestrate.textfile import atomic_write_text

__all__ = ["CompilerCompareError", "CheckCase", "ModelVerdict", "CompilerReport", "WMR_CASES", "DEFAULT_STOP_TIME",
           "DEFAULT_STEP", "ME_REL_TOL", "CS_REL_TOL", "ABS_TOL", "RTOL", "ATOL", "REF_RTOL", "REF_ATOL", "PROJECT_LIBRARY",
           "default_cases", "run_fmu", "compare_with_compiler"]

#: The project's Modelica library (the folder that holds the package ``WMR``).
PROJECT_LIBRARY = PROJECT_FMU_DIR.parent / "modelica" / "WMR"
DEFAULT_STOP_TIME = 10.0
DEFAULT_STEP = 0.01
ME_REL_TOL = 1e-6
CS_REL_TOL = 1e-4
ABS_TOL = 1e-9
#: DOP853's tolerances on the ME FMU: at 1e-10 the armature currents of the motor-driven plants
#: (time constant 0.93 ms) are off by 2e-6 of their range against DOP853 at 1e-13, at 1e-12 by 2e-8.
RTOL = 1e-12
ATOL = 1e-14
#: The back end's integrator tolerances (rumoca's "rk-like" solver, see its back end): 1.3e-10 of
#: the range on the closed loop against DOP853 at 1e-13, 3e-9 on the motor-driven plant.
REF_RTOL = 1e-12
REF_ATOL = 1e-14


class CompilerCompareError(WmrCosimError, ValueError):
    """Bad input to the compiler comparison (unknown model, no library, bad tolerance)."""


@dataclass(frozen=True)
class CheckCase:
    """One run of a model: its name, the input signals and parameter values."""

    name: str
    inputs: Mapping[str, InputSignal] = field(default_factory=dict)
    parameters: Mapping[str, float] = field(default_factory=dict)
    #: False: the CS FMU's fixed 1 ms RK4 is too coarse for this case (checked on ME only).
    cs_step_fits: bool = True

    @property
    def on_cs(self) -> bool:
        """Whether the CS FMU is checked: constant inputs (doStep holds them) and a step that fits."""
        return self.cs_step_fits and all(s.constant for s in self.inputs.values())


def _cases(inputs: Mapping[str, tuple[float, float, float]], parameters: Mapping[str, float] | None = None):
    """A constant case at the offsets and a time-varying one ``offset + amplitude*sin(frequency*t)``."""
    out = [CheckCase("constant", {k: InputSignal(o) for k, (o, _, _) in inputs.items()}),
           CheckCase("varying", {k: InputSignal(o, a, w) for k, (o, a, w) in inputs.items()})]
    if parameters:
        out.append(CheckCase("parameters", out[1].inputs, dict(parameters)))
    return out


#: The WMR models and their cases: inputs (offset, amplitude, frequency in rad/s) of the size
#: the controllers command (0.3 m/s, 0.5 N m, 6 V), parameters moved by tens of percent.
WMR_CASES: dict[str, list[CheckCase]] = {
    "WMR.Plants.Kinematic": _cases({"v": (0.3, 0.1, 1.0), "omega": (0.2, 0.3, 0.5)}),
    "WMR.Plants.RigidBody": _cases({"tau_R": (0.5, 0.2, 1.0), "tau_L": (0.3, 0.2, 0.7)},
                                   {"m": 12.0, "I": 0.3, "d": 0.05, "f_v": 0.2}),
    "WMR.Plants.MotorDriven": _cases({"V_R": (6.0, 2.0, 1.0), "V_L": (4.0, 2.0, 0.7)},
                                     {"R_a": 0.9, "N": 30.0, "eta": 0.9, "d": 0.05}),
    "WMR.Plants.MotorDrivenFlat": _cases({"V_R": (6.0, 2.0, 1.0), "V_L": (4.0, 2.0, 0.7)},
                                         {"R_a": 0.9, "N": 30.0, "eta": 0.9, "d": 0.05}),
    "WMR.Control.DixonRegulator": _cases({"x": (-1.0, 0.5, 0.3), "y": (-1.0, 0.4, 0.5), "theta": (0.5, 1.0, 0.7)},
                                         {"k": 1.0, "alpha0": 2.0, "alpha1": 0.05, "x_d": 0.2}),
    "WMR.Examples.KinematicClosedLoop": [
        CheckCase("default"),
        # the oscillator's phase rate grows like k w / delta_d^2: here the CS FMU's 1 ms RK4 is off
        # by 7e-3 of the range (rumoca and DOP853 agree to 4e-9), so this case is checked on ME only
        CheckCase("parameters", {}, {"x0": 2.0, "y0": 1.0, "theta0": 3.0, "k": 1.0, "alpha0": 1.0,
                                     "alpha1": 0.25, "phase0": 0.4}, cs_step_fits=False),
    ],
}


def default_cases(inputs: Sequence[str]) -> list[CheckCase]:
    """Cases for a model of a user's library: every input 1.0, then ``1 + 0.5*sin(1.3*t)``."""
    return _cases({k: (1.0, 0.5, 1.3) for k in inputs})


# -- the project's side ------------------------------------------------------------------------

def _fmu_interface(path: Path) -> tuple[PlantInterface, list[str]]:
    from fmpy import read_model_description

    md = read_model_description(str(path), validate=False)
    ins = tuple(RoleMap(v.name, v.name) for v in md.modelVariables if v.causality == "input")
    outs = [v.name for v in md.modelVariables if v.causality == "output"]
    return PlantInterface("toolchain-check", ins, tuple(RoleMap(n, n) for n in outs), "compiler_compare"), outs


def run_fmu(path: Path, case: CheckCase, stop_time: float, step: float, *, rtol: float = RTOL,
            atol: float = ATOL) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The project's FMU under ``case`` on ``i * step``: ``(time, {output: values})``.

    ME: DOP853 with the inputs evaluated at each right-hand-side call; CS: ``doStep`` with the
    inputs of the step's start held (exact for constant inputs). The inputs' start values are
    their values at ``t = 0``, so the initialization sees the same point as the wrapper.
    """
    iface, outs = _fmu_interface(path)
    kind = "ME" if "_ME" in path.stem else "CS"
    plant = Plant(path, iface, interface_type=kind)
    names = plant.input_roles
    missing = [n for n in case.inputs if n not in names]
    if missing or len(case.inputs) != len(names):
        raise CompilerCompareError(f"{path.name}: case '{case.name}' drives {', '.join(case.inputs) or 'no input'}, "
                                   f"the FMU's inputs are {', '.join(names) or 'none'}")
    signals = [case.inputs[n] for n in names]

    def u(t: float) -> np.ndarray:
        return np.array([s(t) for s in signals], dtype=float)

    n = int(round(stop_time / step))
    grid = np.arange(n + 1) * step
    data = np.full((n + 1, len(outs)), np.nan)
    try:
        plant.initialize(dict(case.parameters) | dict(zip(names, u(0.0))))
        if kind == "ME":
            sol = solve_ivp(lambda t, x: plant.derivatives(t, x, u(t)), (0.0, grid[-1]), plant.states(),
                            method="DOP853", t_eval=grid, rtol=rtol, atol=atol)
            for i in range(sol.y.shape[1]):
                plant.outputs_at(grid[i], sol.y[:, i], u(grid[i]), out=data[i])
        else:
            plant.outputs(out=data[0])
            for i in range(n):
                plant.do_step(grid[i], step, u(grid[i]))
                plant.outputs(out=data[i + 1])
    finally:
        plant.close()
    return grid, {name: data[:, j] for j, name in enumerate(outs)}


# -- the verdicts ---------------------------------------------------------------------------

@dataclass
class ModelVerdict:
    """Every comparison of one model (per case and variant) and its summary per signal."""

    model: str
    comparisons: dict[str, ComparisonReport] = field(default_factory=dict)   # "<case>/<variant>"
    seconds: dict[str, float] = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        return bool(self.comparisons) and all(r.passed for r in self.comparisons.values())

    def signal_table(self) -> dict[str, dict]:
        """``{signal: {max_abs_deviation, max_rel_deviation, worst, passed}}`` over every comparison."""
        table: dict[str, dict] = {}
        for key, rep in self.comparisons.items():
            for s in rep.signals:
                rel = _rel_deviation(s.max_abs_deviation, s.tube_width, rep.rel_tol, rep.abs_tol)
                row = table.setdefault(s.name, {"max_abs_deviation": 0.0, "max_rel_deviation": 0.0,
                                                "worst": key, "passed": True})
                if not (rel <= row["max_rel_deviation"]):
                    row.update(max_rel_deviation=rel, max_abs_deviation=s.max_abs_deviation, worst=key)
                row["passed"] = row["passed"] and s.passed
        return table

    @property
    def max_rel_deviation(self) -> float:
        return max((r["max_rel_deviation"] for r in self.signal_table().values()), default=math.nan)


def _rel_deviation(dev: float, width: float, rel_tol: float, abs_tol: float) -> float:
    """``dev`` over the signal's scale ``width / rel_tol`` (its range, floored at abs_tol / rel_tol)."""
    if not math.isfinite(dev):
        return math.inf
    scale = width / rel_tol if rel_tol > 0 else max(width, abs_tol)
    return dev / scale if scale > 0 else (0.0 if dev == 0 else math.inf)


@dataclass
class CompilerReport:
    """The comparison of every model against the back end."""

    compiler: str
    compiler_version: str
    models: dict[str, ModelVerdict]
    settings: dict
    files: dict[str, Path] = field(default_factory=dict)
    #: the one-line cause when a model could not be compared (the report then holds the models before it)
    error: str | None = None

    @property
    def passed(self) -> bool:
        return self.error is None and bool(self.models) and all(m.passed for m in self.models.values())

    def to_dict(self) -> dict:
        return {
            "compiler": self.compiler,
            "compiler_version": self.compiler_version,
            "models": {name: {"max_rel_deviation": _json_float(v.max_rel_deviation),
                              "signals": {s: {k: (_json_float(x) if isinstance(x, float) else x)
                                              for k, x in row.items()} for s, row in v.signal_table().items()},
                              "passed": v.passed,
                              "cases": {k: {"passed": r.passed, "rel_tol": r.rel_tol, "abs_tol": r.abs_tol,
                                            "seconds": v.seconds.get(k)}
                                        for k, r in v.comparisons.items()}}
                       for name, v in self.models.items()},
            "settings": self.settings,
            **({"error": self.error} if self.error else {}),
            "passed": self.passed,
        }

    def summary_line(self) -> str:
        bad = [m for m, v in self.models.items() if not v.passed]
        if not bad:
            return (f"PASS: {len(self.models)} model(s) agree with {self.compiler} {self.compiler_version} "
                    f"(ME within {self.settings['me_rel_tol']:g}, CS within {self.settings['cs_rel_tol']:g} "
                    f"of each signal's range)")
        return f"FAIL: {len(bad)} of {len(self.models)} model(s) leave the tube: {', '.join(bad)}"


def _json_float(v: float) -> float | None:
    return float(v) if v is not None and math.isfinite(v) else None


# -- the run ----------------------------------------------------------------------------------

def _fmus_of(library: Path, model: str, out_dir: Path | None) -> dict[str, Path]:
    """``{"ME3": path, "CS3": path}`` of the project's build of ``model``."""
    root, shorts = library_models(library, [model])
    short = next(iter(shorts))
    if library.resolve() == PROJECT_LIBRARY.resolve() and DEFAULT_MODELS.get(short) == model:
        return {v: ensure_project_fmu(PROJECT_FMU_DIR / f"{short}_{v}.fmu") for v in ("ME3", "CS3")}
    fmu_dir = (out_dir / "fmus") if out_dir is not None else Path(tempfile.mkdtemp(prefix="wmr-toolchain-"))
    built = build_all(root, fmu_dir, models=shorts)
    return {v: built[short][v] for v in ("ME3", "CS3")}


def _check_tol(name: str, tol: float) -> None:
    if not (isinstance(tol, (int, float)) and math.isfinite(tol) and tol >= 0):
        raise CompilerCompareError(f"{name} must be a finite number >= 0, got {tol!r}")


def compare_with_compiler(compiler: str = "rumoca", *, library: str | Path | None = None,
                          models: Sequence[str] | None = None, stop_time: float = DEFAULT_STOP_TIME,
                          step: float = DEFAULT_STEP, out_dir: str | Path | None = None,
                          me_rel_tol: float = ME_REL_TOL, cs_rel_tol: float = CS_REL_TOL,
                          abs_tol: float = ABS_TOL, cases: Mapping[str, Sequence[CheckCase]] | None = None,
                          plots: bool = True, progress=None) -> CompilerReport:
    """Simulate each model with ``compiler`` and with the project's ME3 and CS3 FMUs; compare.

    Parameters
    ----------
    compiler : a back end of :data:`orchestrate.studies.toolchains.BACKENDS`.
    library : a package folder (with ``package.mo``) or a single ``.mo`` file; default the
        project's ``modelica/WMR``.
    models : full Modelica names; default every model of :data:`WMR_CASES` (project library) --
        required for another library.
    cases : ``{model: cases}`` overriding :data:`WMR_CASES` / :func:`default_cases`.
    out_dir : with it: ``toolchain.json``, ``toolchain.md`` and, per model, case and variant,
        ``<model>/<case>_<variant>/compare.{md,json}`` with the overlay plots.
    """
    for name, tol in (("me_rel_tol", me_rel_tol), ("cs_rel_tol", cs_rel_tol), ("abs_tol", abs_tol)):
        _check_tol(name, tol)
    if not (math.isfinite(stop_time) and math.isfinite(step) and 0 < step <= stop_time):
        raise CompilerCompareError(f"need 0 < step <= stop_time, got step={step!r}, stop_time={stop_time!r}")
    if abs(stop_time / step - round(stop_time / step)) > 1e-9 * stop_time / step:
        raise CompilerCompareError(f"stop_time {stop_time:g} is not a whole number of steps of {step:g}")
    lib = Path(library) if library is not None else PROJECT_LIBRARY
    if models is None:
        if lib.resolve() != PROJECT_LIBRARY.resolve():
            raise CompilerCompareError("name the models of your library to compare: --model NAME (repeatable)")
        models = list(WMR_CASES)
    if not models:
        raise CompilerCompareError("the list of models is empty")
    library_models(lib, list(models))          # bad library or model names: one line before any run
    be = backend(compiler)
    version = be.version()
    say = progress or (lambda _m: None)
    out = Path(out_dir) if out_dir is not None else None
    verdicts: dict[str, ModelVerdict] = {}
    settings = {"library": str(lib), "stop_time": stop_time, "step": step, "me_rel_tol": me_rel_tol,
                "cs_rel_tol": cs_rel_tol, "abs_tol": abs_tol, "time_tol": 0.0, "rtol": RTOL, "atol": ATOL,
                "tube": "max(abs_tol, rel_tol * range(reference signal)) around the compiler's signal, "
                        "no time slack; ME3 on every case, CS3 on the constant-input cases"}

    def compare_model(model: str) -> None:
        """Both runs of every case of ``model`` into ``verdicts[model]`` (and its report folder)."""
        fmus = _fmus_of(lib, model, out)
        iface, outputs = _fmu_interface(fmus["ME3"])
        model_cases = list((cases or {}).get(model) or WMR_CASES.get(model) or default_cases(iface.input_roles))
        verdict = verdicts[model] = ModelVerdict(model)
        for case in model_cases:
            ref = be.simulate(lib, model, outputs, inputs=case.inputs, parameters=case.parameters,
                              stop_time=stop_time, step=step, rtol=REF_RTOL, atol=REF_ATOL)
            for variant, path in fmus.items():
                if variant.startswith("CS") and not case.on_cs:
                    continue
                tol = me_rel_tol if variant.startswith("ME") else cs_rel_tol
                t, values = run_fmu(path, case, stop_time, step)
                key = f"{case.name}/{variant}"
                rep = compare_signals(t, values, ref.time, ref.signals, signals=outputs, rel_tol=tol,
                                      abs_tol=abs_tol, time_tol=0.0,
                                      result_source=f"{path.name} ({'DOP853 rtol=%g' % RTOL if variant.startswith('ME') else 'doStep, RK4 1 ms'})",
                                      reference_source=f"{compiler} {version}, wrapper:\n{ref.wrapper}")
                verdict.comparisons[key] = rep
                verdict.seconds[key] = round(ref.seconds, 4)
                if out is not None:
                    write_report(rep, out / model / key.replace("/", "_"), plots=plots)
            say(f"{model} {case.name}: {'PASS' if all(r.passed for k, r in verdict.comparisons.items() if k.startswith(case.name + '/')) else 'FAIL'}")

    try:
        for model in models:
            compare_model(model)
    except WmrCosimError as exc:   # bad input in one model: keep what the others gave, then report it
        if out is not None and verdicts:
            _write(CompilerReport(compiler, version, verdicts, settings, error=first_line(exc)), out)
        raise
    report = CompilerReport(compiler, version, verdicts, settings)
    if out is not None:
        report.files = _write(report, out)
    return report



def _write(report: CompilerReport, out: Path) -> dict[str, Path]:
    files = {"toolchain": out / "toolchain.json", "markdown": out / "toolchain.md"}
    atomic_write_text(files["toolchain"], json.dumps(report.to_dict(), indent=2) + "\n")
    s = report.settings
    lines = [f"# The project's FMUs against {report.compiler} {report.compiler_version}", "",
             f"Library `{s['library']}`, 0 to {s['stop_time']:g} s on a {s['step']:g} s grid. Reference: "
             f"{report.compiler} simulating a generated wrapper of each model (rtol {s['rtol']:g}). Result: the "
             f"project's ME3 FMU under DOP853 (rtol {s['rtol']:g}, every case) and CS3 FMU (doStep, "
             f"constant-input cases). Tube: {s['me_rel_tol']:g} (ME) / {s['cs_rel_tol']:g} (CS) of each "
             f"signal's range, at least {s['abs_tol']:g}.", "",
             f"**{report.summary_line()}**", "",
             "| model | verdict | max rel. deviation | worst signal | worst case |", "|---|---|---|---|---|"]
    for name, v in report.models.items():
        table = v.signal_table()
        worst = max(table, key=lambda k: table[k]["max_rel_deviation"], default="")
        lines.append(f"| `{name}` | {'PASS' if v.passed else 'FAIL'} | {v.max_rel_deviation:.3g} | {worst} | "
                     f"{table[worst]['worst'] if worst else ''} |")
    lines += ["", "Per case and variant: `<model>/<case>_<variant>/compare.md` (with the overlay plots).", ""]
    for name, v in report.models.items():
        lines += [f"## {name}", "", "| signal | max abs. deviation | max rel. deviation | worst case | verdict |",
                  "|---|---|---|---|---|"]
        for sig, row in v.signal_table().items():
            lines.append(f"| {sig} | {row['max_abs_deviation']:.3g} | {row['max_rel_deviation']:.3g} | "
                         f"{row['worst']} | {'PASS' if row['passed'] else 'FAIL'} |")
        lines.append("")
    atomic_write_text(files["markdown"], "\n".join(lines))
    return files
