"""``wmr-cosim motor-analysis``: linearize the motor-driven plant and design the current loop."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

from orchestrate.cli.progress import add_feedback_arguments, configure, restores_logging
from orchestrate.errors import ArgumentParser, folder_argument, parse_args, reports_errors
from orchestrate.studies.headlines import motor_headline


@reports_errors
@restores_logging
def cli_motor_analysis(argv: Sequence[str] | None = None) -> int:
    """``wmr-cosim motor-analysis [--plant FMU] [--out DIR] ...``: 0 on success, 2 on bad input."""

    p = ArgumentParser(prog="wmr-cosim motor-analysis",
                                description="Linear analysis of the motor-driven plant and design of the PI current loop.")
    p.add_argument("--plant", type=Path, default=None, help="MotorDriven FMU (default: the project's fmus/MotorDriven_ME3.fmu)")
    p.add_argument("--interface", help="interface TOML mapping roles to the FMU's variables")
    p.add_argument("--out", type=folder_argument, default=Path("results/motor-analysis"), help="output folder (default results/motor-analysis)")
    p.add_argument("--bandwidth", type=float, default=300.0, help="closed current-loop bandwidth [rad/s] (default 300)")
    p.add_argument("--phase-margin", type=float, default=60.0, dest="phase_margin", help="minimum phase margin [deg] (default 60)")
    p.add_argument("--outer-bandwidth", type=float, default=1.0, dest="outer_bandwidth",
                   help="bandwidth of the outer (kinematic) loop [rad/s] (default 1)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("--no-fmu-checks", action="store_true", help="skip the closed-loop runs on the FMU")
    add_feedback_arguments(p)
    args = parse_args(p, argv)
    if isinstance(args, int):
        return args
    with configure(args).starting("motor-analysis"):      # python-control's import alone takes ~2.5 s
        from orchestrate.studies.motor_analysis import run_motor_analysis

        rep = run_motor_analysis(args.plant, args.out, interface=args.interface, bandwidth=args.bandwidth,
                                 phase_margin=args.phase_margin, outer_bandwidth=args.outer_bandwidth,
                                 plots=not args.no_plots, fmu_checks=not args.no_fmu_checks)
    d = rep["current_loop"]["continuous"]
    print(f"{args.out}/report.md: Kp = {d['kp']:.4g} V/A, Ki = {d['ki']:.4g} V/(A s), bandwidth {d['bandwidth']:.1f} rad/s, "
          f"PM {d['phase_margin']:.1f} deg")
    for line in motor_headline(rep)[1:]:       # the checks' verdicts (the line above has the design)
        print(line)
    return 0
