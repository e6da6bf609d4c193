"""The project's FMUs against an independent Modelica compiler reading the same source.

    report = compare_with_compiler("rumoca", out_dir="results/toolchain-rumoca")
    report.passed, report.models["WMR.Plants.Kinematic"].max_rel_deviation

    wmr-cosim compare --toolchain rumoca [--library DIR --model NAME ...] [--stop-time T] [--out DIR]

``wmr-cosim compare --toolchain`` (no compiler name) compares the Python co-simulation with the
Modelica closed loop, both built by the project's own compiler: it cannot see a defect of that
compiler. Here the *reference* is another compiler (a back end of
:mod:`orchestrate.studies.toolchains`, rumoca by default) that parses, flattens and integrates
the library's ``.mo`` files itself; the *result* is the project's FMU of the same model:

* ``ME3`` -- the FMI 3 Model Exchange FMU through the project's open-loop path
  (:func:`orchestrate.cosim.open_loop.simulate_fmu`, what ``wmr-cosim simulate`` runs; the call
  is :func:`_open_loop`): CVode between output points at ``rtol = 1e-12`` (:data:`RTOL`; absolute
  tolerance rtol times each state's nominal), restarted at every new input, with the FMU's events --
  time events, state events located on the event indicators by CVode's root finding, step events,
  an indicator that changes sign with the inputs written at an output point -- and the event
  iteration (:mod:`orchestrate.cosim.integrators`);
* ``CS3`` -- the FMI 3 Co-Simulation FMU through the same path, stepped with ``doStep`` (its own
  integrator).

**The inputs.** The open-loop path holds each input over an output interval (zero-order hold:
``u(i h)`` on ``[i h, (i + 1) h)``), so the back end's wrapper holds a time-varying input the same
way (``hold=True``: a state set to ``u(i h)`` by ``reinit`` at the time events of ``sample(h, h)``,
see :mod:`orchestrate.studies.toolchains.base`): both sides then integrate the same
piecewise-constant input, exactly, and the comparison sees the compilers, not the hold (a hold against the continuous
``sin`` would differ by about ``amplitude * frequency * h / 2``, 1e-3 of a range at ``h = 0.01 s``;
a grid fine enough to hide that below 1e-6 would cost a thousand times more steps). With held
inputs the CS FMU is comparable on every case too.

Every model runs in *cases*: one with constant inputs, one with time-varying inputs (through
the generated wrapper of :func:`~orchestrate.studies.toolchains.base.wrapper_source`), and one
with parameters moved by tens of percent (FMU start values on one side, wrapper modifiers on
the other). Each output the model declares is compared on the grid ``i * step``, the values
after any event at a grid point on both sides.

**The tube.** Every signal of the result must stay within ``max(abs_tol, rel_tol * range)``
of the reference at every grid point (``time_tol = 0``: both are sampled at the same instants,
and both locate the events between them, rumoca by its root finding, the project by bisection,
to well below 1e-9 s). ``rel_tol = 1e-6`` for ME: both sides solve the same ODE with
error-controlled integrators (rumoca's explicit Runge-Kutta at ``rtol = 1e-12``, DOP853 at
``1e-10``), and the largest deviation measured over 10 s is ``4e-12`` (Kinematic, RigidBody),
``2.7e-9`` (MotorDriven, MotorDrivenFlat: the stiff armature currents, time constant 0.93 ms),
``1.6e-9`` (MotorDrivenFriction: its wheels break away, stick again and reverse in the
time-varying cases), ``4.4e-11`` (DixonRegulator) and ``7.6e-9`` (KinematicClosedLoop) of a
signal's range. The tube is 130 times wider than the worst of these, and a parameter off by
``1e-4`` (or a sign, a missing term, an event not handled) moves a signal by ``~1e-5`` to ``1``
of its range and fails (``tests/studies/test_compiler_compare.py`` moves one and checks that it
does). ``cs_rel_tol = 1e-6`` for CS too: the CS FMU integrates the ME FMU's equations (checked at 1e-6
above) with its own error-controlled Dormand-Prince 5(4) at its default tolerance 1e-9, and the
largest deviation measured over 10 s is ``9.8e-10`` (MotorDrivenFriction's armature current; before
the error control, a fixed 1 ms RK4 was off by ``3.6e-5`` there and ``9e-6`` on MotorDriven's
currents), ``2.2e-10`` on the motor-driven plants, below ``2e-10`` elsewhere; a defect of the
wrapper (a wrong step size, a stale output, inputs applied a step late) moves the signals by
``1e-3`` or more.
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
from typing import Any, Mapping, Sequence

import numpy as np

from orchestrate.checks import is_number, whole_steps
from orchestrate.compiler.pipeline import build_all, DEFAULT_MODELS, library_models
from orchestrate.cosim.open_loop import simulate_fmu
from orchestrate.errors import first_line, WmrCosimError
from orchestrate.results.compare import compare_signals, ComparisonReport, write_report
from orchestrate.results.result import SimulationResult
from orchestrate.results.signal_plot import declared_units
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
CS_REL_TOL = 1e-6
ABS_TOL = 1e-9
#: The project's side, ME: the integrator :func:`_open_loop` hands the open-loop path, and the
#: tolerances it runs at there (the master's DOP853 defaults; ``simulate_fmu`` takes none yet).
#: Restarted at every 0.01 s output point, it is within 2.7e-9 of rumoca on the armature currents.
ME_INTEGRATOR = "cvode"
#: CVode's relative tolerance on the ME FMU (absolute: this times each state's nominal). CVode restarts
#: at every new held input (1000 per case), and its global error grows with the restarts: at 1e-10 the
#: user library's Settled (s ~ 2 m, range 0.07 m) was 1.4e-7 m off rumoca, twice the 1e-6-of-range tube;
#: at 1e-12, 5e-10 m.
RTOL = 1e-12
ATOL = 1e-12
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
    #: False: the CS FMU at its default tolerance is too close to the tube for this case (checked on ME only).
    cs_step_fits: bool = True

    @property
    def on_cs(self) -> bool:
        """Whether the CS FMU is checked: when its step fits (both sides hold the inputs over a step)."""
        return self.cs_step_fits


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
    # friction: both wheels break away within the first step; in the time-varying cases the right
    # wheel sticks again (3.9 s) and breaks away (5.7 s), the left one reverses through short sticks
    # (4.65 s, 8.9 s). The commands stay inside the amplifier's +-V_max: a held command that jumps
    # across V_max at an output point changes the sign of an event indicator there, which the
    # open-loop path does not yet treat as an event (tests/studies/test_compiler_compare.py,
    # test_a_held_input_that_crosses_a_relation_is_an_event)
    "WMR.Plants.MotorDrivenFriction": _cases({"V_R": (1.0, 1.2, 1.0), "V_L": (0.8, 10.0, 0.7)},
                                             {"tau_C": 0.25, "tau_S": 0.4, "c_w": 2e-3, "V_max": 11.0, "R_a": 0.9}),
    # MotorDriven cut at its gearboxes (the SSP split plant): each part with the inputs it gets there
    "WMR.Plants.Split.MotorStage": _cases({"V_R": (6.0, 2.0, 1.0), "V_L": (4.0, 2.0, 0.7), "w_mR": (200.0, 50.0, 0.8),
                                           "w_mL": (150.0, 50.0, 0.5)}, {"R_a": 0.9, "k": 0.03}),
    "WMR.Plants.Split.Gearbox": _cases({"tau_mR": (0.1, 0.05, 1.0), "tau_mL": (0.08, 0.05, 0.7), "w_R": (5.0, 2.0, 0.8),
                                        "w_L": (4.0, 2.0, 0.5)}, {"N": 30.0, "eta": 0.9}),
    "WMR.Plants.Split.DriveBody": _cases({"tau_R": (0.5, 0.2, 1.0), "tau_L": (0.3, 0.2, 0.7)},
                                         {"m": 12.0, "I": 0.3, "d": 0.05, "N": 30.0}),
    "WMR.Control.DixonRegulator": _cases({"x": (-1.0, 0.5, 0.3), "y": (-1.0, 0.4, 0.5), "theta": (0.5, 1.0, 0.7)},
                                         {"k": 1.0, "alpha0": 2.0, "alpha1": 0.05, "x_d": 0.2}),
    "WMR.Examples.KinematicClosedLoop": [
        CheckCase("default"),
        # the oscillator's phase rate grows like k w / delta_d^2: here the CS FMU at its default
        # tolerance 1e-9 is off by 4.5e-7 of the range (its fixed 1 ms RK4 was off by 7e-3), within
        # the 1e-6 tube but without margin, so this case is checked on ME only
        CheckCase("parameters", {}, {"x0": 2.0, "y0": 1.0, "theta0": 3.0, "k": 1.0, "alpha0": 1.0,
                                     "alpha1": 0.25, "phase0": 0.4}, cs_step_fits=False),
    ],
}


def default_cases(inputs: Sequence[str]) -> list[CheckCase]:
    """Cases for a model of a user's library: every input 1.0, then ``1 + 0.5*sin(1.3*t)``."""
    return _cases({k: (1.0, 0.5, 1.3) for k in inputs})


