"""``wmr-cosim compare-cascades``: the PI current cascade against voltage-level backstepping."""

from __future__ import annotations

import argparse
from pathlib import Path

from orchestrate.cli.progress import Feedback, entry_point
from orchestrate.errors import folder_argument
from orchestrate.studies.headlines import cascade_headline


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The ``compare-cascades`` options."""
    p.add_argument("--stop-time", type=float, dest="stop_time", help="run length [s] (default 30)")
    p.add_argument("--step", type=float, help="communication step [s] (default 1e-3)")
    p.add_argument("--mode", choices=("sampled", "continuous"))
    p.add_argument("--out", type=folder_argument, default=Path("results/cascade-compare"), help="output folder")
    p.add_argument("--table", action="store_true", help="also print the whole table (it is always in comparison.md)")


@entry_point("compare-cascades",
             "PI current cascade vs voltage-level backstepping on MotorDriven: "
             "settling time, peak voltage and current, energy drawn", add_arguments)
def cli_compare_cascades(args: argparse.Namespace, feedback: Feedback) -> int:
    """``wmr-cosim compare-cascades [--stop-time T] [--step H] [--mode M] [--out DIR] [--table]``:
    the PI current cascade against the voltage-level backstepping law on the motor-driven plant
    (default scenario's poses and gains); prints a few lines of conclusions (the whole table with
    ``--table``; it is always in ``comparison.md``). 0 done, 2 bad input (one line on stderr)."""
    kw = {k: v for k, v in vars(args).items() if k in ("stop_time", "step", "mode") and v is not None}
    with feedback.starting("compare-cascades"):      # python-control's import takes seconds
        from orchestrate.studies.cascade_compare import compare_cascades

        report = compare_cascades(kw, args.out)
    table = Path(args.out) / "comparison.md"
    if args.table:
        print(table.read_text(), end="")
    for line in cascade_headline(report["rows"]):
        print(line)
    print(f"table: {table}")
    return 0 if report["rows"] else 2
