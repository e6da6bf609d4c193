"""``wmr-cosim compare --toolchain``: the Python co-simulation against the Modelica closed loop."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Sequence

from orchestrate.cosim.master import SimulationError
from orchestrate.errors import ArgumentParser, Interrupted, first_line, folder_argument, parse_args, reports_errors
from orchestrate.scenario.closed_loop import VARIANTS
from orchestrate.studies.toolchain import compare_toolchain, DEFAULT_ABS_TOL, DEFAULT_REL_TOL


@reports_errors
def cli_compare_toolchain(argv: Sequence[str] | None = None) -> int:
    """``wmr-cosim compare --toolchain [SCENARIO] ...``: 0 every signal inside the tube, 1 not, 2 bad input."""

    p = ArgumentParser(
        prog="wmr-cosim compare --toolchain",
        description="Run a scenario in the Python co-simulation and as the Modelica closed-loop FMU "
                    "(WMR.Examples.KinematicClosedLoop) and check every signal inside a tube.")
    p.add_argument("--toolchain", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("scenario", nargs="?", type=Path, help="scenario TOML (default: the shipped default scenario)")
    p.add_argument("--out", type=folder_argument, default=Path("results/toolchain"), help="report folder (default results/toolchain)")
    p.add_argument("--tol", type=float, default=DEFAULT_REL_TOL,
                   help=f"rel_tol: tube half-width / range of the reference signal (default {DEFAULT_REL_TOL:g})")
    p.add_argument("--abs-tol", type=float, default=DEFAULT_ABS_TOL, dest="abs_tol",
                   help=f"smallest tube half-width (default {DEFAULT_ABS_TOL:g})")
    p.add_argument("--variant", choices=VARIANTS, default="ME3", help="closed-loop FMU to simulate (default ME3)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG overlays")
    args = parse_args(p, argv)
    if isinstance(args, int):
        return args
    try:
        report = compare_toolchain(args.scenario, args.out, rel_tol=args.tol, abs_tol=args.abs_tol,
                                   variant=args.variant, plots=not args.no_plots)
    except SimulationError as exc:  # the Python run itself failed: the check cannot pass
        if isinstance(exc, Interrupted):
            raise
        print(f"wmr-cosim: toolchain comparison failed: {first_line(exc)}", file=sys.stderr)
        return 1
    for s in report.comparison.signals:
        print(f"{'PASS' if s.passed else 'FAIL'}  {s.name:<8} max|dev| = {s.max_abs_deviation:.3g} "
              f"(tube ±{s.tube_width:.3g}){'' if s.passed else ': ' + s.reason}")
    print(report.summary_line())
    print(f"report: {report.files['markdown']}")
    return 0 if report.passed else 1
