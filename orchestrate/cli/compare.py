"""``wmr-cosim compare``: a result against a cross-check CSV or MAT v4 reference."""

from __future__ import annotations

import argparse
from pathlib import Path

from orchestrate.cli.progress import Feedback, entry_point
from orchestrate.errors import folder_argument
from orchestrate.results.compare import (interface_mapping, load_result, parse_signals, compare_signals, CompareError,
                                        DEFAULT_ABS_TOL, DEFAULT_REL_TOL, DEFAULT_TIME_TOL, FMPY_REL_TOL, FMPY_TIME_TOL,
                                        RULES, write_report)
from orchestrate.results.reference_io import read_reference
from orchestrate.studies.headlines import compare_headline


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The ``compare`` options."""
    p.add_argument("result", type=Path, help="result.csv written by wmr-cosim run (or a .csv/.mat reference-format file)")
    p.add_argument("reference", type=Path, help="reference: FMI cross-check CSV or Dymola/OpenModelica .mat")
    p.add_argument("--signals", help="comma-separated names, or result=reference pairs (default: all shared names)")
    p.add_argument("--interface", help="interface TOML: compare each role against its FMU variable, converting units")
    p.add_argument("--rule", choices=RULES, default="tube",
                   help="tube: the project's tube (default); fmpy: fmpy.util.validate_signal's band, the FMI "
                        "cross-check's rule (resampled on 1000 points; NaN and a short result fail)")
    p.add_argument("--tol", type=float, help=f"rel_tol, tube half-width / reference range (default {DEFAULT_REL_TOL:g}; "
                                             f"fmpy: its dy, default {FMPY_REL_TOL:g})")
    p.add_argument("--abs-tol", type=float, dest="abs_tol",
                   help=f"smallest tube half-width (default {DEFAULT_ABS_TOL:g}; not with --rule fmpy)")
    p.add_argument("--time-tol", type=float, dest="time_tol",
                   help=f"horizontal half-width / time span (default {DEFAULT_TIME_TOL:g}; fmpy: dx = 2 time_tol 1000 "
                        f"samples, default {FMPY_TIME_TOL:g})")
    p.add_argument("--out", type=folder_argument, help="write compare.md, compare.json and plots here")
    p.add_argument("--no-plots", action="store_true", help="with --out: skip the PNG plots")


@entry_point("compare", "Check a result against a reference (cross-check CSV or MAT v4) inside a tube.", add_arguments)
def cli_compare(args: argparse.Namespace, feedback: Feedback) -> int:
    """``wmr-cosim compare RESULT REFERENCE ...``: 0 all signals pass, 1 some fail, 2 bad input."""
    fmpy = args.rule == "fmpy"
    if fmpy and args.abs_tol is not None:
        raise CompareError("--abs-tol applies to --rule tube only (fmpy's band has no smallest half-width)")
    rel_tol = args.tol if args.tol is not None else (FMPY_REL_TOL if fmpy else DEFAULT_REL_TOL)
    time_tol = args.time_tol if args.time_tol is not None else (FMPY_TIME_TOL if fmpy else DEFAULT_TIME_TOL)
    abs_tol = DEFAULT_ABS_TOL if args.abs_tol is None else args.abs_tol
    t, values = load_result(args.result)
    ref = read_reference(args.reference)
    signals = parse_signals(args.signals)
    scale = None
    if args.interface:
        mapping, scale = interface_mapping(args.interface, ref.signals)
        if signals is None:
            signals = {r: n for r, n in mapping.items() if r in values}
        elif isinstance(signals, list):
            signals = {r: mapping.get(r, r) for r in signals}
    report = compare_signals(t, values, ref.time, ref.signals, signals, rel_tol, abs_tol, time_tol, ref_scale=scale,
                             result_source=str(args.result), reference_source=str(args.reference), rule=args.rule)
    for s in report.signals:
        print(f"{'PASS' if s.passed else 'FAIL'}  {s.name:<16} vs {s.reference_name:<20} max|dev| = "
              f"{s.max_abs_deviation:.3g} (tube ±{s.tube_width:.3g}){'' if s.passed else ': ' + s.reason}")
    print(report.summary_line())
    if worst := compare_headline(report):
        print(worst)
    if args.out:
        files = write_report(report, args.out, plots=not args.no_plots)
        print(f"report: {files['markdown']}")
    return 0 if report.passed else 1
