"""What running the simulation in a child process costs per step (issue 26, orchestrate.cosim.isolated).

Usage::

    python benchmarks/bench_isolated.py [--reps N] [--stop-time T]

The scenario of ``bench_cosim.py`` (Dixon regulator with ``DixonGains()``, pose (-1, -1, pi/2) -> origin,
h = 1 ms, RK4), each line in microseconds per step, best of ``--reps``, the in-process and the isolated
runs of a line interleaved so that load from other processes hits both alike. Each run streams into a sink of 4096-row chunks (as ``wmr-cosim run`` into
its result store) that only counts the rows, so the lines are the simulation and the hand-over:

* ``simulate`` -- in this process (``orchestrate.cosim.master.simulate``, ``keep=False``);
* ``simulate_isolated`` -- the same in a forked child (``orchestrate.cosim.isolated``): a ``fork``
  per run, the row count kept in shared memory row by row, the chunks through a pipe.

for the native loop (CompiledDixonRegulator, ``loop="native"``) and the Python loop (DixonRegulator)
on Kinematic_CS3 and Kinematic_ME3, in wall time and in CPU time (this process and the child, from
``getrusage``: less sensitive to other processes' load than wall time). Per step is the slope between a run of ``--stop-time``/10 and one
of ``--stop-time`` seconds, so the fixed costs (instantiation; the fork) cancel; the isolated run's
fixed cost over the in-process one is printed last. Every isolated record is checked equal, bit for
bit, to the in-process one (exit code 1 if not).

Then the two commands end to end, in wall time, best of ``--reps``, ``isolate=False`` and ``True``
interleaved (the commands always isolate; the library call chooses):

* ``run`` -- :func:`~orchestrate.scenario.run.run_scenario` of the default scenario (what ``wmr-cosim
  run --no-plots --quiet`` runs: Kinematic_ME3, CVode, 20 s at 10 ms) into a temporary folder, the
  result store writing ``result.csv`` and ``summary.json``;
* ``simulate`` -- :func:`~orchestrate.cosim.open_loop.simulate_fmu` of Kinematic_ME3 (what ``wmr-cosim
  simulate fmus/Kinematic_ME3.fmu`` runs before it writes its CSV; CVode, the FMU's experiment).

``--end-to-end`` prints only these two lines.
"""

from __future__ import annotations

import argparse
import math
import resource
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from orchestrate.controllers.dixon.compiled import CompiledDixonRegulator  # noqa: E402
from orchestrate.controllers.dixon.gains import DixonGains  # noqa: E402
from orchestrate.controllers.dixon.regulator import DixonRegulator  # noqa: E402
from orchestrate.cosim.isolated import simulate_isolated  # noqa: E402
from orchestrate.cosim.master import simulate  # noqa: E402
from orchestrate.cosim.open_loop import simulate_fmu  # noqa: E402
from orchestrate.scenario.run import run_scenario  # noqa: E402
from orchestrate.scenario.scenario import default_scenario  # noqa: E402
from orchestrate.plant.adapter import open_plant  # noqa: E402

FMUS = REPO / "fmus"
H = 1e-3
POSE0 = (-1.0, -1.0, math.pi / 2)
SETPOINT = (0.0, 0.0, 0.0)


class CountingSink:
    """A sink that keeps the last row and counts (what the record costs without the CSV)."""

    chunk_rows = 4096

    def __init__(self):
        self.rows, self.last = 0, None

    def start(self, names, meta, expected_rows):
        self.rows = 0

    def write(self, rows):
        self.rows += len(rows)
        self.last = np.array(rows[-1])


def cpu_time() -> float:
    """CPU seconds of this process and of its children that have ended (the isolated run's child)."""
    me, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + children.ru_utime + children.ru_stime


def one_run(run, variant: str, native: bool, stop: float) -> tuple[tuple[float, float], CountingSink]:
    """``((wall s, CPU s), sink)`` of one run."""
    plant = open_plant(FMUS / f"Kinematic_{variant}.fmu")
    ctrl = CompiledDixonRegulator(DixonGains(), SETPOINT, sample_time=H) if native else DixonRegulator(DixonGains(), SETPOINT)
    sink = CountingSink()
    t0, c0 = time.perf_counter(), cpu_time()
    run(plant, ctrl, stop_time=stop, step=H, initial_pose=POSE0, solver="rk4", loop="native" if native else "python",
        sink=sink, keep=False)
    took = (time.perf_counter() - t0, cpu_time() - c0)
    plant.release()
    return took, sink


