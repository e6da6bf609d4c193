"""``wmr-cosim benchmark-controllers``: the paper's law and the baselines on the same scenarios."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

from orchestrate.errors import ArgumentParser, folder_argument, parse_args, reports_errors
from orchestrate.studies.benchmark_controllers import benchmark_controllers, CONTROLLER_TYPES, load_benchmark_scenarios


@reports_errors
def cli_benchmark_controllers(argv: Sequence[str] | None = None) -> int:
    """``wmr-cosim benchmark-controllers``: 0 done, 2 bad input (one line on stderr)."""

    p = ArgumentParser(prog="wmr-cosim benchmark-controllers",
                                description="Run Dixon's regulator and the baselines on the same scenarios; "
                                            "write benchmark.csv, benchmark.md and overlay plots.")
    p.add_argument("--plant", type=Path, help="kinematic plant FMU (default: the project's fmus/Kinematic_ME3.fmu)")
    p.add_argument("--scenarios", type=Path, help="TOML file with [[scenario]] tables (initial, setpoint, stop_time, step)")
    p.add_argument("--out", type=folder_argument, default=Path("results/benchmark-controllers"), help="output folder")
    p.add_argument("--controllers", help=f"comma-separated subset of {','.join(CONTROLLER_TYPES)}")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    args = parse_args(p, argv)
    if isinstance(args, int):
        return args
    scenarios = load_benchmark_scenarios(args.scenarios) if args.scenarios else None
    controllers = CONTROLLER_TYPES if not args.controllers else tuple(c.strip() for c in args.controllers.split(",") if c.strip())
    table = benchmark_controllers(args.plant, scenarios, args.out, controllers=controllers, plots=not args.no_plots)
    print(table.to_markdown(), end="")
    print(f"table: {table.files['csv']}, {table.files['markdown']}")
    return 0
