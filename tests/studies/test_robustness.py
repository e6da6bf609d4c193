"""`wmr-cosim robustness`: the grid, its statistics, the executors, the files, bad input and signals.

The per-run figures are recomputed here from runs made by another path -- ``run_scenario`` (what
``wmr-cosim run`` does) with the same ``[sensors]`` table, its ``result.csv`` read back -- and with
another algorithm (the time to enter the bound from a reversed running maximum, not from the
last sample above it). The medians and maxima over the seeds are then numpy's of those.
"""

from __future__ import annotations

import csv
import math
import os
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from orchestrate.cli import main
from orchestrate.results.result import SimulationResult
from orchestrate.scenario.run import run_scenario
from orchestrate.scenario.scenario import default_scenario
from orchestrate.studies.robustness import CELL_COLUMNS, RUN_COLUMNS, RobustnessError, robustness_study

STOP = 10.0


@pytest.fixture(scope="module")
def plant_path(built_fmus):
    return built_fmus["Kinematic"]["CS2"]


def _read(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def independent_figures(res: SimulationResult, stop_time: float) -> tuple[float, float, float | None, float]:
    """(final position error, ultimate bound, time to enter it, heading bound) of a run, written without the
    study's code (the heading error wrapped by atan2)."""
    t, e = res.time, np.sqrt(res["x"] ** 2 + res["y"] ** 2)          # the setpoint is the origin
    if res.status != "completed":
        return math.inf, math.inf, None, math.inf
    tail = t >= 0.75 * stop_time - 1e-9
    b = e[tail].max()
    future_max = np.maximum.accumulate(e[::-1])[::-1]                    # max of e over [t_j, T]
    heading = np.abs(np.arctan2(np.sin(res["theta"]), np.cos(res["theta"])))
    return float(e[-1]), float(b), float(t[np.argmax(future_max <= b)]), float(heading[tail].max())


def test_run_figures_on_a_record_computed_by_hand():
    """A hand-made record over T = 8 s (h = 1 s): the error is 5, 4, 3, 0.5, 1, 0.2, 0.9, 0.1, 0.3 m, so the
    last quarter [6, 8] s has b = 0.9 m, last exceeded at t = 4 s (1 m): t_b = 5 s; a heading of
    2 pi - 0.05 rad is 0.05 rad from the setpoint heading 0."""
    from orchestrate.studies.robustness import run_metrics

    t = np.arange(9.0)
    e = np.array([5, 4, 3, 0.5, 1, 0.2, 0.9, 0.1, 0.3])
    theta = np.full(9, 2 * math.pi - 0.05)
    theta[6] = -math.pi + 0.01          # 3.13 rad from 0 in the last quarter
    v, om = np.linspace(-2, 1, 9), np.linspace(0, 0.5, 9)
    m = run_metrics(t, e, np.zeros(9), theta, v, om, (0.0, 0.0, 0.0), 8.0, True)
    assert m["ultimate_bound_m"] == 0.9 and m["time_to_bound_s"] == 5.0 and m["final_position_error_m"] == 0.3
    assert m["final_heading_error_rad"] == pytest.approx(0.05)
    assert m["ultimate_heading_bound_rad"] == pytest.approx(math.pi - 0.01)
    assert m["peak_abs_v_m_s"] == 2.0 and m["peak_abs_omega_rad_s"] == 0.5
    failed = run_metrics(t, e, np.zeros(9), theta, v, om, (0.0, 0.0, 0.0), 8.0, False)
    assert math.isinf(failed["ultimate_bound_m"]) and failed["time_to_bound_s"] is None


#: The grid test's horizon: the figures are compared with runs made another way, which agree (to 1e-12)
#: over any horizon; 5 s (500 steps, the last quarter 125 rows) keeps every level of every disturbance
#: acting on the runs (the 0.02 s delay, the 512-tick encoder, the noise from seed to seed) at half the
#: cost of the 10 s it had, for 96 runs.
GRID_STOP = 5.0


def test_grid_rows_columns_and_statistics_match_runs_made_another_way(plant_path, tmp_path):
    laws, noise, delay, ticks, seeds = ("dixon", "aicardi"), (0.0, 2e-3), (0.0, 0.02), (None, 512), 3
    res = robustness_study(tmp_path / "rob", plant=plant_path, controllers=laws, delta_mins=(1e-2,), noise=noise,
                           delay=delay, encoder_ticks=ticks, seeds=seeds, seed=7, stop_time=GRID_STOP, workers=0,
                           plots=False)
    cells = _read(tmp_path / "rob" / "robustness.csv")
    runs = _read(tmp_path / "rob" / "runs.csv")
    assert tuple(cells[0]) == CELL_COLUMNS and tuple(runs[0]) == ("index",) + RUN_COLUMNS
    assert len(cells) == 2 * 2 * 2 * 2 and len(runs) == 2 * 2 * 2 * 2 * seeds
    assert {c["law"] for c in cells} == {"dixon(delta_min=0.01)", "aicardi"}
    base = default_scenario()
    for cell in cells:
        law = cell["law"]
        controller = dict(base.controller) | {"delta_min": 1e-2} if law.startswith("dixon") else {"type": law}
        figures = []
        for s in range(seeds):
            sensors = {"noise": [float(cell["noise"])] * 2, "delay": float(cell["delay"]), "seed": 7 + s}
            if cell["encoder_ticks"]:
                sensors["encoder_ticks"] = int(cell["encoder_ticks"])
            sc = base.with_overrides(plant=str(plant_path), stop_time=GRID_STOP, out=str(tmp_path / "one"))
            sc = replace(sc, controller=controller, sensors=sensors
                         if float(cell["noise"]) or float(cell["delay"]) or cell["encoder_ticks"] else {})
            figures.append(independent_figures(run_scenario(sc, progress=False, plots=False), GRID_STOP))
        fe, b, tb, hb = (np.array([f[i] for f in figures], dtype=float) for i in range(4))
        for name, vals in (("final_position_error_m", fe), ("ultimate_bound_m", b), ("time_to_bound_s", tb),
                           ("ultimate_heading_bound_rad", hb)):
            assert float(cell[f"{name}_median"]) == pytest.approx(np.median(vals), rel=1e-12, abs=1e-15), (law, name)
            assert float(cell[f"{name}_max"]) == pytest.approx(np.max(vals), rel=1e-12, abs=1e-15), (law, name)
        assert int(cell["diverged"]) == 0 and int(cell["seeds"]) == seeds
    # noise changes the runs of a cell from seed to seed; without noise every seed is the same run
    quiet = res.cell("aicardi", 0.0, 0.02, 512)
    assert quiet["ultimate_bound_m_median"] == quiet["ultimate_bound_m_max"]
    noisy = [r for r in res.runs if r["law"] == "aicardi" and r["noise"] == 2e-3 and r["delay"] == 0.0
             and r["encoder_ticks"] is None]
    assert len({r["ultimate_bound_m"] for r in noisy}) == seeds


def test_vanishing_noise_gives_the_noiseless_bound_and_the_floor_sets_it(plant_path, tmp_path):
    """Over a finite horizon the loop with delta_min > 0 depends continuously on the measurement, so
    sigma = 1e-9 gives the noiseless bound to 1e-3; noiseless, the pose settles into the delta_min
    neighbourhood of the setpoint (Remark 4, (37): |p~| ~ |z_d| = delta_min once delta_d is at its floor)."""
    dm = 0.05
    res = robustness_study(tmp_path / "rob", plant=plant_path, delta_mins=(dm,), noise=(0.0, 1e-9), delay=(0.0,),
                           seeds=2, stop_time=40.0, workers=0, plots=False)
    law = f"dixon(delta_min={dm:g})"
    quiet, tiny = res.cell(law, 0.0), res.cell(law, 1e-9)
    assert tiny["ultimate_bound_m_max"] == pytest.approx(quiet["ultimate_bound_m_max"], rel=1e-3)
    assert tiny["ultimate_bound_m_max"] != quiet["ultimate_bound_m_max"]        # the noise did reach the law
    assert 0.1 * dm < quiet["ultimate_bound_m_max"] < 2.0 * dm
    assert quiet["final_position_error_m_max"] <= quiet["ultimate_bound_m_max"]
    assert quiet["time_to_bound_s_max"] <= 0.75 * 40.0


def test_the_floor_against_the_noise_diverged_runs_are_results(plant_path, tmp_path):
    """sigma = 1 mm: the default delta_min diverges in every seed (the issue's measurement), the delta_min
    of the warning's rule (1e-2) in none; a diverged run is a row with an infinite bound, not an error."""
    res = robustness_study(tmp_path / "rob", plant=plant_path, delta_mins=(1e-3, 1e-2), noise=(1e-3,), delay=(0.0,),
                           seeds=2, stop_time=40.0, workers=0)
    assert res.cell("dixon(delta_min=0.001)", 1e-3)["diverged"] == 2
    assert math.isinf(res.cell("dixon(delta_min=0.001)", 1e-3)["ultimate_bound_m_median"])
    assert res.cell("dixon(delta_min=0.01)", 1e-3)["diverged"] == 0
    md = (tmp_path / "rob" / "robustness.md").read_text()
    assert "| 0.001 | 0 | 2/2 | diverged / diverged |" in md and "ultimate bound** b" in md
    assert not list((tmp_path / "rob").glob("*.png"))        # one level of each disturbance: no curve to draw


def test_process_dask_and_inline_executors_give_the_same_grid(plant_path, tmp_path):
    import distributed   # a runtime dependency (dask[distributed]): no skip

    kw = dict(plant=plant_path, controllers=("dixon", "samson"), delta_mins=(1e-2,), noise=(1e-3,), delay=(0.0, 0.01),
              seeds=2, stop_time=5.0, plots=False)
    inline = robustness_study(tmp_path / "i", workers=0, **kw)
    procs = robustness_study(tmp_path / "p", workers=2, **kw)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        dask = robustness_study(tmp_path / "d", workers=2, dask_address=cluster.scheduler_address, **kw)
    assert procs.config["executor"] == "processes x2" and dask.config["executor"].startswith("dask")
    assert inline.runs == procs.runs == dask.runs
    assert (tmp_path / "i" / "robustness.csv").read_bytes() == (tmp_path / "d" / "robustness.csv").read_bytes()


def test_cli_robustness_writes_the_comparison(plant_path, tmp_path, capsys, monkeypatch):
    import matplotlib.pyplot as plt
    closed = []                                 # the figures, read back before the study closes them
    real_close = plt.close
    monkeypatch.setattr(plt, "close", lambda fig=None: (closed.append(fig), real_close(fig)))
    out = tmp_path / "cli"
    rc = main(["robustness", "--plant", str(plant_path), "--controller", "dixon", "--controller", "aicardi,teel",
               "--delta-min", "1e-3", "1e-2", "--noise", "1e-4", "1e-3", "--delay", "0", "0.02", "--encoder-ticks",
               "512", "2048", "--seeds", "1", "--stop-time", "5", "--workers", "0", "--out", str(out)])
    assert rc == 0, capsys.readouterr().err
    assert "32 runs in 32 cells" in capsys.readouterr().out
    md = (out / "robustness.md").read_text()
    assert "| σ | D [s] | dixon(delta_min=0.001) | dixon(delta_min=0.01) | aicardi | teel |" in md
    assert "| 0.001 | 0.02, 2048 ticks |" in md
    for png in ("bound_vs_noise", "bound_vs_delay", "bound_vs_encoder"):
        assert (out / f"{png}.png").stat().st_size > 10_000
    # a tick at every level of each grid (the 0.02 s delay had none), titles in words, not "= None"
    figs = [f for f in closed if f is not None]
    grids = [[1e-4, 1e-3], [0.0, 0.02], sorted([2 * 3.141592653589793 / 512, 2 * 3.141592653589793 / 2048])]
    assert len(figs) == 3
    for fig, grid in zip(figs, grids):
        ax = fig.axes[0]
        assert list(ax.get_xticks()) == pytest.approx(grid, rel=1e-12)
        assert all(t.get_text() for t in ax.get_xticklabels())
        assert "None" not in ax.get_title() and ax.get_xlabel() and "[m]" in ax.get_ylabel()
    assert not list(out.glob("*.tmp*"))       # no temporary, no lock, no staging folder: only the set's record
    assert [p.name for p in out.glob(".*")] == [".wmr-set.json"]


def test_dixon_gain_and_step_reach_the_runs(plant_path, tmp_path):
    """--k and --step: the study's run is the run_scenario run with that gain and step."""
    res = robustness_study(tmp_path / "rob", plant=plant_path, delta_mins=(1e-2,), noise=(1e-3,), delay=(0.0,),
                           seeds=1, stop_time=STOP, step=0.02, dixon_gains={"k": 3.0}, workers=0, plots=False)
    sc = default_scenario().with_overrides(plant=str(plant_path), stop_time=STOP, step=0.02, k=3.0, delta_min=1e-2,
                                           out=str(tmp_path / "one"), sensors={"noise": [1e-3, 1e-3], "seed": 0})
    expect = independent_figures(run_scenario(sc, progress=False, plots=False), STOP)
    assert res.runs[0]["ultimate_bound_m"] == pytest.approx(expect[1], rel=1e-12)
    assert res.config["step"] == 0.02 and res.config["dixon_gains"]["k"] == 3.0
    assert "k = 3.0" in (tmp_path / "rob" / "robustness.md").read_text()


def test_cli_all_means_every_law():
    from orchestrate.cli.robustness import _controllers
    from orchestrate.studies.benchmark_controllers import CONTROLLER_TYPES

    assert _controllers(["all"]) == list(CONTROLLER_TYPES) and _controllers(None) == ["dixon"]


@pytest.mark.parametrize("extra, cause", [
    (["--noise", "-1e-3"], "--noise level must be >= 0"),
    (["--noise", "1e-3", "1e-3"], "--noise has a level twice"),
    (["--delay", "0.015"], "--delay: sensor delay 0.015 s is not a whole number of communication steps"),
    (["--encoder-ticks", "0"], "--encoder-ticks (ticks per revolution) must be a positive whole number"),
    (["--seeds", "0"], "seeds must be a positive whole number"),
    (["--controller", "dixn"], "unknown controller(s) dixn"),
    (["--delta-min", "-1"], "--delta-min level must be >= 0"),
    (["--stop-time", "0"], "--stop-time [s] must be > 0"),
    (["--stop-time", "1.005"], "--stop-time 1.005 s is not a whole number of communication steps h = 0.01 s"),
    (["--seeds", "two"], "invalid int value"),
    (["--seeds", "100001"], "the grid has 900009 runs (1 laws x 3 noise x 3 delay x 1 ticks x 100001 seeds), more "
                            "than the 100000"),
    (["--stop-time", "1e6"], "rows; at most 1e+07 rows are kept in memory"),
    (["--k", "0.1"], "k must exceed alpha1"),
    (["--step", "0.007"], "is not a whole number of communication steps h = 0.007 s"),
])
def test_bad_input_exits_2_with_one_line(plant_path, tmp_path, capsys, extra, cause):
    rc = main(["robustness", "--plant", str(plant_path), "--workers", "0", "--out", str(tmp_path / "o"), *extra])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and cause in err[0], err
    assert not (tmp_path / "o" / "robustness.csv").exists()


def test_bad_plant_is_one_error_before_any_run(tmp_path):
    bad = tmp_path / "x.fmu"
    bad.write_text("not a zip")
    with pytest.raises(Exception) as err:
        robustness_study(tmp_path / "o", plant=bad, workers=0)
    assert "x.fmu" in str(err.value) and not isinstance(err.value, RobustnessError)


def _children(pid: int) -> list[int]:
    kids = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        kids += [int(c) for c in (task / "children").read_text().split()]
    return kids


@pytest.mark.parametrize("signum, code", [(2, 130), (15, 143)], ids=["SIGINT", "SIGTERM"])
def test_signalled_study_exits_128_plus_signum_keeping_its_finished_runs(plant_path, tmp_path, signum, code):
    """The signal comes once both workers have opened their plant (its extracted folder is in the
    study's TMPDIR), i.e. with both runs under way -- not a fixed 1.5 s after the workers started,
    which was mostly spent computing, and presumed the runs had begun."""
    out = tmp_path / "s"
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    # runs of 20 000 s (2e6 steps each) in flight when the signal comes: a study that waited would show
    proc = subprocess.Popen([sys.executable, "-m", "orchestrate.cli", "robustness", "--plant", str(plant_path),
                             "--noise", "1e-3", "--delay", "0", "--delta-min", "1e-2", "--seeds", "6", "--workers", "2",
                             "--stop-time", "20000", "--out", str(out), "--no-plots"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, TMPDIR=str(tmp)))
    t0 = time.monotonic()
    while len([k for k in _children(proc.pid)
                if "multiprocessing" in Path(f"/proc/{k}/cmdline").read_text()]) < 2 \
            or len(list(tmp.glob("wmr-plant-*"))) < 2:
        assert proc.poll() is None and time.monotonic() - t0 < 120
        time.sleep(0.05)
    time.sleep(0.2)
    t_signal = time.monotonic()
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=120)
    assert time.monotonic() - t_signal < 15, "the study waited for its runs"
    assert proc.returncode == code, err
    assert len(err.strip().splitlines()) == 1 and "runs.csv" in err
    assert (out / "runs.csv").read_text().startswith("index,law,")
    assert not (out / "robustness.csv").exists()


