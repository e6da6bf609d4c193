"""What the user waits for, end to end (issue 15): the whole ``wmr-cosim run`` command, the writer,
sweeps and peak memory.

    .venv/bin/python benchmarks/bench_end_to_end.py [--quick] [SECTION ...]      # sections 1-4, default all

Prints, in one run:

1. the per-row cost of the whole ``run`` command -- the slope of wall time between two horizons
   (``--step 0.001``), so start-up (imports, FMU extraction, a gcc build) cancels -- for the Python
   loop, the native loop (``--compiled``, CS3 plant) and the compiled engine, each without and
   with plots; and the per-step cost of the native loop itself (``simulate`` in-process, no sink);
2. the writer's per-row cost on the default run's rows: today's C formatter, the ``repr``-per-value
   writer it replaced, and ``ndarray.tofile`` (the limit: raw bytes, no formatting);
3. sweep runs/s (``--compiled``, h = 0.05 s, in one process so the figure is per core): a plant opened
   for every run (before) against the per-worker plant with its instance reset (after);
4. peak memory (max RSS of the child process) of ``run --compiled --no-plots`` against the stop time.

Targets of the issue (benchmarks, not timed tests): (1) end-to-end slope without plots <= 3x the
native loop's per-step cost; with plots, a 500 s run at 1 kHz <= 2.5x the same without plots; the
compiled engine's slope >= 8x cheaper than the Python loop's; (3) >= 3x the runs/s; (4) flat.
"""

from __future__ import annotations

import csv
import io
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from orchestrate.results.csvfile import native_formatter, read_csv  # noqa: E402

QUICK = "--quick" in sys.argv
CLI = [sys.executable, "-m", "orchestrate.cli", "run", "--quiet"]
LOOPS = {
    "python loop": ["--loop", "python"],
    "native loop": ["--compiled", "--plant", "Kinematic_CS3.fmu"],
    "compiled engine": ["--engine", "compiled"],
}


def run_child(args: list[str]) -> tuple[float, int]:
    """Wall time (s) and peak RSS (kB) of one ``wmr-cosim run`` in a child process."""
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        proc = subprocess.Popen([*CLI, *args, "--out", tmp], cwd=REPO, stdout=subprocess.DEVNULL)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t0
        if os.waitstatus_to_exitcode(status) != 0:
            raise SystemExit(f"run {' '.join(args)} failed")
        return wall, usage.ru_maxrss


def slope(args: list[str], t1: float, t2: float, step: float = 0.001) -> float:
    """Seconds per row of the whole command between horizons t1 and t2 (best of 2 at each)."""
    w1 = min(run_child([*args, "--stop-time", str(t1), "--step", str(step)])[0] for _ in range(2))
    w2 = min(run_child([*args, "--stop-time", str(t2), "--step", str(step)])[0] for _ in range(2))
    return (w2 - w1) / ((t2 - t1) / step)


def native_loop_per_step() -> float:
    from orchestrate.controllers.dixon.compiled import CompiledDixonRegulator
    from orchestrate.controllers.dixon.gains import DixonGains
    from orchestrate.cosim.master import simulate
    from orchestrate.plant.adapter import open_plant

    path = REPO / "fmus" / "Kinematic_CS3.fmu"
    runs = {}
    for t in (10.0, 60.0):
        plant = open_plant(path)
        t0 = time.perf_counter()
        simulate(plant, CompiledDixonRegulator(DixonGains()), stop_time=t, step=0.001, initial_pose=(-1, -1, 1.57),
                 loop="native")
        runs[t] = time.perf_counter() - t0
    return (runs[60.0] - runs[10.0]) / 50_000


