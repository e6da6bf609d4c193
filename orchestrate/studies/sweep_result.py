"""A sweep's result: its run records aggregated (:class:`SweepResult`, the summary of ``sweep.json``)
and the files written from them into the sweep's staging folder.

    result = SweepResult(config, records, wall_time_s, status="completed")
    write_outputs(result, staging, plots=True)     # sweep.json, runs.csv, settling_hist.png, initial_poses.png

The sweep itself (:func:`orchestrate.studies.sweep.sweep`: its tasks, executors, output folder and
resume) builds the result and calls :func:`write_outputs` once, when its runs are done or it is stopped;
:class:`SweepResult`, :func:`write_json` and :func:`settling_figure` are importable from
:mod:`orchestrate.studies.sweep` too, as before. A run record is written as
:func:`~orchestrate.results.summary.jsonable` makes it (the record in memory is the record on disk).
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from orchestrate.results.signal_plot import agg_pyplot, save_figure
from orchestrate.results.summary import jsonable, status_word
from orchestrate.scenario.schema import DEFAULT_LIMITS
from orchestrate.textfile import atomic_write_text

__all__ = ["SweepResult", "write_json", "write_outputs", "settling_figure", "plot_sweep"]


@dataclass
class SweepResult:
    """All run records (sorted by index), what ran them, and the files written."""

    config: dict[str, Any]
    runs: list[dict[str, Any]]
    wall_time_s: float
    files: dict[str, Path] = field(default_factory=dict)
    #: ``completed`` (every run was attempted), ``interrupted`` / ``terminated`` (a signal stopped the
    #: sweep; its workers ended) or ``failed: <reason>``.
    status: str = "completed"

    @property
    def n(self) -> int:
        return len(self.runs)

    @property
    def failed(self) -> list[dict[str, Any]]:
        """Runs that did not complete (worker died, exception, or the simulation stopped early)."""
        return [r for r in self.runs if r.get("status") != "completed"]

    @property
    def converged(self) -> list[dict[str, Any]]:
        return [r for r in self.runs if r.get("converged")]

    @property
    def converged_fraction(self) -> float:
        """Converged runs / all runs (failed runs count as not converged)."""
        return len(self.converged) / self.n if self.n else float("nan")

    @property
    def settling_times(self) -> np.ndarray:
        """Settling times [s] of the converged runs, in index order."""
        return np.array([r["settling_time_s"] for r in self.converged], dtype=float)

    @property
    def throughput(self) -> float:
        """Completed runs per second of wall time."""
        done = sum(1 for r in self.runs if r.get("status") == "completed")
        return done / self.wall_time_s if self.wall_time_s > 0 else float("nan")

    def worst(self, k: int = 5) -> list[dict[str, Any]]:
        """The ``k`` worst runs: not converged first, then by settling time, longest first."""
        key = lambda r: (bool(r.get("converged")), -(r.get("settling_time_s") or 0.0))  # noqa: E731
        return sorted(self.runs, key=key)[:k]

    def summary(self) -> dict[str, Any]:
        st = self.settling_times
        pct = (lambda q: float(np.percentile(st, q))) if len(st) else (lambda q: None)  # noqa: E731
        brief = lambda r: {"index": r["index"], "initial": r["task"]["initial"], "status": r.get("status"),  # noqa: E731
                           "converged": r.get("converged"), "settling_time_s": r.get("settling_time_s"),
                           "final_position_error_m": r.get("final_position_error_m"),
                           "final_heading_error_rad": r.get("final_heading_error_rad")}
        return {
            "status": status_word(self.status),
            "status_detail": self.status,
            "n": self.n,
            "completed": sum(1 for r in self.runs if r.get("status") == "completed"),
            "converged": len(self.converged),
            "converged_fraction": self.converged_fraction,
            "failed": [{"index": r["index"], "status": r.get("status")} for r in self.failed],
            "settling_time_s": {"min": pct(0), "median": pct(50), "mean": float(st.mean()) if len(st) else None,
                                "p90": pct(90), "p99": pct(99), "max": pct(100)},
            "worst": [brief(r) for r in self.worst()],
            "wall_time_s": self.wall_time_s,
            "throughput_runs_per_s": self.throughput,
            "config": self.config,
        }



def write_json(path: Path, obj: Any) -> None:
    """Write ``obj`` (through :func:`~orchestrate.results.summary.jsonable`) as indented JSON to ``path``,
    by temporary name and rename.

    Parameters
    ----------
    path : Path
        The file (a run record, ``sweep.json``, the tuning's files).
    obj : Any
        What it holds.
    """
    atomic_write_text(path, json.dumps(jsonable(obj), indent=1) + "\n")   # a reader never sees half a file



def write_outputs(res: SweepResult, out: Path, plots: bool) -> None:
    """Write the sweep's aggregates into ``out``: ``sweep.json`` (:meth:`SweepResult.summary`), ``runs.csv``
    (one row a run) and, with ``plots`` and at least one run, the figures (:func:`plot_sweep`); each file
    is entered in ``res.files``.

    Parameters
    ----------
    res : SweepResult
        The sweep's records.
    out : Path
        The folder (the sweep's staging folder).
    plots : bool
        Whether to draw the figures.
    """
    res.files["summary"] = out / "sweep.json"
    write_json(res.files["summary"], res.summary())
    cols = ["index", "x0", "y0", "theta0", "status", "converged", "settling_time_s", "final_position_error_m",
            "final_heading_error_rad", "peak_abs_v_m_s", "peak_abs_omega_rad_s", "control_energy", "path_length_m",
            "fitted_rate_1_s", "attempts"]
    res.files["runs"] = out / "runs.csv"
    with open(res.files["runs"], "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for r in res.runs:
            x0, y0, th0 = r["task"]["initial"]
            row = {"x0": x0, "y0": y0, "theta0": th0} | r
            w.writerow(["" if row.get(c) is None else row.get(c) for c in cols])
    if plots and res.n:
        res.files |= plot_sweep(res, out)


def settling_figure(res: SweepResult):
    """``settling_hist.png``'s figure: the settling times, and peak ``|v|`` [m/s] and ``|omega|`` [rad/s]
    per run each on its own axes against the default ``[limits]`` (a peak equal to a limit is within it).

    Parameters
    ----------
    res : SweepResult
        The sweep's records.

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = agg_pyplot()

    st = res.settling_times
    fig, (ax, axv, axw) = plt.subplots(1, 3, figsize=(15, 4))
    if len(st):
        ax.hist(st, bins=min(40, max(5, len(st) // 5)), color="C0", alpha=0.8)
        ax.axvline(np.median(st), color="k", ls="--", lw=1, label=f"median {np.median(st):.3g} s")
        ax.legend()
    ax.set_xlabel("settling time to 1 cm and 1° [s]")
    ax.set_ylabel("runs")
    ax.set_title(f"{res.config['controller']}: {len(st)}/{res.n} converged ({100 * res.converged_fraction:.1f} %)")
    ax.grid(True, alpha=0.3)
    # m/s and rad/s on their own axes, each against the default [limits] of a run (what a small robot can do)
    for a, key, label, unit, limit, c in ((axv, "peak_abs_v_m_s", "peak |v|", "m/s", DEFAULT_LIMITS["v_max"], "C0"),
                                          (axw, "peak_abs_omega_rad_s", "peak |ω|", "rad/s", DEFAULT_LIMITS["omega_max"], "C1")):
        vals = np.array([r.get(key) for r in res.runs if r.get(key) is not None], dtype=float)
        vals = vals[np.isfinite(vals)]
        if vals.size:
            a.hist(vals, bins=min(40, max(5, vals.size // 5)), color=c, alpha=0.7)
            a.set_title(f"{label} per run: median {np.median(vals):.3g}, max {vals.max():.3g} {unit}; "
                        f"{int(np.sum(vals > limit))}/{vals.size} above {limit:g}", fontsize=9)
        else:
            a.set_title(f"{label} per run: no finite value", fontsize=9)
        a.axvline(limit, color="gray", ls="--", lw=1, label=f"default limit {limit:g} {unit}")
        a.set_xlabel(f"{label} over the run [{unit}]")
        a.set_ylabel("runs")
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8)
    fig.tight_layout()
    return fig


def plot_sweep(res: SweepResult, out: Path) -> dict[str, Path]:
    """Draw ``settling_hist.png`` (:func:`settling_figure`) and ``initial_poses.png`` (each start pose
    with its heading, coloured by settling time; the runs that did not converge marked) into ``out``.

    Parameters
    ----------
    res : SweepResult
        The sweep's records (at least one).
    out : Path
        The folder.

    Returns
    -------
    dict
        ``{"settling_hist": path, "initial_poses": path}``.
    """
    plt = agg_pyplot()

    files = {}
    fig = settling_figure(res)
    files["settling_hist"] = out / "settling_hist.png"
    save_figure(fig, files["settling_hist"])

    fig, ax = plt.subplots(figsize=(7.5, 6.5))
    init = np.array([r["task"]["initial"] for r in res.runs])
    conv = np.array([bool(r.get("converged")) for r in res.runs])
    ts = np.array([r.get("settling_time_s") or np.nan for r in res.runs], dtype=float)
    if conv.any():
        q = ax.quiver(init[conv, 0], init[conv, 1], np.cos(init[conv, 2]), np.sin(init[conv, 2]), ts[conv],
                      cmap="viridis", angles="xy", width=0.004, scale=30)
        ax.scatter(init[conv, 0], init[conv, 1], c=ts[conv], cmap="viridis", s=12)
        fig.colorbar(q, ax=ax, label="settling time [s]")
    if (~conv).any():
        ax.scatter(init[~conv, 0], init[~conv, 1], marker="x", color="red", s=40, label="not converged / failed")
        ax.legend(loc="upper right", fontsize=8)
    sp = res.config["setpoint"]
    ax.plot(sp[0], sp[1], "*", color="C3", ms=14)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x0 [m]")
    ax.set_ylabel("y0 [m]")
    ax.set_title("initial poses (arrows: heading), coloured by settling time")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    files["initial_poses"] = out / "initial_poses.png"
    save_figure(fig, files["initial_poses"])
    return files