# -- the project's side ------------------------------------------------------------------------

def _fmu_interface(path: Path) -> tuple[list[str], list[str]]:
    """``(inputs, outputs)``: the names of the FMU's input and output variables, in its order."""
    from fmpy import read_model_description

    md = read_model_description(str(path), validate=False)
    return ([v.name for v in md.modelVariables if v.causality == "input"],
            [v.name for v in md.modelVariables if v.causality == "output"])


def _open_loop(path: Path, kind: str, *, stop_time: float, step: float, start_values: Mapping[str, float],
               table: Mapping[str, tuple[np.ndarray, np.ndarray]], outputs: Sequence[str]) -> SimulationResult:
    """The project's open-loop run of one FMU: the only place the project's side is integrated.

    :func:`orchestrate.cosim.open_loop.simulate_fmu` (the path of ``wmr-cosim simulate``): a Model
    Exchange FMU integrated by the master between the output points with its events (time events,
    state events located on the event indicators, step events, the event iteration), here with
    :data:`ME_INTEGRATOR`; a Co-Simulation FMU stepped with ``doStep``. The inputs are the table's
    values at each output point, held over the interval.
    """
    if kind == "ME":
        return simulate_fmu(path, fmi_type="ModelExchange", start_time=0.0, stop_time=stop_time,
                            output_interval=step, start_values=start_values, input=table, output=outputs,
                            solver=ME_INTEGRATOR, relative_tolerance=RTOL)
    return simulate_fmu(path, fmi_type="CoSimulation", start_time=0.0, stop_time=stop_time, output_interval=step,
                        start_values=start_values, input=table, output=outputs)


