r"""Every law tuned under the same actuator limits: a seeded gain search, the tuned table and the Pareto fronts.

    res = tuned_benchmark(limits=(0.5, 1.5), out_dir="results/benchmark-tuned", budget=32, seed=0)
    res.table.to_markdown(), res.tuning["laws"]["dixon"]["best"]

    wmr-cosim benchmark-controllers --limits 0.5 1.5 --tune [--budget N] [--seed S] [--workers W]

Why. With its own default gains each law is a different trade-off (Dixon's ``k = 1, alpha1 = 0.4``
settle in ~14 s but command hundreds of m/s from 7 m away, 284 m/s from (-6, 4, 0.5) by
``benchmarks/controller_peaks.py``; Canudas de
Wit--Sordalen settles in ~5 s at higher speed), so a table of defaults compares gain choices, not
laws. A robot has a speed limit: here each law gets the gains that make it fastest *under the
same limit*.

The problem solved for each law (gains ``g`` in the box :data:`SEARCH_SPACES`)::

    minimise   J(g) = max over scenarios s of cost_s(g)
    subject to peak |v| <= V_MAX and peak |omega| <= OMEGA_MAX on every scenario (no clipping)

    cost_s = settling time to 1 cm and 1 deg (to the end of the run), if the run settles;
           = T_s (1 + log10 e_s) otherwise, e_s = max(|p~(T)| / 1 cm, |theta~(T)| / 1 deg) >= 1,

so an unsettled run costs at least its stop time ``T_s`` and a run that ends closer costs less (the
search can make progress on a law that does not settle anywhere in the box). A run that fails
(NaN, solver) costs ``inf``.

The search (derivative-free: settling times are piecewise constant in the gains, so gradients
are useless). For each law, with its own generator ``default_rng(SeedSequence([seed, crc32(law)]))``:

1. *global*: ``budget // 2`` points -- the law's default gains (clamped into the box), the box's
   gentlest corner (every coordinate at the end that makes the commands smaller, :class:`Param`) and
   points drawn log-uniformly in the box;
2. *refinement*: the rest of the budget in two rounds around the incumbent (the best feasible
   point so far, else the lowest-violation one), ``log g = log g* + sigma N(0, 1)`` per
   coordinate with ``sigma`` = 0.25, then 0.08 of the box's log-width, clamped into the box.

Every round is one batch of runs (one task per law, point and scenario) on the sweep's process
executor (:mod:`orchestrate.studies.sweep`), so the numbers do not depend on the number of
workers or the order runs finish in: the same seed and budget give the same search. Dixon's
law runs as its C kernel on the master's native loop (the same record as the Python law).

Why not ``scipy.optimize.differential_evolution``: on the same objective and budget it did not
reach as good a cost (``benchmarks/bench_tuning_de.py``: ``canudas_sordalen`` on the ``lateral`` and
``far`` scenarios, 20 evaluations each, DE's population 5 starting from the same default gains):
best ``J`` 65.62 s (ours) against 69.03 s (DE) with seed 0, 62.43 s against 64.89 s with seed 1.
With so few evaluations DE spends them on four generations of a population of five; ours spends
half on the box and half near its incumbent.

Clipping, only as a last resort: if no point of the search respects the limits, the law is
searched again (same seed and budget) with its commands clipped
(:class:`~orchestrate.controllers.saturation.SaturatedBlock`); its rows are then flagged
``limited``, because no law's convergence proof -- Dixon's Theorem 1 included -- covers a
saturated input.

Outputs (besides the benchmark's own files, with the tuned gains): ``tuning.json`` (the problem,
the bounds, every evaluation, the best point per law), ``pareto.csv`` (one row per evaluated
point: worst settling time, peak ``|v|``, peak ``|omega|`` and total control energy over the scenarios,
feasibility and whether the point is on the law's front) and ``pareto.png`` (worst settling time
against peak ``|v|`` and against control energy, each law's non-dominated points joined;
:mod:`orchestrate.studies.pareto`).
"""

