"""``wmr-cosim export-ssp``: the scenario's closed loop (plant FMU + controller FMU) as an SSP 1.0 archive."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Sequence

from orchestrate.errors import ArgumentParser, parse_args, reports_errors
from orchestrate.ssp.export import CONTROLLER_FMU, export_ssp


@reports_errors
def cli_export_ssp(argv: Sequence[str] | None = None) -> int:
    """``wmr-cosim export-ssp [SCENARIO.toml] [--plant FMU] [--controller FMU] --out LOOP.ssp``.

    0: written; 2: bad input (one line)."""
    p = ArgumentParser(prog="wmr-cosim export-ssp",
                       description="Write the scenario's closed loop as an SSP 1.0 archive: the plant FMU, the "
                                   "controller FMU, their connections with units, the scenario's parameter "
                                   "values (.ssv) and its default experiment (docs/engines.md).")
    p.add_argument("scenario", nargs="?", type=Path, help="scenario TOML (default: the shipped default scenario)")
    p.add_argument("--plant", type=Path, help="plant FMU, FMI 2 Co-Simulation for the engines "
                                              "(default: the scenario's plant as its _CS2 variant)")
    p.add_argument("--controller", type=Path,
                   help=f"controller FMU (default: the project's fmus/{CONTROLLER_FMU}, built on first use)")
    p.add_argument("--out", type=Path, required=True,
                   help="the archive to create, *.ssp (an existing file is not replaced)")
    args = parse_args(p, list(sys.argv[1:] if argv is None else argv))
    if isinstance(args, int):
        return args
    path = export_ssp(args.scenario, args.out, plant=args.plant, controller=args.controller)
    print(f"SSP: {path}")
    return 0
