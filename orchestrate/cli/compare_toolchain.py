"""``wmr-cosim compare --toolchain``: the Python co-simulation against the Modelica closed loop, or
``--toolchain <compiler>``: the project's FMUs against an independent Modelica compiler."""

from __future__ import annotations

import argparse
import functools
import sys
from pathlib import Path
from typing import Sequence

from orchestrate.cli.progress import Feedback, entry_point
from orchestrate.cosim.master import SimulationError
from orchestrate.errors import Interrupted, first_line, folder_argument, reports_errors, UsageError
from orchestrate.scenario.closed_loop import VARIANTS
from orchestrate.studies.toolchain import compare_toolchain, DEFAULT_ABS_TOL, DEFAULT_REL_TOL
from orchestrate.studies import compiler_compare as cc
from orchestrate.studies.headlines import compare_headline
from orchestrate.studies.toolchains import BACKENDS


def _compiler_named(argv: Sequence[str]) -> str | None:
    """The compiler ``--toolchain NAME`` / ``--toolchain=NAME`` names, or None (the closed-loop check).

    A value after ``--toolchain`` that is not a scenario file (``*.toml`` or an existing file)
    names a compiler; an unknown name is bad input rather than a missing scenario."""
    argv = list(argv)
    for i, a in enumerate(argv):
        if a.startswith("--toolchain="):
            value = a.split("=", 1)[1]
        elif a == "--toolchain" and i + 1 < len(argv) and not argv[i + 1].startswith("-"):
            value = argv[i + 1]
        else:
            continue
        if value in BACKENDS:
            return value
        if value.endswith(".toml") or Path(value).exists():
            return None
        raise UsageError(f"unknown compiler '{value}' after --toolchain (known: {', '.join(BACKENDS)}; "
                         f"or give a scenario .toml)")
    return None


@reports_errors
def cli_compare_toolchain(argv: Sequence[str] | None = None) -> int:
    """``wmr-cosim compare --toolchain [COMPILER|SCENARIO] ...``: 0 every signal inside the tube, 1 not, 2 bad input."""
    argv = list(sys.argv[1:] if argv is None else argv)
    compiler = _compiler_named(argv)
    if compiler is not None:
        return _compiler_entry(compiler)(argv)
    return _closed_loop_check(argv)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The ``compare --toolchain [SCENARIO]`` options (the closed-loop check)."""
    p.add_argument("--toolchain", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("scenario", nargs="?", type=Path, help="scenario TOML (default: the shipped default scenario)")
    p.add_argument("--out", type=folder_argument, default=Path("results/toolchain"), help="report folder (default results/toolchain)")
    p.add_argument("--tol", type=float, default=DEFAULT_REL_TOL,
                   help=f"rel_tol: tube half-width / range of the reference signal (default {DEFAULT_REL_TOL:g})")
    p.add_argument("--abs-tol", type=float, default=DEFAULT_ABS_TOL, dest="abs_tol",
                   help=f"smallest tube half-width (default {DEFAULT_ABS_TOL:g})")
    p.add_argument("--variant", choices=VARIANTS, default="ME3", help="closed-loop FMU to simulate (default ME3)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG overlays")


@entry_point("compare --toolchain",
             "Run a scenario in the Python co-simulation and as the Modelica closed-loop FMU "
             "(WMR.Examples.KinematicClosedLoop) and check every signal inside a tube.", add_arguments)
def _closed_loop_check(args: argparse.Namespace, feedback: Feedback) -> int:
    """``wmr-cosim compare --toolchain [SCENARIO] ...``: 0 every signal inside the tube, 1 not, 2 bad input."""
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
    if worst := compare_headline(report.comparison):
        print(worst)
    print(f"report: {report.files['markdown']}")
    return 0 if report.passed else 1


def _compiler_arguments(p: argparse.ArgumentParser, compiler: str) -> None:
    """The ``compare --toolchain COMPILER`` options."""
    p.add_argument("--toolchain", help=argparse.SUPPRESS)
    p.add_argument("--library", type=Path, help="a Modelica package folder (package.mo) or a single .mo file "
                                                "(default: the project's modelica/WMR)")
    p.add_argument("--model", action="append", help="full Modelica name of a model to check; repeatable "
                                                    "(default: every WMR model; required with --library)")
    p.add_argument("--stop-time", type=float, default=cc.DEFAULT_STOP_TIME, dest="stop_time",
                   help=f"simulated time, s (default {cc.DEFAULT_STOP_TIME:g})")
    p.add_argument("--step", type=float, default=cc.DEFAULT_STEP, help=f"grid step, s (default {cc.DEFAULT_STEP:g})")
    p.add_argument("--tol", type=float, default=cc.ME_REL_TOL,
                   help=f"rel_tol of the ME comparison, tube half-width / signal range (default {cc.ME_REL_TOL:g})")
    p.add_argument("--cs-tol", type=float, default=cc.CS_REL_TOL, dest="cs_tol",
                   help=f"rel_tol of the CS comparison (the FMU's error-controlled doStep; default {cc.CS_REL_TOL:g})")
    p.add_argument("--out", type=folder_argument, default=Path(f"results/toolchain-{compiler}"),
                   help=f"report folder (default results/toolchain-{compiler})")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG overlays")
    p.set_defaults(compiler=compiler)


def _compiler_entry(compiler: str):
    """The entry point of ``wmr-cosim compare --toolchain COMPILER [--library DIR --model NAME ...] ...``
    (its ``prog``, description and default ``--out`` name the compiler)."""
    return entry_point(f"compare --toolchain {compiler}",
                       f"Simulate every WMR model (or the given models of your library) with {compiler} from the "
                       f"same Modelica source and check the project's ME3 and CS3 FMUs against it inside a tube.",
                       functools.partial(_compiler_arguments, compiler=compiler))(_compiler_check)


def _compiler_check(args: argparse.Namespace, feedback: Feedback) -> int:
    """The project's FMUs against the compiler ``args.compiler``: 0 every model agrees, 1 not, 2 bad input."""
    report = cc.compare_with_compiler(args.compiler, library=args.library, models=args.model, stop_time=args.stop_time,
                                      step=args.step, out_dir=args.out, me_rel_tol=args.tol, cs_rel_tol=args.cs_tol,
                                      plots=not args.no_plots, progress=feedback.say)
    for name, v in report.models.items():
        print(f"{'PASS' if v.passed else 'FAIL'}  {name:<36} max rel. deviation {v.max_rel_deviation:.3g}")
    print(report.summary_line())
    print(f"report: {report.files['markdown']}")
    return 0 if report.passed else 1
