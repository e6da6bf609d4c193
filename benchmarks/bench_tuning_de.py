"""The project's gain search against scipy's differential evolution on the same objective and budget.

    nice python benchmarks/bench_tuning_de.py [--law canudas_sordalen] [--budget 20] [--seeds 0 1] [--scenarios lateral far]

Both minimise the objective of :mod:`orchestrate.studies.tuning` (``J`` = the worst cost over the
scenarios, subject to the actuator limits) over the law's box in log coordinates, with the same number
of evaluations (one evaluation = one run of every scenario, in this process):

* *ours*: :func:`~orchestrate.studies.tuning.tune_controllers` (default gains, the gentlest corner and
  log-uniform draws, then two refinement rounds), seed ``s``;
* *DE*: ``scipy.optimize.differential_evolution`` (``best1bin``, ``polish=False``, ``tol=0``) with a
  population of ``--population`` members, the first the law's default gains (the same prior our search
  starts from), the rest a Latin hypercube, ``rng=s``, ``maxiter`` such that it evaluates exactly the
  budget; an infeasible point costs ``1e6 (1 + violation)``, so any feasible point beats it.

The best cost of each is read by the same rule (the lowest ``J`` among the feasible points evaluated).
A smaller scenario set than the benchmark's five keeps the default under about two minutes of CPU.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from scipy.optimize import differential_evolution
from scipy.stats import qmc

from orchestrate.studies.benchmark_controllers import default_scenarios
from orchestrate.studies.tuning import DEFAULT_LIMITS, SEARCH_SPACES, evaluate_points, tune_controllers

PENALTY = 1e6


def best_feasible(evals: list[dict]) -> tuple[float, float]:
    """The lowest ``J`` among the feasible evaluations (inf if none is feasible), and the lowest violation
    (peak over limit, 1 or less when feasible)."""
    return (min((e["score_s"] for e in evals if e["feasible"]), default=math.inf),
            min(float(e["violation"]) for e in evals))


def run_ours(law: str, scenarios, budget: int, seed: int) -> tuple[list[dict], float, dict]:
    t0 = time.perf_counter()
    rec = tune_controllers([law], scenarios, limits=DEFAULT_LIMITS, budget=budget, seed=seed, workers=0)
    evals = rec["laws"][law]["evaluations"]
    return [e for e in evals if not e["clipped"]], time.perf_counter() - t0, evals[0]["point"]


def run_de(law: str, scenarios, budget: int, seed: int, population: int, start: dict) -> tuple[list[dict], float]:
    space = SEARCH_SPACES[law]
    names = [p.name for p in space]
    lo = np.log([p.lo for p in space])
    hi = np.log([p.hi for p in space])
    evals: list[dict] = []

    def cost(x: np.ndarray) -> float:
        point = {n: float(min(max(math.exp(v), p.lo), p.hi)) for n, v, p in zip(names, x, space)}
        e = evaluate_points(law, [point], scenarios, limits=DEFAULT_LIMITS, workers=0)[0]
        evals.append(e)
        if e["feasible"]:
            return float(e["score_s"])
        return PENALTY * (1.0 + min(float(e["violation"]), 1e6))

    init = lo + (hi - lo) * qmc.LatinHypercube(d=len(space), rng=seed).random(population)
    init[0] = np.log([start[n] for n in names])
    t0 = time.perf_counter()
    differential_evolution(cost, list(zip(lo, hi)), init=init, maxiter=budget // population - 1, polish=False,
                           tol=0.0, atol=0.0, rng=seed)
    return evals, time.perf_counter() - t0


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--law", default="canudas_sordalen", choices=sorted(SEARCH_SPACES))
    ap.add_argument("--budget", type=int, default=20, help="evaluations per method and seed")
    ap.add_argument("--population", type=int, default=5, help="DE's population (divides the budget)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    ap.add_argument("--scenarios", nargs="+", default=["lateral", "far"],
                    help="names among the benchmark's default scenarios")
    args = ap.parse_args(argv)
    if args.budget % args.population or args.budget < 2 * args.population:
        ap.error("--budget must be a multiple of --population, at least two generations")
    scenarios = [s for s in default_scenarios() if s.name in args.scenarios]
    print(f"law {args.law}, scenarios {', '.join(s.name for s in scenarios)}, budget {args.budget} evaluations, "
          f"limits {DEFAULT_LIMITS}")
    print(f"{'seed':>4}  {'method':<6} {'best J [s]':>11} {'violation':>10} {'evaluations':>11} {'wall [s]':>9}")
    for seed in args.seeds:
        ours, t_ours, start = run_ours(args.law, scenarios, args.budget, seed)
        de, t_de = run_de(args.law, scenarios, args.budget, seed, args.population, start)
        for name, evals, wall in (("ours", ours, t_ours), ("DE", de, t_de)):
            best, violation = best_feasible(evals)
            print(f"{seed:>4}  {name:<6} {best:>11.4g} {violation:>10.3g} {len(evals):>11d} {wall:>9.1f}", flush=True)


if __name__ == "__main__":
    main()