def end_to_end(reps: int) -> bool:
    """Print the wall time of the default ``run`` and of a ``simulate``, in this process and isolated;
    whether the isolated records equal the in-process ones bit for bit."""
    def run_default(isolate: bool, folder: Path) -> tuple[bytes, int]:
        out = folder / f"out-{isolate}"
        res = run_scenario(default_scenario().with_overrides(out=str(out)), progress=False, plots=False,
                           keep=False, isolate=isolate)
        return (out / "result.csv").read_bytes(), res.summary()["rows"]

    def simulate_me3(isolate: bool, folder: Path) -> tuple[bytes, int]:
        res = simulate_fmu(FMUS / "Kinematic_ME3.fmu", isolate=isolate)
        return res.data.tobytes(), len(res)
    ok = True
    print(f"{'end to end, wall ms (best of ' + str(reps) + ')':52s} {'in-process':>16s} {'isolated':>9s} {'diff':>8s}")
    with tempfile.TemporaryDirectory() as tmp:
        for name, call in (("run (default scenario, CVode, result store)", run_default),
                           ("simulate Kinematic_ME3.fmu (CVode)", simulate_me3)):
            best, last = {False: math.inf, True: math.inf}, {}
            for _ in range(reps):
                for isolate in (False, True):
                    t0 = time.perf_counter()
                    last[isolate] = call(isolate, Path(tmp))
                    best[isolate] = min(best[isolate], time.perf_counter() - t0)
            same = last[False] == last[True]        # result.csv's bytes / the record's bytes, and the rows
            ok &= same
            print(f"{name:52s} {best[False] * 1e3:16.1f} {best[True] * 1e3:9.1f} "
                  f"{(best[True] - best[False]) * 1e3:+8.1f}  ({last[True][1]} rows)"
                  f"{'' if same else '   RECORDS DIFFER'}")
    return ok


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--reps", type=int, default=5)
    p.add_argument("--stop-time", type=float, default=20.0)
    p.add_argument("--end-to-end", action="store_true", help="only the end-to-end lines")
    args = p.parse_args()
    if args.end_to_end:
        return 0 if end_to_end(args.reps) else 1
    short, long_ = args.stop_time / 10, args.stop_time
    n_short, n_long = round(short / H), round(long_ / H)
    print(f"bench_isolated: per step = slope between {n_short} and {n_long} steps at h = {H * 1e3:g} ms "
          f"(fixed costs cancel), best of {args.reps}, in-process and isolated interleaved")
    print(f"{'us/step':52s} {'wall: in-process':>16s} {'isolated':>9s} {'diff':>8s}   "
          f"{'CPU: in-process':>15s} {'isolated':>9s} {'diff':>8s}   fixed (wall)")
    ok = True
    for native in (True, False):
        for variant in ("CS3", "ME3"):
            best = {(k, n, m): math.inf for k in ("in", "iso") for n in (n_short, n_long) for m in (0, 1)}
            sinks = {}
            for _ in range(args.reps):
                for stop, n in ((short, n_short), (long_, n_long)):
                    for key, run in (("in", simulate), ("iso", simulate_isolated)):
                        took, sinks[key, n] = one_run(run, variant, native, stop)
                        for m in (0, 1):
                            best[key, n, m] = min(best[key, n, m], took[m])
            same = all(sinks["in", n].rows == sinks["iso", n].rows == n + 1 and
                       np.array_equal(sinks["in", n].last.view(np.uint64), sinks["iso", n].last.view(np.uint64))
                       for n in (n_short, n_long))
            ok &= same
            slope = {(k, m): (best[k, n_long, m] - best[k, n_short, m]) / (n_long - n_short) * 1e6
                     for k in ("in", "iso") for m in (0, 1)}
            fixed = ((best["iso", n_short, 0] - slope["iso", 0] * 1e-6 * n_short)
                     - (best["in", n_short, 0] - slope["in", 0] * 1e-6 * n_short)) * 1e3
            what = (f"{'native loop' if native else 'Python loop'} "
                    f"({'CompiledDixonRegulator' if native else 'DixonRegulator'}), {variant}")
            cols = "   ".join(f"{slope['in', m]:{16 if m == 0 else 15}.3f} {slope['iso', m]:9.3f} "
                              f"{slope['iso', m] - slope['in', m]:+8.3f}" for m in (0, 1))
            print(f"{what:52s} {cols}   {fixed:+.1f} ms{'' if same else '   RECORDS DIFFER'}")
    ok &= end_to_end(args.reps)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