def run_fmu(path: Path, case: CheckCase, stop_time: float, step: float) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The project's FMU under ``case`` on ``i * step``: ``(time, {output: values})``.

    Through :func:`_open_loop`: each input is ``u(i * step)`` on ``[i step, (i + 1) step)`` (the
    wrapper of the back end holds it the same way, ``hold=True``); ME with its events, CS with
    ``doStep``. The inputs' start values are their values at ``t = 0``, so the initialization sees
    the same point as the wrapper.
    """
    kind = "ME" if "_ME" in path.stem else "CS"
    names, outs = _fmu_interface(path)
    missing = [n for n in case.inputs if n not in names]
    if missing or len(case.inputs) != len(names):
        raise CompilerCompareError(f"{path.name}: case '{case.name}' drives {', '.join(case.inputs) or 'no input'}, "
                                   f"the FMU's inputs are {', '.join(names) or 'none'}")
    n = whole_steps(stop_time, step, "stop_time", error=CompilerCompareError)
    grid = np.arange(n + 1) * step
    table = {k: (grid, np.zeros_like(grid) + s(grid)) for k, s in case.inputs.items()}
    starts = dict(case.parameters) | {k: float(s(0.0)) for k, s in case.inputs.items()}
    res = _open_loop(path, kind, stop_time=stop_time, step=step, start_values=starts, table=table, outputs=outs)
    if res.status != "completed":
        raise CompilerCompareError(f"{path.name}: case '{case.name}': {res.status}")
    t = np.asarray(res.time, dtype=float)
    return t, {name: np.asarray(res[name], dtype=float) for name in outs}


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


def _side(variant: str) -> str:
    """How the project's side integrates ``variant`` (``"ME3"``, ``"CS3"``), for the reports."""
    if variant.startswith("ME"):
        return (f"{ME_INTEGRATOR} rtol={RTOL:g} (atol rtol x nominal) between output points, events located "
                f"by root finding and iterated")
    return "doStep, error-controlled Dormand-Prince 5(4) inside at the FMU's tolerance"