from __future__ import annotations

import logging
import math
import time
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from orchestrate.checks import check_int
from orchestrate.controllers.saturation import check_limits
from orchestrate.cosim.master import simulate, SimulationError
from orchestrate.results.result import SETTLING_HEADING, SETTLING_POSITION
from orchestrate.studies.benchmark_controllers import (BenchmarkError, BenchmarkScenario, BenchmarkTable,
                                                       CONTROLLER_TYPES, benchmark_controllers, check_controllers,
                                                       default_scenarios, make_controller_block, make_law,
                                                       resolve_plant, run_metrics)
from orchestrate.studies.executors import check_workers, execute, worker_plant
from orchestrate.studies.pareto import (front_staircase, pareto_figure, pareto_front, pareto_rows,  # noqa: F401 (re-exported)
                                      plot_pareto, write_pareto_csv)
from orchestrate.studies.sweep import write_json

__all__ = [
    "DEFAULT_LIMITS",
    "DEFAULT_BUDGET",
    "budget_warnings",
    "minimum_budget",
    "Param",
    "SEARCH_SPACES",
    "TunedBenchmark",
    "gains_of",
    "evaluate_points",
    "pareto_front",
    "front_staircase",
    "pareto_figure",
    "run_cost",
    "tune_controllers",
    "tuned_benchmark",
]

#: Pioneer 3-DX-class limits (v_max [m/s], omega_max [rad/s]).
DEFAULT_LIMITS: tuple[float, float] = (0.5, 1.5)

#: Evaluations per law (each one a run of every scenario).
DEFAULT_BUDGET = 24

_REFINE_SIGMAS = (0.25, 0.08)

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class Param:
    """One searched coordinate, drawn log-uniformly in ``[lo, hi]``; ``gentle`` is the end that makes the
    commands smaller (the search's second point has every coordinate there)."""

    name: str
    lo: float
    hi: float
    gentle: str = "lo"


#: The box searched per law. Dixon is searched in ``(alpha1, k / alpha1, alpha0)``: ``k / alpha1 >= 2``
#: keeps (29) and the oscillator's frequency bounded (``k >= 2 alpha1``, see ``DixonGains``).
SEARCH_SPACES: dict[str, tuple[Param, ...]] = {
    "dixon": (Param("alpha1", 0.01, 1.0), Param("k_over_alpha1", 2.0, 8.0), Param("alpha0", 0.2, 20.0, "hi")),
    "aicardi": (Param("gamma", 0.02, 3.0), Param("k", 0.05, 10.0), Param("h", 0.1, 10.0)),
    "canudas_sordalen": (Param("gamma", 0.02, 3.0), Param("k", 0.05, 10.0)),
    "mcloskey_murray": (Param("k", 0.05, 5.0), Param("frequency", 0.1, 10.0), Param("amplitude", 0.02, 2.0)),
    "teel": (Param("k", 0.05, 5.0), Param("frequency", 0.1, 10.0), Param("amplitude", 0.02, 2.0)),
    "samson": (Param("k1", 0.05, 5.0), Param("k2", 0.1, 10.0), Param("k3", 0.1, 10.0), Param("c", 0.002, 30.0),
               Param("frequency", 0.1, 10.0)),
}


def gains_of(law: str, point: dict[str, float]) -> dict[str, float]:
    """The law's gains (keyword arguments of its gains class) at the search point ``point``."""
    if law == "dixon":
        return {"alpha1": point["alpha1"], "k": point["k_over_alpha1"] * point["alpha1"], "alpha0": point["alpha0"]}
    return dict(point)


def _default_point(law: str) -> dict[str, float]:
    g = make_controller_block(law).gains
    if law == "dixon":
        values = {"alpha1": g.alpha1, "k_over_alpha1": g.k / g.alpha1, "alpha0": g.alpha0}
    else:
        values = {p.name: float(getattr(g, p.name)) for p in SEARCH_SPACES[law]}
    return {p.name: float(min(max(values[p.name], p.lo), p.hi)) for p in SEARCH_SPACES[law]}


