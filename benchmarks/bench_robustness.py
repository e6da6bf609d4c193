"""Wall time of the whole ``wmr-cosim robustness`` command on the issue's 3 x 3 grid with 4 seeds (target < 60 s).

Usage::

    python benchmarks/bench_robustness.py [--reps N] [--controller TYPE ...]

Runs ``wmr-cosim robustness --noise 1e-4 1e-3 1e-2 --delay 0 0.01 0.05 --seeds 4`` (36 runs of the
default scenario, 60 s at h = 0.01 s, on 2 worker processes) as a subprocess into a temporary folder,
``--reps`` times, and prints the 1-minute load average before each repetition (other jobs on the
2-core machine lengthen the wall time), the wall time of the command (start-up, spawned workers, the
files and the plots included) and the CPU time of the command and its workers.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
GRID = ["--noise", "1e-4", "1e-3", "1e-2", "--delay", "0", "0.01", "0.05", "--seeds", "4"]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--reps", type=int, default=2)
    p.add_argument("--controller", action="append", help="laws (default dixon)")
    args = p.parse_args(argv)
    exe = str(REPO / ".venv" / "bin" / "wmr-cosim")
    laws = [a for c in (args.controller or []) for a in ("--controller", c)]
    for rep in range(args.reps):
        with tempfile.TemporaryDirectory() as tmp:
            load = os.getloadavg()[0]
            cpu0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            proc = subprocess.run([exe, "robustness", *GRID, *laws, "--out", tmp], capture_output=True, text=True)
            wall = time.perf_counter() - t0
            cpu1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            if proc.returncode != 0:
                print(proc.stderr, file=sys.stderr)
                return 1
            cpu = (cpu1.ru_utime - cpu0.ru_utime) + (cpu1.ru_stime - cpu0.ru_stime)
            print(f"rep {rep}: load {load:.1f}, wall {wall:.1f} s (target < 60 s), CPU {cpu:.1f} s; "
                  f"{proc.stdout.strip().splitlines()[-1][:120]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
