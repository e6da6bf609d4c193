"""Sweep throughput (runs/s) with 1 and 2 worker processes, and the speed-up, measured side by side.

Usage::

    python benchmarks/bench_sweep.py [--n N] [--seed S] [--step H] [--dask] [--inline]

Each configuration runs the same ``N`` Dixon runs (default 100 poses, h = 0.05 s, the
stop time :func:`~orchestrate.studies.benchmark_controllers.default_stop_time` of the default
gains) into its own temporary folder, plots off. Printed per configuration: wall time,
runs/s (wall clock, including the start-up of the spawned processes or of the Dask
cluster), the mean time one run took inside its worker (grows when workers compete for
cores), and the speed-up over one worker process. ``--inline`` adds the in-process
loop (no pool); ``--dask`` adds an embedded Dask LocalCluster of 2 processes. The 1-minute
load average is printed first: other jobs on the machine lower the speed-up. The ``compiled``
configurations run the Dixon regulator's C kernel on the master's native loop (``--compiled``):
the same records, so the ratio to ``processes x1`` is the gain of the native loop in a sweep.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

import numpy as np  # noqa: E402

from orchestrate.studies.sweep import DEFAULT_STEP, sweep  # noqa: E402


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=100, help="runs per configuration (default 100)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--step", type=float, default=DEFAULT_STEP)
    p.add_argument("--dask", action="store_true", help="also an embedded Dask LocalCluster of 2 processes")
    p.add_argument("--inline", action="store_true", help="also the in-process loop (workers=0)")
    args = p.parse_args(argv)
    configs = ([("in-process", dict(workers=0))] if args.inline else []) + [
        ("processes x1", dict(workers=1)), ("processes x2", dict(workers=2)),
        ("x1 compiled", dict(workers=1, compiled=True)), ("x2 compiled", dict(workers=2, compiled=True))]
    if args.dask:
        configs.append(("dask local x2", dict(workers=2, dask_address="local")))
    print(f"{os.cpu_count()} CPUs, load average (1 min) {os.getloadavg()[0]:.2f}; "
          f"{args.n} runs per configuration, step {args.step} s")
    rows = []
    with tempfile.TemporaryDirectory(prefix="wmr-bench-sweep-") as tmp:
        for name, kw in configs:
            t0 = time.perf_counter()
            res = sweep(args.n, args.seed, Path(tmp) / name.replace(" ", "_"), plots=False, step=args.step, **kw)
            wall = time.perf_counter() - t0
            per_run = float(np.mean([r["wall_time_s"] for r in res.runs if "wall_time_s" in r]))
            rows.append((name, wall, args.n / wall, per_run, res.converged_fraction, len(res.failed)))
    base = next(r[2] for r in rows if r[0] == "processes x1")
    print(f"{'configuration':<16} {'wall [s]':>9} {'runs/s':>8} {'s/run in worker':>16} {'speed-up vs x1':>15} "
          f"{'converged':>10} {'failed':>7}")
    for name, wall, rate, per_run, conv, failed in rows:
        print(f"{name:<16} {wall:>9.2f} {rate:>8.2f} {per_run:>16.4f} {rate / base:>15.2f} {100 * conv:>9.1f}% {failed:>7d}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
