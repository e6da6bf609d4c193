"""``benchmarks/bench_plot_cost.py --phases``: the breakdown covers every figure a run writes, and its
floor counts exactly the Axes the figures draw with their axis on (the reference: the figures' own
Axes, counted here from :func:`orchestrate.results.plots.panel_figures`, and the panels a kinematic
record has by :data:`~orchestrate.results.plot_layout.PANEL_NEEDS`). The timings themselves are
not asserted (speed goals live in benchmarks, not in timed tests)."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

from orchestrate.results import plots
from synthetic_records import KINEMATIC, synthetic_record

BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_plot_cost.py"


def _bench():
    spec = importlib.util.spec_from_file_location("bench_plot_cost", BENCH)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_phases_cover_every_panel_and_count_the_drawn_axes(tmp_path):
    res = synthetic_record(KINEMATIC, "DixonRegulator")
    res.save(tmp_path / "run", plots=False)
    cpu = _bench().phases(tmp_path / "run", tmp_path / "png")
    panels = ("path", "errors", "lyapunov", "commands", "oscillator")      # the kinematic record's panels
    assert sorted(p.name for p in (tmp_path / "png").glob("*.png")) == sorted(f"{n}.png" for n in (*panels, "overview"))
    for name in panels:
        assert f"  {name}.png alone (warm)" in cpu
    assert "plot_result, all 6 PNGs (cold)" in cpu
    drawn = sum(ax.axison for fig, _ in plots.panel_figures(res).values() for ax in fig.axes)
    assert drawn == 8       # path 1, errors 2 (m, rad), lyapunov 1, commands 3 (v, its twin omega, ||u||), oscillator 1
    assert list(cpu)[-1] == f"the same {drawn} Axes empty, all figures (warm)"
    assert all(math.isfinite(v) and v >= 0 for v in cpu.values())


def test_empty_axes_leaves_out_an_axis_that_is_off():
    bench = _bench()
    figs = plots.panel_figures(synthetic_record(KINEMATIC, "DixonRegulator"), only=["overview", "path"])
    assert list(bench.empty_axes(figs)) == ["the same 1 Axes empty, all figures (warm)"]     # the summary cell's axis is off
