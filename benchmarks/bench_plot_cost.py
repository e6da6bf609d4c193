"""The plots' cost (issue 23): CPU time of the default ``wmr-cosim run`` with all its PNGs against the same
run with ``--no-plots``, and their ratio (target: at most 2).

    nice .venv/bin/python benchmarks/bench_plot_cost.py [--reps N]

Each figure is the median over ``--reps`` runs (default 5; the two commands interleaved, so that load
from other processes falls on both alike) of the whole command's CPU time: user + sys of the child
process and of any process it waited for (``os.wait4``), the import of matplotlib included. The runs
write into a temporary folder. The children import ``orchestrate`` from this checkout (``PYTHONPATH``)
with their bytecode cached in that folder (``PYTHONPYCACHEPREFIX``, ``PYTHONDONTWRITEBYTECODE`` unset),
as an installed package's is: otherwise both commands would compile the project's modules on every
run, which inflates the run without plots (by ~0.1 s) more than the one with them.

It also prints the floor no drawing can go under: the CPU of importing the matplotlib modules the
plots use, and of the interpreter's freeing them at exit (``python -c "import orchestrate.results.plots"`` less ``python -c "import orchestrate.results.store"``,
which the run without plots imports too).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
_SCRIPT = Path(sys.executable).parent / "wmr-cosim"
WMR = [str(_SCRIPT)] if _SCRIPT.is_file() else [sys.executable, "-m", "orchestrate.cli"]
RATIO_TARGET = 2.0


def cpu_seconds(cmd: list[str], pycache: str) -> float:
    """CPU (user + sys) [s] of the whole command ``cmd`` and its children (bytecode cached in ``pycache``);
    exits on a failed command."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), *filter(None, [os.environ.get("PYTHONPATH")])]),
               PYTHONPYCACHEPREFIX=pycache)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    proc = subprocess.Popen(cmd, cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    err = proc.stderr.read()
    proc.stderr.close()
    _, status, usage = os.wait4(proc.pid, 0)
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"failed: {' '.join(cmd)}\n{err.decode(errors='replace')}")
    return usage.ru_utime + usage.ru_stime


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=5)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="wmr-plot-cost-") as tmp:
        pyc = f"{tmp}/pycache"
        plots = WMR + ["run", "--quiet", "--out", f"{tmp}/plots"]
        bare = WMR + ["run", "--quiet", "--no-plots", "--out", f"{tmp}/bare"]
        imports = {m: [sys.executable, "-c", f"import {m}"] for m in ("orchestrate.results.plots", "orchestrate.results.store")}
        for cmd in (plots, bare, *imports.values()):
            cpu_seconds(cmd, pyc)           # a first run of each: the project FMU, bytecode, font caches
        with_plots, without, floor = [], [], []
        for _ in range(args.reps):
            with_plots.append(cpu_seconds(plots, pyc))
            without.append(cpu_seconds(bare, pyc))
            floor.append(cpu_seconds(imports["orchestrate.results.plots"], pyc)
                         - cpu_seconds(imports["orchestrate.results.store"], pyc))
        pngs = sorted(p.name for p in Path(tmp, "plots").glob("*.png"))
    a, b = statistics.median(with_plots), statistics.median(without)
    print(f"wmr-cosim run (default scenario), median of {args.reps}:")
    print(f"  with its {len(pngs)} PNGs ({', '.join(pngs)}): {a:.3f} s CPU  (runs: {', '.join(f'{x:.2f}' for x in with_plots)})")
    print(f"  --no-plots:                   {b:.3f} s CPU  (runs: {', '.join(f'{x:.2f}' for x in without)})")
    print(f"  the plots' matplotlib import (and teardown) alone: {statistics.median(floor):.3f} s CPU (a floor: ratio >= {(b + statistics.median(floor)) / b:.2f})")
    print(f"  ratio {a / b:.2f} (target <= {RATIO_TARGET:g}): {'met' if a / b <= RATIO_TARGET else 'NOT met'}")


if __name__ == "__main__":
    main()