def _draw_global(rng: np.random.Generator, space: Sequence[Param]) -> dict[str, float]:
    return {p.name: float(math.exp(rng.uniform(math.log(p.lo), math.log(p.hi)))) for p in space}


def _draw_near(rng: np.random.Generator, space: Sequence[Param], centre: dict[str, float], sigma: float):
    out = {}
    for p in space:
        width = math.log(p.hi) - math.log(p.lo)
        x = math.log(centre[p.name]) + sigma * width * rng.standard_normal()
        out[p.name] = float(min(max(math.exp(x), p.lo), p.hi))
    return out


# --------------------------------------------------------------------------------------------
# One run, one point
# --------------------------------------------------------------------------------------------
def run_cost(metrics: dict[str, Any], stop_time: float) -> float:
    """``cost_s`` of the module docstring for one run's :func:`run_metrics` [s]."""
    if metrics.get("status") != "completed":
        return math.inf
    if metrics.get("settling_time_s") is not None:
        return float(metrics["settling_time_s"])
    e = max(metrics["final_position_error_m"] / SETTLING_POSITION, metrics["final_heading_error_rad"] / SETTLING_HEADING)
    return stop_time * (1.0 + math.log10(max(e, 1.0)))


def run_tuning_task(task: dict[str, Any]) -> dict[str, Any]:
    """One law at one point on one scenario, in this process (the executor's unit of work); ``cpu_s`` is
    the CPU time it took in its process (their sum estimates the search on one core)."""
    cpu0 = time.process_time()
    ctrl = make_law(task["controller"], task["gains"], task["setpoint"], compiled=True, limits=task.get("clip"))
    try:
        res = simulate(worker_plant(task["plant"]), ctrl, stop_time=task["stop_time"], step=task["step"],
                       initial_pose=task["initial"])
    except SimulationError as exc:
        res = exc.result
    m = run_metrics(res, task["setpoint"])
    keep = ("status", "settling_time_s", "peak_abs_v_m_s", "peak_abs_omega_rad_s", "control_energy",
            "final_position_error_m", "final_heading_error_rad")
    return {"index": task["index"]} | {k: m.get(k) for k in keep} | {"cost": run_cost(m, task["stop_time"]),
                                                                    "cpu_s": time.process_time() - cpu0}


def _summarise(runs: list[dict[str, Any]], limits: tuple[float, float]) -> dict[str, Any]:
    """A point's figures over the scenarios: ``J``, worst settling, peaks, total energy, feasibility."""
    ok = all(r.get("status") == "completed" for r in runs)
    settled = [r["settling_time_s"] for r in runs]
    peak_v = max((r["peak_abs_v_m_s"] for r in runs if r.get("peak_abs_v_m_s") is not None), default=math.inf)
    peak_om = max((r["peak_abs_omega_rad_s"] for r in runs if r.get("peak_abs_omega_rad_s") is not None), default=math.inf)
    return {
        "score_s": max(r["cost"] for r in runs),
        "worst_settling_s": max(settled) if ok and all(t is not None for t in settled) else None,
        "peak_abs_v_m_s": peak_v if ok else None,
        "peak_abs_omega_rad_s": peak_om if ok else None,
        "control_energy": float(sum(r["control_energy"] for r in runs)) if ok else None,
        "feasible": bool(ok and peak_v <= limits[0] and peak_om <= limits[1]),
        "violation": max(peak_v / limits[0], peak_om / limits[1]) if ok else math.inf,
    }


def _incumbent(evals: list[dict[str, Any]]) -> dict[str, Any]:
    feasible = [e for e in evals if e["feasible"]]
    if feasible:
        return min(feasible, key=lambda e: (e["score_s"], e["control_energy"], e["evaluation"]))
    return min(evals, key=lambda e: (e["violation"], e["score_s"], e["evaluation"]))


