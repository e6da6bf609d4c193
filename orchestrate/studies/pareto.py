"""The Pareto fronts of a gain search: which evaluated points no other beats on both of two figures,
``pareto.csv`` (one row per point) and ``pareto.png`` (each law's front as a staircase).

    rows = pareto_rows(tuning)            # tuning: the record of :func:`orchestrate.studies.tuning.tune_controllers`
    write_pareto_csv(rows, out / "pareto.csv"); plot_pareto(rows, tuning, out / "pareto.png")
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any, Sequence

from orchestrate.textfile import atomic_write_text
from orchestrate.results.signal_plot import agg_pyplot, save_figure

__all__ = ["PARETO_COLUMNS", "pareto_front", "pareto_rows", "write_pareto_csv", "front_staircase", "plot_pareto",
           "pareto_figure"]


def pareto_front(points: Sequence[tuple[float, float]]) -> list[int]:
    """Indices of the non-dominated points (both coordinates minimised; ties keep the first), sorted by the first."""
    order = sorted(range(len(points)), key=lambda i: (points[i][0], points[i][1], i))
    front, best = [], math.inf
    for i in order:
        if points[i][1] < best:
            front.append(i)
            best = points[i][1]
    return front


PARETO_COLUMNS = ("controller", "evaluation", "clipped", "feasible", "worst_settling_s", "peak_abs_v_m_s",
                  "peak_abs_omega_rad_s", "control_energy", "on_front_v", "on_front_energy", "gains")


def pareto_rows(tuning: dict[str, Any]) -> list[dict[str, Any]]:
    """One row per evaluated point (:data:`PARETO_COLUMNS`); fronts among the unclipped points that settle everywhere."""
    rows = []
    for law, rec in tuning["laws"].items():
        evals = rec["evaluations"]
        settled = [i for i, e in enumerate(evals) if e["worst_settling_s"] is not None and not e["clipped"]]
        front_v = {settled[i] for i in pareto_front([(evals[j]["peak_abs_v_m_s"], evals[j]["worst_settling_s"])
                                                     for j in settled])}
        front_e = {settled[i] for i in pareto_front([(evals[j]["control_energy"], evals[j]["worst_settling_s"])
                                                     for j in settled])}
        for i, e in enumerate(evals):
            rows.append({k: e.get(k) for k in PARETO_COLUMNS} | {"controller": law, "on_front_v": i in front_v,
                                                                 "on_front_energy": i in front_e})
    return rows


def write_pareto_csv(rows: list[dict[str, Any]], path: Path) -> Path:
    """Write ``rows`` (:func:`pareto_rows`) as ``pareto.csv`` (temporary name + rename); returns ``path``."""
    def write(f) -> None:
        w = csv.writer(f)
        w.writerow(PARETO_COLUMNS)
        for r in rows:
            w.writerow(["" if r[c] is None else (json.dumps(r[c]) if isinstance(r[c], dict) else r[c])
                        for c in PARETO_COLUMNS])
    return atomic_write_text(path, write)


def front_staircase(xs: Sequence[float], ys: Sequence[float]) -> tuple[list[float], list[float]]:
    """The staircase through front points ``(xs, ys)`` sorted by x (y falling): from each point right to
    the next one's x, then down to it -- the boundary of the region the points dominate (both minimised).
    A straight line between two front points would promise trade-offs no evaluated gain reached."""
    sx, sy = [], []
    for i, (x, y) in enumerate(zip(xs, ys)):
        if i:
            sx.append(x)
            sy.append(sy[-1])
        sx.append(x)
        sy.append(y)
    return sx, sy


def plot_pareto(rows: list[dict[str, Any]], tuning: dict[str, Any], path: Path) -> Path:
    """Save :func:`pareto_figure` as ``path`` (``pareto.png``, temporary name + rename); returns ``path``."""
    return save_figure(pareto_figure(rows, tuning), path)


def pareto_figure(rows: list[dict[str, Any]], tuning: dict[str, Any]):
    """``pareto.png``'s figure: per law, worst settling time against peak ``|v|`` (left) and control energy
    (right) of every unclipped point that settles everywhere, its front as a staircase
    (:func:`front_staircase`), the tuned point starred, ``|v| > v_max`` shaded.

    Parameters
    ----------
    rows : list of dict
        :func:`pareto_rows` of ``tuning``.
    tuning : dict
        The search record (:func:`tune_controllers`).

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = agg_pyplot()

    fig, axes = plt.subplots(1, 2, figsize=(13, 5.5))
    laws = list(tuning["laws"])
    for i, law in enumerate(laws):
        mine = [r for r in rows if r["controller"] == law and r["worst_settling_s"] is not None and not r["clipped"]]
        best = tuning["laws"][law]["best"]
        for ax, key, front in ((axes[0], "peak_abs_v_m_s", "on_front_v"), (axes[1], "control_energy", "on_front_energy")):
            if not mine:
                continue
            rest = [r for r in mine if not r[front]]
            ax.scatter([r[key] for r in rest], [r["worst_settling_s"] for r in rest], s=12, color=f"C{i}", alpha=0.35,
                       label=f"{law}: dominated ({len(rest)})")
            f = sorted((r for r in mine if r[front]), key=lambda r: r[key])
            ax.plot(*front_staircase([r[key] for r in f], [r["worst_settling_s"] for r in f]), "-", color=f"C{i}",
                    lw=1.5, label=f"{law}: Pareto front ({len(f)})")
            ax.plot([r[key] for r in f], [r["worst_settling_s"] for r in f], "o", ms=5, color=f"C{i}")
            if best["worst_settling_s"] is not None and not best["clipped"]:
                ax.plot(best[key], best["worst_settling_s"], "*", ms=14, color=f"C{i}", mec="k")
    unsettled = [law for law in laws if not any(r["controller"] == law and r["worst_settling_s"] is not None
                                                 and not r["clipped"] for r in rows)]
    v_max = tuning["limits"]["v_max_m_s"]
    for ax in axes:
        ax.set_xscale("log")
    lo, hi = axes[0].get_xlim() if axes[0].has_data() else (v_max / 2, 2 * v_max)
    lo, hi = min(lo, v_max / 1.5), max(hi, v_max * 1.5)
    axes[0].axvspan(v_max, hi, color="gray", alpha=0.08, label=f"peak |v| > v_max = {v_max:g} m/s: infeasible")
    axes[0].axvline(v_max, color="gray", ls="--", lw=1)
    axes[0].set_xlim(lo, hi)
    axes[0].set_xlabel("peak |v| over the scenarios [m/s]")
    axes[1].set_xlabel("control energy, sum over the scenarios of ∫ (v² + ω²) dt [m²/s + rad²/s]")
    for ax in axes:
        ax.set_ylabel("worst settling time over the scenarios [s]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    title = ("Pareto fronts as the gains vary: points that settle on every scenario, unclipped; "
             "staircase = non-dominated points, star = tuned under the limits")
    if unsettled:
        title += f"\nnot shown (no unclipped point settled on every scenario): {', '.join(unsettled)}"
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return fig
