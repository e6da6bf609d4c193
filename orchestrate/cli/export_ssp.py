"""``wmr-cosim export-ssp``: the scenario's closed loop (plant FMU + controller FMU) as an SSP 1.0 archive."""

from __future__ import annotations

import argparse
from pathlib import Path

from orchestrate.cli.progress import Feedback, entry_point
from orchestrate.ssp.export import CONTROLLER_FMU, export_ssp


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The ``export-ssp`` options."""
    p.add_argument("scenario", nargs="?", type=Path, help="scenario TOML (default: the shipped default scenario)")
    p.add_argument("--plant", type=Path, help="plant FMU, FMI 2 Co-Simulation for the engines "
                                              "(default: the scenario's plant as its _CS2 variant)")
    p.add_argument("--controller", type=Path,
                   help=f"controller FMU (default: the project's fmus/{CONTROLLER_FMU}, built on first use)")
    p.add_argument("--out", type=Path, required=True,
                   help="the archive to create, *.ssp (an existing file is not replaced)")


@entry_point("export-ssp",
             "Write the scenario's closed loop as an SSP 1.0 archive: the plant FMU, the "
             "controller FMU, their connections with units, the scenario's parameter "
             "values (.ssv) and its default experiment (docs/engines.md).", add_arguments, feedback=False)
def cli_export_ssp(args: argparse.Namespace, feedback: Feedback) -> int:
    """``wmr-cosim export-ssp [SCENARIO.toml] [--plant FMU] [--controller FMU] --out LOOP.ssp``.

    0: written; 2: bad input (one line)."""
    path = export_ssp(args.scenario, args.out, plant=args.plant, controller=args.controller)
    print(f"SSP: {path}")
    return 0
