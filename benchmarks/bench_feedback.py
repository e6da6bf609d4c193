"""How soon each long command says something (issue 23: every study gives feedback within 2 s).

    .venv/bin/python benchmarks/bench_feedback.py [--out DIR]

Runs each study as a user does, stderr on a pseudo-terminal (so tqdm draws), and prints the wall
time from the start to the first byte on stderr, the command's whole wall time and the machine's
load average (on a shared machine the wall time is several times the CPU time: compare the first
column with the load). The first byte is a bar or a stage line, never the result (that is stdout).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))

from terminal import run_on_terminal  # noqa: E402  (tests/terminal.py: shared with tests/cli/test_feedback.py)

COMMANDS = {
    "build (up to date)": ["build"],
    "run 300 s --loop python": ["run", "--stop-time", "300", "--loop", "python", "--no-plots"],
    "benchmark-controllers": ["benchmark-controllers", "--no-plots"],
    "benchmark-controllers --tune --budget 4": ["benchmark-controllers", "--tune", "--budget", "4", "--no-plots"],
    "motor-analysis": ["motor-analysis", "--no-plots"],
    "sweep --n 20": ["sweep", "--n", "20", "--no-plots"],
    "robustness (2 levels)": ["robustness", "--noise", "1e-4", "1e-3", "--delay", "0", "--seeds", "2", "--no-plots"],
    "compare --toolchain": ["compare", "--toolchain", "--no-plots"],
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, help="output folder of the studies (default: a temporary one)")
    args = ap.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="bench-feedback-"))
    print(f"{'command':<42} {'first stderr [s]':>16} {'total [s]':>10}  rc  load(1 min)")
    for name, argv in COMMANDS.items():
        extra = [] if argv[0] == "build" else ["--out", str(out / name.split()[0])]
        run = run_on_terminal(argv + extra, timeout=600, cwd=REPO)
        first, total, rc = run.first_stderr, run.total, run.rc
        shown = "none" if first is None else f"{first:.2f}"
        print(f"{name:<42} {shown:>16} {total:>10.1f}  {rc:>2}  {os.getloadavg()[0]:.1f}", flush=True)


if __name__ == "__main__":
    main()