def test_the_folder_is_locked_and_a_smaller_study_leaves_nothing_of_a_larger_one(plant_path, tmp_path):
    """Before: no lock (two studies both wrote), and a study with fewer levels left the earlier one's
    figures beside its own tables."""
    from orchestrate.results.outdir import OutputFolder, OutputLockedError
    from orchestrate.studies.robustness import ROBUSTNESS_KINDS

    out = tmp_path / "r"
    small = dict(plant=plant_path, delay=(0.0,), seeds=1, stop_time=2.0, workers=0)
    robustness_study(out, noise=(1e-3, 1e-2), **small)
    assert (out / "bound_vs_noise.png").exists()
    with OutputFolder(out, ROBUSTNESS_KINDS):
        with pytest.raises(OutputLockedError, match=f"in use by another run \\(pid {os.getpid()}"):
            robustness_study(out, noise=(1e-3,), **small)
    assert (out / "bound_vs_noise.png").exists()          # the refused study changed nothing
    res = robustness_study(out, noise=(1e-3,), **small)
    assert sorted(p.name for p in out.iterdir()) == [".wmr-set.json", "robustness.csv", "robustness.md", "runs.csv"]
    assert res.files["csv"] == out / "robustness.csv" and len(_read(out / "runs.csv")) == 1