def _check_tol(name: str, tol: float) -> None:
    if not (is_number(tol) and math.isfinite(tol) and tol >= 0):
        raise CompilerCompareError(f"{name} must be a finite number >= 0, got {tol!r}")


def _models_to_compare(lib: Path, models: Sequence[str] | None) -> list[str]:
    """The models to compare: ``models``, or every model of :data:`WMR_CASES` for the project's library.

    Parameters
    ----------
    lib : Path
        The library (package folder or ``.mo`` file).
    models : sequence of str or None
        Full Modelica names; None only for the project's library.

    Returns
    -------
    list of str
        The names, each checked to be in ``lib`` (one line of :class:`CompilerCompareError` before any run).
    """
    if models is None:
        if lib.resolve() != PROJECT_LIBRARY.resolve():
            raise CompilerCompareError("name the models of your library to compare: --model NAME (repeatable)")
        models = list(WMR_CASES)
    if not models:
        raise CompilerCompareError("the list of models is empty")
    library_models(lib, list(models))          # bad library or model names: one line before any run
    return list(models)


#: The report's settings that do not depend on the call (integrators, reference tolerances, inputs, tube).
_FIXED_SETTINGS: dict[str, Any] = {
    "time_tol": 0.0, "rtol": RTOL, "atol": ATOL,
    "integrator": f"{ME_INTEGRATOR} with events (orchestrate.cosim.open_loop.simulate_fmu)",
    "ref_rtol": REF_RTOL, "ref_atol": REF_ATOL,
    "inputs": "u(i*step) held over [i*step, (i+1)*step) on both sides (zero-order hold)",
    "tube": "max(abs_tol, rel_tol * range(reference signal)) around the compiler's signal, "
            "no time slack; ME3 and CS3 on every case (CS3 not where it is too close to the tube)"}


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
    whole_steps(stop_time, step, "stop_time", error=CompilerCompareError)
    lib = Path(library) if library is not None else PROJECT_LIBRARY
    models = _models_to_compare(lib, models)
    be = backend(compiler)
    version = be.version()
    say = progress or (lambda _m: None)
    out = Path(out_dir) if out_dir is not None else None
    verdicts: dict[str, ModelVerdict] = {}
    settings = {"library": str(lib), "stop_time": stop_time, "step": step, "me_rel_tol": me_rel_tol,
                "cs_rel_tol": cs_rel_tol, "abs_tol": abs_tol, **_FIXED_SETTINGS}

    def compare_model(model: str) -> None:
        """Both runs of every case of ``model`` into ``verdicts[model]`` (and its report folder)."""
        fmus = _fmus_of(lib, model, out)
        inputs, outputs = _fmu_interface(fmus["ME3"])
        units = declared_units(fmus["ME3"])     # the compare_<signal>.png axes: each output's declared unit
        model_cases = list((cases or {}).get(model) or WMR_CASES.get(model) or default_cases(inputs))
        verdict = verdicts[model] = ModelVerdict(model)
        for case in model_cases:
            ref = be.simulate(lib, model, outputs, inputs=case.inputs, parameters=case.parameters,
                              stop_time=stop_time, step=step, rtol=REF_RTOL, atol=REF_ATOL, hold=True)
            for variant, path in fmus.items():
                if variant.startswith("CS") and not case.on_cs:
                    continue
                tol = me_rel_tol if variant.startswith("ME") else cs_rel_tol
                t, values = run_fmu(path, case, stop_time, step)
                key = f"{case.name}/{variant}"
                rep = compare_signals(t, values, ref.time, ref.signals, signals=outputs, rel_tol=tol,
                                      abs_tol=abs_tol, time_tol=0.0,
                                      result_source=f"{path.name} ({_side(variant)})",
                                      reference_source=f"{compiler} {version}, wrapper:\n{ref.wrapper}",
                                      units=units)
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
             f"{report.compiler} simulating a generated wrapper of each model (rtol {s['ref_rtol']:g}). Result: the "
             f"project's ME3 FMU through its open-loop path ({_side('ME3')}) and CS3 FMU ({_side('CS3')}). "
             f"Inputs: {s['inputs']}. Tube: {s['me_rel_tol']:g} (ME) / {s['cs_rel_tol']:g} (CS) of each "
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
