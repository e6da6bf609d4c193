"""``wmr-cosim inspect``: an FMU's variables and the plant kinds it satisfies."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from orchestrate.cli.progress import Feedback, entry_point
from orchestrate.plant.inspect_fmu import format_report, inspect_fmu
from orchestrate.textfile import atomic_write_text


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The ``inspect`` options."""
    p.add_argument("fmu", type=Path, help="plant FMU (or a modelDescription.xml)")
    p.add_argument("--interface", help="interface TOML to check (default: <fmu stem>.toml beside the FMU, else the project's names)")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--write-interface", type=Path, metavar="PATH",
                   help="write the suggested interface TOML to PATH (check it, then pass it to run --interface)")


@entry_point("inspect",
             "Show an FMU's variables and how to map it to a plant kind.", add_arguments)
def cli_inspect(args: argparse.Namespace, feedback: Feedback) -> int:
    """``wmr-cosim inspect FMU [--interface TOML] [--json] [--write-interface PATH]``: 0 usable as some plant
    kind, 1 not, 2 bad input."""
    report = inspect_fmu(args.fmu, args.interface)
    print(json.dumps(report.to_dict(), indent=2) if args.json else format_report(report), end="" if not args.json else "\n")
    if args.write_interface is not None:
        atomic_write_text(args.write_interface, report.toml, named=True)     # the file the user named
        print(f"wrote {args.write_interface} (a suggestion for a {report.best_kind} plant: check every line)",
              file=sys.stderr)
    return 0 if report.satisfied_kinds else 1
