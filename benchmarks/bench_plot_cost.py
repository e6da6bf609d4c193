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

``--phases`` adds where the plots' CPU goes, measured in a fresh interpreter on the default run's
``result.csv``: the import of matplotlib's modules (after what ``--no-plots`` imports too), the fonts,
``plot_result`` drawing and writing all PNGs once (cold, as in a run), and each panel alone
(``plot_result(only=[name])``, warm: after the cold pass, so it is the per-figure drawing and encoding
without first-use costs). Last, the same figures with the same Axes boxes but nothing on them (matplotlib's
default ticks and tick labels only; warm): what matplotlib costs per Axes before any curve, label or legend.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
_SCRIPT = Path(sys.executable).parent / "wmr-cosim"
WMR = [str(_SCRIPT)] if _SCRIPT.is_file() else [sys.executable, "-m", "orchestrate.cli"]
RATIO_TARGET = 2.0


def child_env(pycache: str) -> dict[str, str]:
    """The environment of a measured child: this checkout first on the path, bytecode cached in ``pycache``."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), *filter(None, [os.environ.get("PYTHONPATH")])]),
               PYTHONPYCACHEPREFIX=pycache)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


def cpu_seconds(cmd: list[str], pycache: str) -> float:
    """CPU (user + sys) [s] of the whole command ``cmd`` and its children (bytecode cached in ``pycache``);
    exits on a failed command."""
    proc = subprocess.Popen(cmd, cwd=REPO, env=child_env(pycache), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    err = proc.stderr.read()
    proc.stderr.close()
    _, status, usage = os.wait4(proc.pid, 0)
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"failed: {' '.join(cmd)}\n{err.decode(errors='replace')}")
    return usage.ru_utime + usage.ru_stime


def phases(run_dir: Path, out: Path) -> dict[str, float]:
    """CPU [s] of the plotting's phases in this (fresh) interpreter, drawing the run in ``run_dir``
    into ``out``: see the module docstring (``--phases``)."""
    clock = time.process_time
    t0 = clock()
    from orchestrate.results.result import SimulationResult
    from orchestrate.results import store  # noqa: F401 - what a run without plots imports too
    t1 = clock()
    from orchestrate.results import plots
    from orchestrate.results.plot_layout import Layout
    t2 = clock()
    plots.warm_up()
    t3 = clock()
    summary = json.loads((run_dir / "summary.json").read_text())
    res = SimulationResult.from_csv(run_dir / "result.csv", summary["meta"])
    res.status = summary["status"]
    t4 = clock()
    files = plots.plot_result(res, out)
    cpu = {"import of the project's results (as --no-plots)": t1 - t0, "import of matplotlib (plots)": t2 - t1,
           "fonts (warm_up)": t3 - t2, f"plot_result, all {len(files)} PNGs (cold)": clock() - t4}
    for name in Layout.for_names(res.names).panels:
        t = clock()
        plots.plot_result(res, out, only=[name])
        cpu[f"  {name}.png alone (warm)"] = clock() - t
    cpu.update(empty_axes(plots.panel_figures(res)))
    return cpu


def empty_axes(figures: dict) -> dict[str, float]:
    """CPU [s] of drawing, for each of ``figures`` (name -> (Figure, dpi), as ``plots.panel_figures``
    returns), a figure of its size with an empty Axes at each of its Axes' places (those with their
    axis on); once to warm up, then timed. The key says how many Axes were drawn."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    def draw_all() -> int:
        n = 0
        for fig, dpi in figures.values():
            empty = Figure(figsize=fig.get_size_inches(), dpi=dpi)
            FigureCanvasAgg(empty)
            for ax in fig.axes:
                if ax.axison:       # the overview's summary cell has its axis off
                    empty.add_axes(ax.get_position().bounds)
                    n += 1
            empty.canvas.draw()
        return n

    draw_all()
    t = time.process_time()
    n = draw_all()
    return {f"the same {n} Axes empty, all figures (warm)": time.process_time() - t}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--phases", action="store_true", help="also print where the plots' CPU goes")
    ap.add_argument("--phases-of", type=Path, help=argparse.SUPPRESS)   # the child of --phases
    args = ap.parse_args()
    if args.phases_of:
        print(json.dumps(phases(args.phases_of, args.phases_of / "phases")))
        return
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
        runs = []
        for _ in range(args.reps if args.phases else 0):
            runs.append(json.loads(subprocess.run([sys.executable, __file__, "--phases-of", f"{tmp}/plots"], env=child_env(pyc),
                                                  cwd=REPO, check=True, capture_output=True, text=True).stdout))
    a, b = statistics.median(with_plots), statistics.median(without)
    print(f"wmr-cosim run (default scenario), median of {args.reps}:")
    print(f"  with its {len(pngs)} PNGs ({', '.join(pngs)}): {a:.3f} s CPU  (runs: {', '.join(f'{x:.2f}' for x in with_plots)})")
    print(f"  --no-plots:                   {b:.3f} s CPU  (runs: {', '.join(f'{x:.2f}' for x in without)})")
    print(f"  the plots' matplotlib import (and teardown) alone: {statistics.median(floor):.3f} s CPU (a floor: ratio >= {(b + statistics.median(floor)) / b:.2f})")
    print(f"  ratio {a / b:.2f} (target <= {RATIO_TARGET:g}): {'met' if a / b <= RATIO_TARGET else 'NOT met'}")
    if runs:
        print(f"where the plots' CPU goes (in-process, median of {len(runs)} fresh interpreters):")
        for key in runs[0]:
            print(f"  {key + ':':52s} {statistics.median(r[key] for r in runs):.3f} s")
        axes = statistics.median(r[key] for r in runs)      # the last key: the empty Axes
        print(f"  floor with matplotlib (its import and these Axes, empty): ratio >= {(b + statistics.median(floor) + axes) / b:.2f}")


if __name__ == "__main__":
    main()