# --------------------------------------------------------------------------------------------
# The search
# --------------------------------------------------------------------------------------------
def _evaluate(batch: list[tuple[str, dict[str, float]]], scenarios, plant: Path, limits, clip: bool,
              workers: int, start: dict[str, int],
              runs: Callable[[], None] | None = None) -> list[tuple[str, dict[str, Any]]]:
    """Run every (law, point) of ``batch`` on every scenario; the points' summaries in batch order.
    ``runs()`` is called as each run ends (a progress count)."""
    tasks = []
    for b, (law, point) in enumerate(batch):
        for j, sc in enumerate(scenarios):
            tasks.append({"index": b * len(scenarios) + j, "controller": law, "gains": gains_of(law, point),
                          "clip": list(limits) if clip else None, "plant": str(plant), "initial": list(sc.initial),
                          "setpoint": list(sc.setpoint), "stop_time": sc.stop_time, "step": sc.step})
    records: dict[int, dict[str, Any]] = {}
    start.setdefault("__cpu_s__", 0.0)

    def on_done(rec: dict[str, Any]) -> None:
        if "cost" not in rec:  # the executor's record of a run that raised: the point is infeasible
            rec = rec | {"cost": math.inf, "settling_time_s": None, "control_energy": None}
        records[rec["index"]] = rec
        start["__cpu_s__"] = start["__cpu_s__"] + float(rec.get("cpu_s") or 0.0)
        if runs is not None:
            runs()

    execute(tasks, run_tuning_task, on_done, workers=workers, retries=1)
    out = []
    for b, (law, point) in enumerate(batch):
        runs = [records[b * len(scenarios) + j] for j in range(len(scenarios))]
        start[law] = start.get(law, -1) + 1
        out.append((law, {"evaluation": start[law], "point": point, "gains": gains_of(law, point), "clipped": clip}
                    | _summarise(runs, limits)
                    | {"runs": {sc.name: {k: r.get(k) for k in ("settling_time_s", "peak_abs_v_m_s", "peak_abs_omega_rad_s",
                                                                "control_energy", "final_position_error_m",
                                                                "final_heading_error_rad", "status")}
                                for sc, r in zip(scenarios, runs)}}))
    return out


def evaluate_points(law: str, points: Sequence[dict[str, float]], scenarios: Sequence[BenchmarkScenario] | None = None,
                    plant_path: str | Path | None = None, *, limits: Sequence[float] = DEFAULT_LIMITS,
                    workers: int | None = 0) -> list[dict[str, Any]]:
    """The search's objective at ``points`` of ``law``'s box: each point's record as in ``tuning.json``.

    Parameters
    ----------
    law : str
        A controller type (:data:`SEARCH_SPACES`).
    points : sequence of dict
        ``{coordinate: value}`` per point (the names of :data:`SEARCH_SPACES` ``[law]``).
    scenarios : sequence of BenchmarkScenario, optional
        The scenarios (default :func:`default_scenarios`).
    plant_path : str or Path, optional
        The plant FMU (default the benchmark's).
    limits : sequence of float
        ``(v_max, omega_max)``.
    workers : int or None
        Processes of the executor (0: this process; None: the CPU count).

    Returns
    -------
    list of dict
        Per point: ``score_s`` (``J``), ``feasible``, ``violation``, the peaks, the energy, the runs.
    """
    scenarios = list(default_scenarios() if scenarios is None else scenarios)
    batch = [(check_controllers([law])[0], dict(p)) for p in points]
    return [e for _, e in _evaluate(batch, scenarios, resolve_plant(plant_path), check_limits(*limits), False,
                                    check_workers(workers, None, error=BenchmarkError), {})]


