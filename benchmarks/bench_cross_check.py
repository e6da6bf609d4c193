"""A local FMI Cross-Check (issue 22): on a tree in the Cross-Check's layout (per FMU a folder with
``<Model>.fmu``, ``<Model>_ref.csv``, ``<Model>_ref.opt`` and ``<Model>_in.csv`` when it has inputs)
built from FMUs this project did not write (the hand-written C FMUs of ``tests/plant/fmus_c``, the
pythonfmu/pythonfmu3 robots) and from the project's own (``fmus/``), run every (FMU, interface type)
pair through

  (a) fmpy's ``simulate_fmu`` (as the Cross-Check's fmpy runner calls it, plus the options file's
      start time, relative tolerance and StepSize as output interval), in this process, and
  (b) ``wmr-cosim simulate FMU --fmi-type T --options-file OPT [--input-file IN] --output-file OUT``
      as a child process (the command a user runs; its whole process is timed),

and, for a like-for-like time, (a) again as a whole ``python -c`` child (the "fmpy process" column)
on the pairs fmpy reproduces,

and check every reference signal of each result with ``fmpy.util.validate_signal`` (no outlier, the
stop time reached). Prints a row per pair and the totals: pairs fmpy reproduces, pairs wmr-cosim
reproduces, their ratio (target >= 95 %, and never fewer than fmpy), and every pair fmpy reproduces
that wmr-cosim does not. The tree, the references and the checks are in ``tests/cross_check_tree.py``.

    .venv/bin/python benchmarks/bench_cross_check.py            # every pair (~3-5 min on the 2-core VM)
    .venv/bin/python benchmarks/bench_cross_check.py --quick    # one or two pairs of each kind (~1 min)
    .venv/bin/python benchmarks/bench_cross_check.py --only diode --keep /tmp/tree   # a subset; keep the tree

Exit code 0; 1 when wmr-cosim misses a pair fmpy reproduces; 2 when the project's FMUs are missing.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(REPO), str(REPO / "tests")]

from cross_check_tree import (REFERENCE_KINDS, Run, cases, check, fmpy_process_wall, run_fmpy,  # noqa: E402
                              run_wmr_cosim, without_event_rows, write_tree)

TARGET = 0.95


def _cell(verdict, wall: float) -> str:
    return f"{'pass' if verdict.passed else 'FAIL'} {wall:6.2f} s"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true", help="only the pairs marked quick (one or two of each kind)")
    p.add_argument("--only", metavar="TEXT", help="only the pairs whose label contains TEXT")
    p.add_argument("--fmus", type=Path, default=REPO / "fmus", help="the project's built FMUs (default: fmus/)")
    p.add_argument("--keep", type=Path, metavar="DIR", help="write the tree and the results into DIR (must not exist)")
    args = p.parse_args(argv)
    selected = [c for c in cases(args.fmus) if (not args.quick or c.quick) and (not args.only or args.only in c.label)]
    missing = [c.source for c in selected if c.source is not None and not c.source.is_file()]
    if missing:
        print(f"the project's FMUs are missing (run `.venv/bin/wmr-cosim build`): {missing[0]} ...")
        return 2
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), *filter(None, [os.environ.get("PYTHONPATH")])]))
    with tempfile.TemporaryDirectory(prefix="cross-check-") as tmp:
        base = args.keep if args.keep is not None else Path(tmp)
        t0 = time.perf_counter()
        pairs = write_tree(base / "fmus", selected, Path(tmp) / "scratch")
        print(f"tree: {len(pairs)} pairs under {base / 'fmus'} (written in {time.perf_counter() - t0:.1f} s, "
              f"references included)\n")
        print(f"{'pair':<34} {'reference':<10} {'fmpy':<14} {'wmr-cosim':<14} {'fmpy process':<13} why")
        both = fmpy_only = wmr_only = fmpy_after_events = 0
        wall_fmpy = wall_wmr = wall_fmpy_process = 0.0
        process_failed = 0
        lost, event_rows = [], []
        sum_both_wmr = 0.0
        for pair in pairs:
            a = run_fmpy(pair)
            va = check(pair, a)
            b = run_wmr_cosim(pair, base / "results", env)
            vb = check(pair, b)
            wall_fmpy, wall_wmr = wall_fmpy + a.wall, wall_wmr + b.wall
            process = fmpy_process_wall(pair) if va.passed else None
            if process is not None and vb.passed:
                wall_fmpy_process += process
            process_failed += process is None and va.passed
            if a.columns is not None and not va.passed:
                # fmpy records each event as two rows (before, after); the values before may be a
                # peak narrower than the band's resampling (a measurement artefact, not an error)
                vc = check(pair, Run(without_event_rows(a.columns)))
                if vc.passed:
                    event_rows.append(pair.label)
            fmpy_after_events += va.passed or (a.columns is not None and pair.label in event_rows)
            why = "; ".join(f"{who}: {v.why}" for who, v in (("fmpy", va), ("wmr-cosim", vb)) if not v.passed)
            print(f"{pair.label:<34} {pair.ref_kind:<10} {_cell(va, a.wall):<14} {_cell(vb, b.wall):<14} {f'{process:6.2f} s' if process is not None else '-':<13} {why}",
                  flush=True)
            both += va.passed and vb.passed
            sum_both_wmr += b.wall if va.passed and vb.passed and process is not None else 0.0
            fmpy_only += va.passed and not vb.passed
            wmr_only += vb.passed and not va.passed
            if va.passed and not vb.passed:
                lost.append(f"{pair.label}: {vb.why}")
        n_fmpy, n_wmr = both + fmpy_only, both + wmr_only
        print(f"\n{len(pairs)} pairs; fmpy reproduces {n_fmpy}, wmr-cosim reproduces {n_wmr} "
              f"({n_wmr}/{n_fmpy} = {n_wmr / n_fmpy:.1%} of fmpy's" if n_fmpy else "(fmpy reproduces none", end="")
        print(f"; target >= {TARGET:.0%} and never fewer than fmpy); of fmpy's, wmr-cosim reproduces {both} "
              f"({both / max(n_fmpy, 1):.1%}); wmr-cosim alone: {wmr_only}")
        for line in lost:
            print(f"  fmpy reproduces, wmr-cosim does not: {line}")
        print(f"fmpy with its event rows' values before each event dropped (the values after kept) reproduces "
              f"{fmpy_after_events}" + (f" (passes then: {', '.join(event_rows)})" if event_rows else ""))
        print(f"wall time, all pairs: fmpy {wall_fmpy:.1f} s (simulate_fmu in this process), wmr-cosim {wall_wmr:.1f} s "
              f"(whole processes)")
        print(f"wall time of whole processes, the pairs both reproduce: fmpy (python -c simulate_fmu) "
              f"{wall_fmpy_process:.1f} s, wmr-cosim {sum_both_wmr:.1f} s"
              + (f"; {process_failed} fmpy child(ren) failed" if process_failed else ""))
        print("\nreferences: " + "; ".join(f"{k} = {v}" for k, v in REFERENCE_KINDS.items()))
        print("times: fmpy = the simulate_fmu call in this process; wmr-cosim = its whole child process "
              "(interpreter start and imports included)")
        return 1 if lost else 0


if __name__ == "__main__":
    sys.exit(main())
