"""``wmr-cosim compare --engines``: one closed loop on the project's master, libcosim and fmpy's SSP runner."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from orchestrate.cli.progress import Feedback, entry_point
from orchestrate.errors import folder_argument
from orchestrate.ssp.export import CONTROLLER_FMU
from orchestrate.studies.engines import SIGNALS, UNITS, compare_engines


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The ``compare --engines`` options."""
    p.add_argument("--engines", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("scenario", nargs="?", type=Path, help="scenario TOML (default: the shipped default scenario)")
    p.add_argument("--plant", type=Path, help="plant FMU, FMI 2 Co-Simulation (default: the scenario's plant as _CS2)")
    p.add_argument("--controller", type=Path,
                   help=f"controller FMU, FMI 2 Co-Simulation (default: the project's fmus/{CONTROLLER_FMU})")
    p.add_argument("--out", type=folder_argument, default=Path("results/engines"),
                   help="report folder (default results/engines)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG overlays")


@entry_point("compare --engines",
             "Export the scenario's closed loop as an SSP and run it on the project's master, "
             "libcosim and fmpy's SSP runner; engines.json, engines.md and overlay plots "
             "(docs/engines.md).", add_arguments, feedback=False)
def cli_compare_engines(args: argparse.Namespace, feedback: Feedback) -> int:
    """``wmr-cosim compare --engines [SCENARIO.toml] ... --out DIR``: 0 inside every tube, 1 not, 2 bad input."""
    report = compare_engines(args.scenario, args.out, plant=args.plant, controller=args.controller,
                             plots=not args.no_plots, progress=lambda m: print(m, file=sys.stderr))
    for e in report.tube:
        worst = max(SIGNALS, key=lambda s: report.checked[e][s] / report.tube[e][s])
        print(f"{'PASS' if all(report.checked[e][s] <= report.tube[e][s] for s in SIGNALS) else 'FAIL'}  {e:<9} "
              f"worst {worst}: {report.checked[e][worst]:.3g} {UNITS[worst]} (tube ±{report.tube[e][worst]:.3g}); "
              f"master with its coupling: {max(report.explained[e].values()):.1g}")
    print(report.summary_line())
    print(f"report: {report.files['markdown']}")
    return 0 if report.passed else 1
