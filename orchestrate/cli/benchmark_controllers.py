"""``wmr-cosim benchmark-controllers``: the paper's law and the baselines on the same scenarios, optionally tuned
under the same actuator limits (:mod:`orchestrate.studies.tuning`)."""

from __future__ import annotations

import argparse
import logging
from pathlib import Path
from typing import Sequence

from orchestrate.cli.progress import Feedback, entry_point
from orchestrate.errors import folder_argument
from orchestrate.studies.benchmark_controllers import (BenchmarkError, benchmark_controllers, CONTROLLER_TYPES,
                                                       default_scenarios, load_benchmark_scenarios)
from orchestrate.studies.headlines import benchmark_headline


def _controllers(values: Sequence[str] | None) -> tuple[str, ...]:
    """``--controllers a b`` or ``--controllers a,b``."""
    if not values:
        return CONTROLLER_TYPES
    return tuple(c.strip() for v in values for c in v.split(",") if c.strip())


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The ``benchmark-controllers`` options."""
    p.add_argument("--plant", type=Path, help="kinematic plant FMU (default: the project's fmus/Kinematic_ME3.fmu)")
    p.add_argument("--scenarios", type=Path, help="TOML file with [[scenario]] tables (initial, setpoint, stop_time, step)")
    p.add_argument("--out", type=folder_argument, default=Path("results/benchmark-controllers"), help="output folder")
    p.add_argument("--controllers", nargs="+", metavar="NAME",
                   help=f"subset of {' '.join(CONTROLLER_TYPES)} (space- or comma-separated)")
    p.add_argument("--limits", nargs=2, type=float, metavar=("V_MAX", "OMEGA_MAX"),
                   help="actuator limits [m/s, rad/s]: the table says which runs respect them; the bounds of --tune "
                        "(default with --tune: 0.5 1.5, Pioneer-class)")
    p.add_argument("--tune", action="store_true", help="search each law's gains under --limits first")
    p.add_argument("--budget", type=int, default=None, help="--tune: points evaluated per law (default 24)")
    p.add_argument("--seed", type=int, default=0, help="--tune: seed of the search (default 0)")
    p.add_argument("--workers", type=int, default=None, help="--tune: processes (default: the CPU count; 0: in this one)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("--table", action="store_true", help="also print the whole table (it is always in benchmark.md)")


@entry_point("benchmark-controllers",
             "Run Dixon's regulator and the baselines on the same scenarios; write benchmark.csv, benchmark.md and "
             "overlay plots. With --tune, each law's gains are searched first (seeded) to settle fastest within "
             "--limits; adds tuning.json, pareto.csv and pareto.png.", add_arguments)
def cli_benchmark_controllers(args: argparse.Namespace, feedback: Feedback) -> int:
    """``wmr-cosim benchmark-controllers``: 0 done, 2 bad input (one line on stderr)."""
    scenarios = load_benchmark_scenarios(args.scenarios) if args.scenarios else default_scenarios()
    controllers = _controllers(args.controllers)
    limits = args.limits
    if not args.tune:
        if args.budget is not None or args.workers is not None:
            raise BenchmarkError("--budget and --workers apply to --tune only")
        with feedback.counter("benchmark") as bar:
            total, done = len(scenarios) * len(controllers), [0]

            def one_run(_line: str) -> None:
                done[0] += 1
                bar(done[0], total)
            bar(0, total)
            table = benchmark_controllers(args.plant, scenarios, args.out, controllers=controllers,
                                          plots=not args.no_plots, limits=limits, progress=one_run)
        files = table.files
        warnings: list[str] = []
    else:
        from orchestrate.studies.tuning import DEFAULT_BUDGET, DEFAULT_LIMITS, budget_warnings, tuned_benchmark

        limits = limits or DEFAULT_LIMITS
        with feedback.counter("tuning") as bar:
            res = tuned_benchmark(args.plant, scenarios, args.out, controllers=controllers, limits=limits,
                                  budget=DEFAULT_BUDGET if args.budget is None else args.budget, seed=args.seed,
                                  workers=args.workers, plots=not args.no_plots, progress=feedback.say,
                                  runs=bar.callback)
        table, files = res.table, res.files
        warnings = budget_warnings(res.tuning)
    if args.table:
        print(table.to_markdown(), end="")
    for line in benchmark_headline(table.rows, limits):
        print(line)
    for line in warnings:
        logging.getLogger("orchestrate.cli").warning(f"tuning budget: {line}")
    print("files: " + ", ".join(str(f) for k, f in files.items() if k in ("csv", "markdown", "tuning", "pareto_csv")))
    return 0
