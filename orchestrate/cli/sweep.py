"""``wmr-cosim sweep``: Monte-Carlo sweep of initial poses on processes or a Dask cluster."""

from __future__ import annotations

import argparse
from pathlib import Path

from orchestrate.cli.executor_args import add_executor_arguments
from orchestrate.cli.progress import Feedback, entry_point
from orchestrate.errors import Interrupted, folder_argument
from orchestrate.studies.benchmark_controllers import CONTROLLER_TYPES
from orchestrate.studies.headlines import sweep_headline
from orchestrate.studies.sweep import DEFAULT_STEP, sweep


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The ``sweep`` options."""
    p.add_argument("--n", type=int, default=200, help="number of runs (default 200)")
    p.add_argument("--seed", type=int, default=0, help="seed of the pose generator (default 0)")
    p.add_argument("--out", type=folder_argument, default=Path("results/sweep"), help="output folder (default results/sweep)")
    p.add_argument("--controller", default="dixon", help=f"one of {', '.join(CONTROLLER_TYPES)} (default dixon)")
    p.add_argument("--random-gains", action="store_true", help="draw each run's gains too")
    p.add_argument("--compiled", action="store_true",
                   help="dixon as its C kernel on the master's native loop (same records, faster)")
    p.add_argument("--step", type=float, default=DEFAULT_STEP, help=f"communication step [s] (default {DEFAULT_STEP})")
    p.add_argument("--stop-time", type=float, dest="stop_time", help="run length [s] (default: from the gains)")
    p.add_argument("--plant", type=Path, help="plant FMU (default the project's Kinematic_ME3.fmu)")
    p.add_argument("--resume", action="store_true", help="keep the finished runs already in OUT/runs")
    add_executor_arguments(p)


@entry_point("sweep",
             "Monte-Carlo sweep of random initial poses, run in parallel; "
             "writes runs/, runs.csv, sweep.json and plots.", add_arguments)
def cli_sweep(args: argparse.Namespace, feedback: Feedback) -> int:
    """``wmr-cosim sweep``: 0 every run completed, 1 some run failed, 2 bad input, 130 SIGINT, 143 SIGTERM, 129 SIGHUP."""
    try:
        with feedback.counter("sweep") as bar:
            res = sweep(args.n, args.seed, args.out, workers=args.workers, dask_address=args.dask,
                        random_gains=args.random_gains, controller=args.controller, plant=args.plant, step=args.step,
                        stop_time=args.stop_time, resume=args.resume, plots=not args.no_plots, compiled=args.compiled,
                        progress=bar.callback)
    except KeyboardInterrupt as exc:     # Ctrl-C, SIGTERM or SIGHUP: exit 128 + signum
        raise Interrupted.kept(exc, f"{args.out}/runs") from None
    s = res.summary()
    st = s["settling_time_s"]
    fmt = lambda v: "n/a" if v is None else f"{v:.3g}"  # noqa: E731
    print(f"{args.out}: {s['n']} runs, {s['converged']} converged ({100 * s['converged_fraction']:.1f} %), "
          f"{len(s['failed'])} failed; settling time min/median/max = {fmt(st['min'])}/{fmt(st['median'])}/"
          f"{fmt(st['max'])} s; {s['throughput_runs_per_s']:.3g} runs/s on {res.config['executor']}")
    for line in sweep_headline(s)[2:]:      # the slowest and the failed runs (the line above has the rest)
        print(line)
    return 1 if s["failed"] else 0