def _rounds(budget: int) -> tuple[int, list[int]]:
    """The points of the global round and of each refinement round for ``budget`` points per law."""
    n_global = max(1, budget // 2)
    rest = budget - n_global
    return n_global, [n for n in (rest - rest // 2, rest // 2) if n > 0]


def minimum_budget(dimensions: int) -> int:
    """The smallest budget whose every refinement round has ``dimensions + 1`` points (see :func:`budget_warnings`)."""
    budget = 1
    while len(_rounds(budget)[1]) < len(_REFINE_SIGMAS) or min(_rounds(budget)[1]) < dimensions + 1:
        budget += 1
    return budget


def budget_warnings(tuning: dict[str, Any]) -> list[str]:
    """One line per law whose search was too small to conclude from; empty when every law's was not.

    "Too small" is either of:

    - *structural*: a refinement round of fewer than ``d + 1`` points for ``d`` searched gains (or no
      refinement round at all). ``d + 1`` points are the fewest that can probe every direction around
      the incumbent (a simplex in ``d`` dimensions); with fewer, some direction is never tried and the
      round cannot tell the incumbent is a local best. :func:`minimum_budget` gives the smallest sufficient budget.
    - *still improving*: the law's best point came from the last round and beat the best point of the
      rounds before by more than the scenarios' largest communication step. The score is a settling time
      (or, unsettled, the stop time scaled by the final error) read on the record's time grid, so a
      smaller change is below its resolution; a larger one means the search was still descending when
      the budget ran out.

    Parameters
    ----------
    tuning : dict
        The record :func:`tune_controllers` returns (``tuning.json``).

    Returns
    -------
    list of str
    """
    budget = int(tuning["budget"])
    _, sizes = _rounds(budget)
    resolution = max((float(s["step"]) for s in tuning.get("scenarios", [])), default=0.0)
    out = []
    for law, rec in tuning["laws"].items():
        d = len(rec["bounds"])
        if len(sizes) < len(_REFINE_SIGMAS) or min(sizes) < d + 1:
            out.append(f"{law}: budget {budget} leaves refinement rounds of {sizes or [0]} points for {d} gains "
                       f"(fewer than {d + 1} cannot probe every direction): too small to conclude; use --budget "
                       f">= {minimum_budget(d)}")
            continue
        pool = [e for e in rec["evaluations"] if e["clipped"] == rec["limited"]]
        before, last = pool[:len(pool) - sizes[-1]], pool[len(pool) - sizes[-1]:]
        if not before or not last:
            continue
        best_before, best = _incumbent(before), _incumbent(pool)
        gain = float(best_before["score_s"]) - float(best["score_s"])
        if any(e is best for e in last) and best["feasible"] == best_before["feasible"] and gain > resolution:
            out.append(f"{law}: the last round still improved the score (the worst cost over the scenarios) by {gain:.3g} s "
                       f"(more than the step, {resolution:g} s): the search had not settled; a larger --budget "
                       f"may find faster gains")
    return out


def _search(laws: Sequence[str], scenarios, plant: Path, limits, budget: int, seed: int, workers: int,
            clip: bool, progress: Callable[[str], None] | None,
            runs: Callable[[], None] | None = None) -> tuple[dict[str, list[dict[str, Any]]], float]:
    """The evaluations per law, and the CPU time of their runs [s]; ``runs()`` after each run."""
    rngs = {law: np.random.default_rng(np.random.SeedSequence([seed, zlib.crc32(law.encode())])) for law in laws}
    n_global, round_sizes = _rounds(budget)
    evals: dict[str, list[dict[str, Any]]] = {law: [] for law in laws}
    counters: dict[str, int] = {}
    batch = []
    for law in laws:
        space = SEARCH_SPACES[law]
        anchors = [_default_point(law), {p.name: getattr(p, p.gentle) for p in space}][:n_global]
        batch += [(law, a) for a in anchors] + [(law, _draw_global(rngs[law], space)) for _ in range(n_global - len(anchors))]
    for law, e in _evaluate(batch, scenarios, plant, limits, clip, workers, counters, runs):
        evals[law].append(e)
    if progress:
        progress(f"global round: {len(batch)} points")
    for size, sigma in zip(round_sizes, _REFINE_SIGMAS):
        batch = []
        for law in laws:
            centre = _incumbent(evals[law])["point"]
            batch += [(law, _draw_near(rngs[law], SEARCH_SPACES[law], centre, sigma)) for _ in range(size)]
        for law, e in _evaluate(batch, scenarios, plant, limits, clip, workers, counters, runs):
            evals[law].append(e)
        if progress:
            progress(f"refinement round (sigma {sigma}): {len(batch)} points")
    return evals, counters["__cpu_s__"]


def tune_controllers(
    controllers: Sequence[str] = CONTROLLER_TYPES,
    scenarios: Sequence[BenchmarkScenario] | None = None,
    plant_path: str | Path | None = None,
    *,
    limits: Sequence[float] = DEFAULT_LIMITS,
    budget: int = DEFAULT_BUDGET,
    seed: int = 0,
    workers: int | None = None,
    progress: Callable[[str], None] | None = None,
    runs: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """Search each law's gains (module docstring); returns the record written to ``tuning.json``.

    ``workers``: processes of the executor (default the CPU count; 0 runs in this process).
    ``progress(line)`` after each round; ``runs(done, total)`` after each run (``total`` grows if a law
    is searched again with clipped commands).
    """
    budget = check_int(budget, "tuning budget", low=1, error=BenchmarkError)
    seed = check_int(seed, "seed", low=0, error=BenchmarkError)
    limits = check_limits(*limits)
    laws = check_controllers(controllers)
    scenarios = list(default_scenarios() if scenarios is None else scenarios)
    plant = resolve_plant(plant_path)
    workers = check_workers(workers, None, error=BenchmarkError)
    t0 = time.perf_counter()
    count = {"done": 0, "total": budget * len(laws) * len(scenarios)}
    logger.info("tuning %d law(s): %d points x %d scenario(s) each, %d runs on %s", len(laws), budget,
                len(scenarios), count["total"], f"{workers} processes" if workers > 0 else "this process")

    def one_run() -> None:
        count["done"] += 1
        if runs is not None:
            runs(count["done"], count["total"])
    if runs is not None:
        runs(0, count["total"])
    evals, cpu_s = _search(laws, scenarios, plant, limits, budget, seed, workers, False, progress, one_run)
    limited = [law for law in laws if not any(e["feasible"] for e in evals[law])]
    if limited:
        if progress:
            progress(f"no point within the limits for {', '.join(limited)}: searching again with clipped commands")
        count["total"] += budget * len(limited) * len(scenarios)
        clipped, cpu_clipped = _search(limited, scenarios, plant, limits, budget, seed, workers, True, progress,
                                       one_run)
        cpu_s += cpu_clipped
        for law in limited:
            for e in clipped[law]:
                e["feasible"] = e["violation"] <= 1.0  # clipped: within the limits by construction
            evals[law] += clipped[law]
    out_laws = {}
    for law in laws:
        pool = [e for e in evals[law] if e["clipped"] == (law in limited)]
        best = _incumbent(pool)
        out_laws[law] = {"bounds": {p.name: [p.lo, p.hi] for p in SEARCH_SPACES[law]}, "limited": law in limited,
                         "best": {k: best[k] for k in ("evaluation", "point", "gains", "score_s", "worst_settling_s",
                                                       "peak_abs_v_m_s", "peak_abs_omega_rad_s", "control_energy",
                                                       "feasible", "clipped")},
                         "evaluations": evals[law]}
    return {
        "problem": "minimise max over scenarios of cost_s (settling time to 1 cm and 1 deg, or T_s (1 + log10 e_s) "
                   "if unsettled) subject to peak |v| <= v_max and peak |omega| <= omega_max on every scenario",
        "search": f"seeded: {max(1, budget // 2)} global points (the default gains, the gentlest corner of the box, "
                  f"then log-uniform), then "
                  f"refinement rounds around the incumbent with sigma {list(_REFINE_SIGMAS)} of the log-width",
        "limits": {"v_max_m_s": limits[0], "omega_max_rad_s": limits[1]},
        "seed": seed, "budget": budget, "plant": str(plant),
        "scenarios": [{"name": s.name, "initial": list(s.initial), "setpoint": list(s.setpoint),
                       "stop_time": s.stop_time, "step": s.step} for s in scenarios],
        "laws": out_laws,
        "runs": sum(len(v["evaluations"]) for v in out_laws.values()) * len(scenarios),
        "wall_time_s": time.perf_counter() - t0,
        "cpu_time_s": cpu_s,
        "workers": workers,
    }


@dataclass
class TunedBenchmark:
    """The tuned table, the search record (``tuning.json``) and the files written."""

    table: BenchmarkTable
    tuning: dict[str, Any]
    files: dict[str, Path] = field(default_factory=dict)


def _report(tuning: dict[str, Any]) -> str:
    lim = tuning["limits"]
    lines = [f"Gains tuned under |v| <= {lim['v_max_m_s']:g} m/s, |omega| <= {lim['omega_max_rad_s']:g} rad/s: "
             f"{tuning['search']}; seed {tuning['seed']}, budget {tuning['budget']} points per law, "
             f"{tuning['runs']} runs in {tuning['wall_time_s']:.0f} s on {tuning['workers']} worker(s) "
             f"({tuning['cpu_time_s']:.0f} s of CPU time in the runs). "
             f"Objective: {tuning['problem']}.", ""]
    for law, rec in tuning["laws"].items():
        b = rec["best"]
        ws = "not settled everywhere" if b["worst_settling_s"] is None else f"worst settling {b['worst_settling_s']:.3g} s"
        flag = " **limited: commands clipped (no convergence guarantee)**" if rec["limited"] else ""
        lines.append(f"- {law}: {ws}, peaks {b['peak_abs_v_m_s']:.3g} m/s, {b['peak_abs_omega_rad_s']:.3g} rad/s "
                     f"(evaluation {b['evaluation']}){flag}")
    return "\n".join(lines)


def tuned_benchmark(
    plant_path: str | Path | None = None,
    scenarios: Sequence[BenchmarkScenario] | None = None,
    out_dir: str | Path | None = "results/benchmark-controllers",
    *,
    controllers: Sequence[str] = CONTROLLER_TYPES,
    limits: Sequence[float] = DEFAULT_LIMITS,
    budget: int = DEFAULT_BUDGET,
    seed: int = 0,
    workers: int | None = None,
    plots: bool = True,
    progress: Callable[[str], None] | None = None,
    runs: Callable[[int, int], None] | None = None,
) -> TunedBenchmark:
    """:func:`tune_controllers`, then the benchmark table with each law's best gains (clipped where limited).
    ``progress`` and ``runs`` are the search's (:func:`tune_controllers`)."""
    tuning = tune_controllers(controllers, scenarios, plant_path, limits=limits, budget=budget, seed=seed,
                              workers=workers, progress=progress, runs=runs)
    laws = list(tuning["laws"])
    gains = {law: tuning["laws"][law]["best"]["gains"] for law in laws}
    clipped = [law for law in laws if tuning["laws"][law]["limited"]]
    table = benchmark_controllers(plant_path, scenarios, out_dir, controllers=laws, gains=gains, plots=plots,
                                  limits=limits, clipped=clipped, compiled=True, report=_report(tuning))
    res = TunedBenchmark(table, tuning, dict(table.files))
    if out_dir is not None:
        out = Path(out_dir)
        write_json(out / "tuning.json", tuning)
        res.files["tuning"] = out / "tuning.json"
        rows = pareto_rows(tuning)
        res.files["pareto_csv"] = write_pareto_csv(rows, out / "pareto.csv")
        if plots:
            res.files["pareto_png"] = plot_pareto(rows, tuning, out / "pareto.png")
    return res