def section_1() -> None:
    print("1. whole `run` command, per row (slope between two horizons, --step 0.001)")
    t1, t2 = (5, 20) if QUICK else (10, 60)
    per = {}
    for name, args in LOOPS.items():
        for plots in (False, True):
            s = slope(args + ([] if plots else ["--no-plots"]), t1, t2)
            per[name, plots] = s
            print(f"   {name:16s} {'with' if plots else 'without':7s} plots: {s * 1e6:7.2f} us/row")
    nat = native_loop_per_step()
    print(f"   native loop itself (simulate, no sink): {nat * 1e6:.2f} us/step")
    print(f"   -> end-to-end native / native loop = {per['native loop', False] / nat:.2f} (target <= 3)")
    print(f"   -> python loop / compiled engine slope = {per['python loop', False] / per['compiled engine', False]:.1f} "
          "(target >= 8)")
    horizon = 100 if QUICK else 500
    w0 = w1 = float("inf")
    for _ in range(3):          # best of 3, the two alternating (a shared machine's load falls on both)
        w0 = min(w0, run_child([*LOOPS["native loop"], "--stop-time", str(horizon), "--step", "0.001", "--no-plots"])[0])
        w1 = min(w1, run_child([*LOOPS["native loop"], "--stop-time", str(horizon), "--step", "0.001"])[0])
    print(f"   {horizon} s at 1 kHz, native loop: {w0:.2f} s without plots, {w1:.2f} s with plots "
          f"(ratio {w1 / w0:.2f}, target <= 2.5; best of 3 each)")


def section_2() -> None:
    print("2. writer, per row of the default run (13 columns)")
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([*CLI, "--no-plots", "--out", tmp], cwd=REPO, check=True)
        _, rows = read_csv(Path(tmp) / "result.csv")
    rows = np.tile(rows, (10, 1))

    def old(d):
        f = io.StringIO()
        w = csv.writer(f)
        for row in d:
            w.writerow([repr(float(v)) for v in row])
        return f.getvalue()

    fmt = native_formatter().format_rows
    with tempfile.TemporaryDirectory() as tmp:
        cases = {"C formatter (now)": fmt, "repr per value (before)": old,
                 "ndarray.tofile (limit)": lambda d: d.tofile(os.path.join(tmp, "x.bin"))}
        cost = {}
        for name, f in cases.items():
            cost[name] = min(_timed(f, rows) for _ in range(3)) / len(rows)
            print(f"   {name:24s} {cost[name] * 1e6:7.3f} us/row")
    print(f"   -> {cost['repr per value (before)'] / cost['C formatter (now)']:.1f}x faster (target >= 20)")


def _timed(f, arg) -> float:
    t0 = time.perf_counter()
    f(arg)
    return time.perf_counter() - t0


def section_3() -> None:
    from orchestrate.studies import sweep as sw

    n = 60 if QUICK else 300
    plant = REPO / "fmus" / "Kinematic_ME3.fmu"
    tasks = sw.make_tasks(n, 0, plant=plant, compiled=True, step=0.05)
    print(f"3. sweep --compiled, h = 0.05 s, {n} runs in one process")
    orig = sw.worker_plant
    sw.worker_plant = lambda path: sw.open_plant(path)        # before: a plant opened for every run
    t0 = time.perf_counter()
    for t in tasks:
        sw.run_task(t)
    before = n / (time.perf_counter() - t0)
    sw.worker_plant = orig
    sw.run_task(tasks[0])                                     # the worker's first run opens the plant
    t0 = time.perf_counter()
    for t in tasks:
        sw.run_task(t)
    after = n / (time.perf_counter() - t0)
    print(f"   fresh plant per run: {before:6.1f} runs/s; reused plant, instance reset: {after:6.1f} runs/s "
          f"({after / before:.2f}x, target >= 3x)")


def section_4() -> None:
    print("4. peak memory of `run --compiled --no-plots` (h = 0.01 s)")
    for t in ((100, 1000, 10000) if QUICK else (100, 1000, 10000, 100000)):
        wall, rss = run_child([*LOOPS["native loop"], "--stop-time", str(t), "--step", "0.01", "--no-plots"])
        print(f"   stop time {t:>7} s ({int(t / 0.01) + 1:>9} rows): {rss / 1024:7.1f} MB peak, {wall:6.2f} s")


if __name__ == "__main__":
    chosen = [a for a in sys.argv[1:] if a.isdigit()] or ["2", "3", "4", "1"]
    for number in chosen:
        {"1": section_1, "2": section_2, "3": section_3, "4": section_4}[number]()
