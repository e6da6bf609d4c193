"""``wmr-cosim motor-analysis``: linearize the motor-driven plant and design the current loop."""

from __future__ import annotations

import argparse
from pathlib import Path

from orchestrate.cli.progress import Feedback, entry_point
from orchestrate.errors import folder_argument
from orchestrate.studies.headlines import motor_headline


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The ``motor-analysis`` options."""
    p.add_argument("--plant", type=Path, default=None, help="MotorDriven FMU (default: the project's fmus/MotorDriven_ME3.fmu)")
    p.add_argument("--interface", help="interface TOML mapping roles to the FMU's variables")
    p.add_argument("--out", type=folder_argument, default=Path("results/motor-analysis"), help="output folder (default results/motor-analysis)")
    p.add_argument("--bandwidth", type=float, default=300.0, help="closed current-loop bandwidth [rad/s] (default 300)")
    p.add_argument("--phase-margin", type=float, default=60.0, dest="phase_margin", help="minimum phase margin [deg] (default 60)")
    p.add_argument("--outer-bandwidth", type=float, default=1.0, dest="outer_bandwidth",
                   help="bandwidth of the outer (kinematic) loop [rad/s] (default 1)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("--no-fmu-checks", action="store_true", help="skip the closed-loop runs on the FMU")


@entry_point("motor-analysis", "Linear analysis of the motor-driven plant and design of the PI current loop.",
             add_arguments)
def cli_motor_analysis(args: argparse.Namespace, feedback: Feedback) -> int:
    """``wmr-cosim motor-analysis [--plant FMU] [--out DIR] ...``: 0 on success, 2 on bad input."""
    with feedback.starting("motor-analysis"):      # python-control's import alone takes ~2.5 s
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
