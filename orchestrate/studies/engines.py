"""One closed loop, three co-simulation engines: the project's master, libcosim and fmpy's SSP runner.

    report = compare_engines("scenario.toml", "results/engines")
    report.passed, report.max_deviation["libcosim"]["x"]

    wmr-cosim compare --engines [SCENARIO.toml] [--plant FMU] [--controller FMU] --out DIR

The scenario is exported as an SSP 1.0 archive (:mod:`orchestrate.ssp.export`: plant FMU, controller
FMU, connections, parameter values, default experiment) and run

1. **master** -- the project's master on the archive (:mod:`orchestrate.ssp.system`: the plant
   component as its plant, the controller FMU as its block, stepped before the plant), and once more
   on the same plant FMU with the project's Python sampled law (``DixonRegulator``), which must give
   the same record (``master_vs_python_law``);
2. **libcosim** -- the Open Simulation Platform's engine (``libcosimpy``) on the archive
   (``CosimExecution.from_ssp_file``: components, connections, the ``.ssv`` values, the step of the
   default experiment's OSP annotation);
3. **fmpy** -- fmpy's SSP runner ``fmpy.ssp.simulation.simulate_ssp`` on the archive, handed the
   archive's own ``.ssv`` values (read by fmpy's ``read_ssd``) and default experiment.

**The coupling** (which signal is read when; ``docs/engines.md`` says it at length). The controller
FMU samples its inputs when a ``doStep`` starts at a sample instant and holds its outputs until the
next one (``sample_period`` = the step ``h``):

* the master is controller-first (Gauss-Seidel): at ``t_i`` it reads the pose ``p_i``, evaluates the
  law ``u_i = L(p_i)`` and holds it while the plant steps to ``t_{i+1}``;
* libcosim steps every FMU from ``t_i`` with the inputs of ``t_i`` and transfers outputs after
  the step (Jacobi): the plant steps with the controller output read at ``t_i``, the sample of
  ``t_{i-1}``: ``u = L(p_{i-1})``, one step late. Over ``[t_0, t_1]`` the plant holds the controller's
  output after its initialization (libcosim's initialization passes ``p_0`` along the connection
  first): 0 for ``WMR.Control.DixonController``, whose first sample is at ``t_0`` in the first step,
  ``L(p_0)`` for a controller that samples during its initialization;
* fmpy's runner is Jacobi too, but starts every connector at 0: over ``[t_0, t_1]`` the plant gets
  ``v = omega = 0`` and the controller's first sample sees the pose ``(0, 0, 0)``; it labels each
  row with the time at the start of the step it has just taken (the rows are re-labelled here).

:class:`JacobiHold` is the master's law with an engine's coupling (:class:`Coupling`; libcosim's first
command is read from the controller FMU, :func:`controller_initial_outputs`); the master with it gives
libcosim's and fmpy's records to ``EXPLAINED_TOL`` (the same plant FMU, the same law), which is how
each difference is explained, and measured (``explained`` in ``engines.json``).

**The tube.** Against the master, each engine differs by a one-step delay of the commands and its
start-up, an ``O(h)`` perturbation of an exponentially stable loop: every deviation halves with
``h`` (``tests/ssp/test_engines.py``). The tube of a signal ``s`` is ``TUBE_STEPS * h * max |ds/dt|``
over the master's run: a one-step delay moves a command by at most ``h`` times its rate, and the
pose by what that command error integrates to while the loop damps it; ``TUBE_STEPS = 3`` leaves 2.6
times the largest deviation measured (libcosim's ``v`` on the default scenario at ``h`` = 10 ms).
A start-up command is outside any rate bound (0, or fmpy's sample of the pose ``(0, 0, 0)``, which is
not on the trajectory), so the pose's tube adds the displacement of the start-up commands,
``h * sum |u_engine - u_master|`` over them, and fmpy's commands are checked from ``t_0 + 2 h`` on,
once its controller has sampled a true pose.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from orchestrate.results.outdir import FileKinds, OutputFolder
from orchestrate.results.summary import jsonable
from orchestrate.scenario.scenario import Scenario
# the scenario's loop and the archive (re-exported: the names engines.py has always offered)
from orchestrate.ssp.export import as_scenario, COMMANDS, Loop, loop_of_scenario, POSE, write_ssp  # noqa: F401
# the records, the comparison and the tube; the coupling; the engines (split out, re-exported here)
from orchestrate.studies.engine_checks import (checked_deviation, compare_runs, Coupling, ENGINES, EngineError,
                                               EngineRun, EXPLAINED_TOL, SIGNALS, TUBE_STEPS, tube_of, UNITS)
from orchestrate.studies.engine_coupling import controller_initial_outputs, couplings, JacobiHold
from orchestrate.studies.engine_runners import check_fmi2_cs, run_fmpy, run_libcosim, run_master, run_master_ssp
from orchestrate.results.signal_plot import save_figure
from orchestrate.textfile import atomic_write_text

__all__ = ["EngineError", "EngineRun", "EnginesReport", "JacobiHold", "ENGINES", "SIGNALS", "UNITS",
           "TUBE_STEPS", "EXPLAINED_TOL", "Coupling", "couplings", "controller_initial_outputs", "tube_of",
           "checked_deviation", "overlay_figure", "ENGINE_KINDS", "run_master", "run_master_ssp", "run_libcosim",
           "run_fmpy", "compare_runs", "compare_engines"]

ENGINE_KINDS = FileKinds.of_names(("loop.ssp", "engines.json", "engines.md") +
                                  tuple(f"engines_{s}.png" for s in SIGNALS), last="engines.json")


@dataclass
class EnginesReport:
    """The three runs, the deviations from the master, the tube, the verdict and the files written."""

    runs: dict[str, EngineRun]
    #: ``{engine: {signal: max |engine - master|}}`` over every row (and libcosim vs fmpy)
    max_deviation: dict[str, dict[str, float]]
    #: ``{engine: {signal: deviation checked}}`` (:func:`checked_deviation`)
    checked: dict[str, dict[str, float]]
    #: ``{engine: {signal: tube half-width}}`` (:func:`tube_of`)
    tube: dict[str, dict[str, float]]
    explained: dict[str, dict[str, float]]
    step: float
    #: ``{signal: max |master on the SSP - master with the Python law|}``: the controller FMU is the law
    python_law: dict[str, float] = field(default_factory=dict)
    files: dict[str, Path] = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        inside = all(self.checked[e][s] <= self.tube[e][s] for e in self.tube for s in SIGNALS)
        same_law = all(d <= EXPLAINED_TOL for d in self.python_law.values())
        coupling = all(d <= EXPLAINED_TOL for e in self.explained for d in self.explained[e].values())
        return inside and same_law and coupling

    def summary_line(self) -> str:
        worst = {e: max(self.checked[e][s] / self.tube[e][s] for s in SIGNALS) for e in self.tube}
        return (f"{'PASS' if self.passed else 'FAIL'}: " +
                ", ".join(f"{e} at {w:.2g} of its tube" for e, w in worst.items()) +
                f"; coupling explained to {max(max(d.values()) for d in self.explained.values()):.1g}")


def overlay_figure(signal: str, runs: dict[str, EngineRun], tubes: dict[str, dict[str, float]]):
    """The overlay of ``signal`` by every engine (top) and each engine's deviation from the master with
    its tube (bottom); axes labelled with units.

    Parameters
    ----------
    signal : str
        One of :data:`SIGNALS`.
    runs : dict of str to EngineRun
        The records, ``"master"`` among them.
    tubes : dict
        ``{engine: {signal: half-width}}``.

    Returns
    -------
    matplotlib.figure.Figure
        The figure (not drawn to a file).
    """
    from matplotlib.figure import Figure
    fig = Figure(figsize=(8, 5.5))
    top, bottom = fig.subplots(2, 1, sharex=True)
    master = runs["master"]
    for name, run in runs.items():
        top.plot(run.time, run.values[signal], lw=1.0, ls="-" if name == "master" else "--", label=name)
    top.set_ylabel(f"{signal} [{UNITS[signal]}]")
    top.legend(loc="best")
    top.set_title(f"{signal}: the project's master, libcosim and fmpy's SSP runner on one loop")
    for name, run in runs.items():
        if name == "master":
            continue
        ref = np.interp(run.time, master.time, master.values[signal])
        line, = bottom.plot(run.time, run.values[signal] - ref, lw=1.0, label=f"{name} - master")
        tube = tubes[name][signal]
        bottom.axhline(tube, color=line.get_color(), lw=0.6, ls=":", label=f"{name} tube ±{tube:.2g} {UNITS[signal]}")
        bottom.axhline(-tube, color=line.get_color(), lw=0.6, ls=":")
    bottom.set_ylabel(f"deviation [{UNITS[signal]}]")
    bottom.set_xlabel("time t [s]")
    bottom.legend(loc="best")
    fig.tight_layout()
    return fig


def _plot(path: Path, signal: str, runs: dict[str, EngineRun], tubes: dict[str, dict[str, float]]) -> None:
    fig = overlay_figure(signal, runs, tubes)
    save_figure(fig, path)


def _markdown(report: EnginesReport, title: str) -> str:
    lines = [f"# The closed loop on three engines: {title}", "",
             f"Step h = {report.step:g} s. Tube of each engine around the project's master: "
             f"{TUBE_STEPS:g} h max|ds/dt| of the master's run, plus for the pose the displacement of each engine's "
             f"start-up commands; fmpy's commands are checked from t_0 + 2 h on "
             f"(docs/engines.md).", "", f"Verdict: {report.summary_line()}", "",
             "| engine | " + " | ".join(f"{s} [{UNITS[s]}]" for s in SIGNALS) + " |",
             "|---|" + "---|" * len(SIGNALS)]
    for e in report.tube:
        lines.append(f"| {e}: deviation checked | " + " | ".join(f"{report.checked[e][s]:.3g}" for s in SIGNALS) + " |")
        lines.append(f"| {e}: tube | " + " | ".join(f"{report.tube[e][s]:.3g}" for s in SIGNALS) + " |")
    for e, d in report.max_deviation.items():
        lines.append(f"| {e}: max deviation, every row | " + " | ".join(f"{d[s]:.3g}" for s in SIGNALS) + " |")
    lines += ["", "The master with each engine's coupling (JacobiHold) against that engine, every row "
              f"(each must be below {EXPLAINED_TOL:g}):", "",
              "| engine | " + " | ".join(f"{s} [{UNITS[s]}]" for s in SIGNALS) + " |", "|---|" + "---|" * len(SIGNALS)]
    for e, d in report.explained.items():
        lines.append(f"| {e} | " + " | ".join(f"{d[s]:.2g}" for s in SIGNALS) + " |")
    lines += ["", "The project's master on the SSP (its controller FMU) against the master with the Python law "
              f"(must be below {EXPLAINED_TOL:g}): " + ", ".join(f"{s} {report.python_law[s]:.2g}" for s in SIGNALS)]
    return "\n".join(lines) + "\n"


def compare_engines(scenario: Scenario | str | Path | None, out_dir: str | Path | None, *,
                    plant: str | Path | None = None, controller: str | Path | None = None,
                    plots: bool = True, progress: Callable[[str], None] | None = None) -> EnginesReport:
    """Run the scenario's closed loop on the three engines and compare them (module docstring).

    Parameters
    ----------
    scenario : Scenario, str, Path or None
        The scenario (None: the shipped default).
    out_dir : str or Path or None
        Where ``loop.ssp``, ``engines.json``, ``engines.md`` and ``engines_<signal>.png`` go (one set,
        :class:`~orchestrate.results.outdir.OutputFolder`); None writes nothing (the archive goes to a
        temporary folder).
    plant, controller : str or Path, optional
        The FMUs (see :func:`orchestrate.ssp.export.loop_of_scenario`).
    plots : bool
        Write the overlay plots.
    progress : callable, optional
        Told the name of each engine as it starts.

    Returns
    -------
    EnginesReport
        The runs, deviations, tube and verdict.
    """
    sc = as_scenario(scenario)
    loop = loop_of_scenario(sc, plant=plant, controller=controller)
    check_fmi2_cs(loop)
    say = progress or (lambda _m: None)
    if out_dir is None:
        tmp = Path(tempfile.mkdtemp(prefix="wmr-engines-"))
        try:
            return _compare(sc, loop, tmp / "loop.ssp", None, plots=False, say=say)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    with OutputFolder(out_dir, ENGINE_KINDS) as folder:
        report = _compare(sc, loop, folder.staging / "loop.ssp", folder.staging, plots=plots, say=say)
        folder.commit()
    out = Path(out_dir)
    report.files = {k: out / p.name for k, p in report.files.items()}
    return report


def _compare(sc: Scenario, loop: Loop, ssp: Path, out: Path | None, *, plots: bool,
             say: Callable[[str], None]) -> EnginesReport:
    write_ssp(loop, ssp)
    say("engine: the project's master on the SSP")
    runs = {"master": run_master_ssp(ssp, loop)}
    say("engine: libcosim")
    runs["libcosim"] = run_libcosim(ssp)
    say("engine: fmpy's SSP runner")
    runs["fmpy"] = run_fmpy(ssp)
    say("the master with the Python law, with each engine's coupling")
    python_law = compare_runs(runs["master"], run_master(sc, loop))
    coupled = couplings(loop, sc.initial)
    explained = {e: compare_runs(run_master(sc, loop, coupling=coupled[e]), runs[e]) for e in coupled}
    deviation = {e: compare_runs(runs["master"], runs[e]) for e in ("libcosim", "fmpy")}
    deviation["libcosim vs fmpy"] = compare_runs(runs["libcosim"], runs["fmpy"])
    engines = ("libcosim", "fmpy")
    checked = {e: checked_deviation(runs["master"], runs[e], coupled[e].startup) for e in engines}
    tube = {e: tube_of(runs["master"], runs[e], loop.step, coupled[e]) for e in engines}
    report = EnginesReport(runs, deviation, checked, tube, explained, loop.step, python_law)
    if out is None:
        return report
    files = {"ssp": ssp}
    if plots:
        for s in SIGNALS:
            files[f"plot_{s}"] = out / f"engines_{s}.png"
            _plot(files[f"plot_{s}"], s, runs, report.tube)
    files["markdown"] = atomic_write_text(out / "engines.md", _markdown(report, loop.description))
    files["json"] = atomic_write_text(out / "engines.json", json.dumps({
        "passed": report.passed,
        "step": loop.step, "stop_time": loop.stop_time, "tube_steps": TUBE_STEPS, "explained_tol": EXPLAINED_TOL,
        "scenario": {"initial": list(sc.initial), "setpoint": list(sc.setpoint), "controller": dict(sc.controller)},
        "fmus": {c.name: c.fmu.name for c in loop.components},
        "units": UNITS,
        "couplings": {e: dataclasses.asdict(c) for e, c in coupled.items()},
        "tube": report.tube,
        "checked_deviation": {e: {s: jsonable(v) for s, v in d.items()} for e, d in checked.items()},
        "max_deviation": {e: {s: jsonable(v) for s, v in d.items()} for e, d in deviation.items()},
        "explained": {e: {s: jsonable(v) for s, v in d.items()} for e, d in explained.items()},
        "master_vs_python_law": {s: jsonable(v) for s, v in python_law.items()},
        "engines": {e: r.meta for e, r in runs.items()},
    }, indent=2) + "\n")
    report.files = files
    return report
