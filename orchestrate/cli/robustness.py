"""``wmr-cosim robustness``: the laws against sensor noise, delay and encoder odometry on a grid of levels."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Sequence

from orchestrate.cli.executor_args import add_executor_arguments
from orchestrate.cli.progress import Feedback, entry_point
from orchestrate.errors import Interrupted, folder_argument
from orchestrate.studies.benchmark_controllers import CONTROLLER_TYPES
from orchestrate.studies.headlines import robustness_headline
from orchestrate.studies.robustness import (DEFAULT_DELAY, DEFAULT_NOISE, DEFAULT_SEEDS, DEFAULT_STOP_TIME,
                                            robustness_study)


def _controllers(values: Sequence[str] | None) -> list[str]:
    """``--controller a --controller b``, ``--controller a,b`` or ``--controller all``."""
    if not values:
        return ["dixon"]
    names = [c.strip() for v in values for c in v.split(",") if c.strip()]
    return list(CONTROLLER_TYPES) if "all" in names else names


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The ``robustness`` options."""
    p.add_argument("--plant", type=Path, help="kinematic plant FMU (default: the project's fmus/Kinematic_ME3.fmu)")
    p.add_argument("--controller", action="append", metavar="TYPE",
                   help=f"a law ({', '.join(CONTROLLER_TYPES)}) or all; repeat or comma-separate (default dixon)")
    p.add_argument("--delta-min", type=float, nargs="+", dest="delta_min", metavar="D",
                   help="the dixon law once per floor delta_min (default: the default scenario's, 1e-3)")
    p.add_argument("--k", type=float, help="gain k of the dixon law (default: the default scenario's, 1)")
    p.add_argument("--noise", type=float, nargs="+", metavar="LEVEL",
                   help=f"noise levels: sigma on x, y [m] and theta [rad] (default {' '.join(map(str, DEFAULT_NOISE))})")
    p.add_argument("--delay", type=float, nargs="+", metavar="D",
                   help=f"measurement delays [s], multiples of the step (default {' '.join(map(str, DEFAULT_DELAY))})")
    p.add_argument("--encoder-ticks", type=int, nargs="+", dest="encoder_ticks", metavar="N",
                   help="encoder resolutions [ticks per revolution] (default: the pose without odometry)")
    p.add_argument("--seeds", type=int, default=DEFAULT_SEEDS, help=f"runs per cell (default {DEFAULT_SEEDS})")
    p.add_argument("--seed", type=int, default=0, help="first sensor seed (default 0)")
    p.add_argument("--stop-time", type=float, dest="stop_time", default=DEFAULT_STOP_TIME,
                   help=f"run length T [s] (default {DEFAULT_STOP_TIME:g})")
    p.add_argument("--step", type=float, help="communication step h [s] (default: the default scenario's, 0.01)")
    p.add_argument("--out", type=folder_argument, default=Path("results/robustness"), help="output folder")
    add_executor_arguments(p)


@entry_point("robustness",
             "Run the default scenario with a sensor between plant and controller over a grid "
             "of noise levels, delays and encoder resolutions, several seeds each; write "
             "robustness.csv, runs.csv, robustness.md and the ultimate bound plots.", add_arguments)
def cli_robustness(args: argparse.Namespace, feedback: Feedback) -> int:
    """``wmr-cosim robustness``: 0 done (diverged runs are results), 2 bad input, 130 SIGINT, 143 SIGTERM, 129 SIGHUP."""
    try:
        with feedback.counter("robustness") as bar:
            res = robustness_study(args.out, plant=args.plant, controllers=_controllers(args.controller),
                                   delta_mins=args.delta_min, noise=args.noise or DEFAULT_NOISE,
                                   delay=args.delay if args.delay is not None else DEFAULT_DELAY,
                                   encoder_ticks=args.encoder_ticks or (None,), seeds=args.seeds, seed=args.seed,
                                   stop_time=args.stop_time, step=args.step, workers=args.workers, dask_address=args.dask,
                                   dixon_gains={"k": args.k} if args.k is not None else None,
                                   plots=not args.no_plots, progress=bar.callback)
    except KeyboardInterrupt as exc:     # Ctrl-C, SIGTERM or SIGHUP: exit 128 + signum
        raise Interrupted.kept(exc, f"{args.out}/runs.csv") from None
    diverged = sum(c["diverged"] for c in res.cells)
    print(f"{args.out}: {len(res.runs)} runs in {len(res.cells)} cells ({diverged} diverged) in {res.wall_time_s:.1f} s "
          f"on {res.config['executor']}; files: " + ", ".join(str(f) for f in res.files.values()))
    for line in robustness_headline(res.cells)[1:]:     # per law (the line above has the counts)
        print(line)
    return 0
