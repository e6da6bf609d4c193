"""Monte-Carlo sweep: the paper's law converges from every pose; executors agree; a dead worker loses only its run."""

from __future__ import annotations

import functools
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

from orchestrate.studies.benchmark_controllers import dixon_settling_estimate, make_controller_block
from orchestrate.cli.sweep import cli_sweep
from orchestrate.studies.sweep import VOLATILE_FIELDS, SweepError, make_tasks, run_task, sweep


@pytest.fixture(scope="module")
def plant_path(built_fmus):
    return built_fmus["Kinematic"]["ME3"]


def comparable(records):
    """Run records without the fields that depend on where/how fast they ran."""
    return [{k: v for k, v in r.items() if k not in VOLATILE_FIELDS} for r in records]


# Hooks for the dead-worker tests: module level, so spawned workers can import them by name.
def killing_run(task, kill_index):
    if task["index"] == kill_index:
        os._exit(17)  # the worker process dies without a word
    return run_task(task)


def killing_once_run(task, kill_index, marker_dir):
    marker = Path(marker_dir) / f"killed-{task['index']}"
    if task["index"] == kill_index and not marker.exists():
        marker.write_text("x")
        os._exit(17)
    return run_task(task)


def _v0(gains: dict, pose) -> float:
    """V(0) of (30) of Dixon's law with ``gains`` at ``pose`` (setpoint the origin)."""
    from orchestrate.controllers import DixonGains, DixonRegulator
    reg = DixonRegulator(DixonGains(**gains), (0.0, 0.0, 0.0))
    row = np.empty(len(reg.signal_names))
    reg.signals(0.0, np.asarray(pose, dtype=float), reg.initial_state(), row)
    return float(row[reg.signal_names.index("V")])


def test_a_dixon_sweep_aligns_phase0_to_each_pose_unless_given(plant_path):
    """No phase0 given: each run's phase0 points z_d(0) along its own z(0), as the default scenario's
    ``phase0 = "aligned"`` does. Checked without aligned_phase's formula: that phase gives the smallest
    V(0) = w^2/2 + |z - z_d|^2/2 (30) over 256 phases (|z~(0)| is least when z_d(0) is parallel to z(0);
    the grid's spacing, 0.025 rad, makes its best V(0) at most ~1e-3 relatively above the true minimum,
    so the aligned phase must not exceed it). A phase0 given as a number is every run's; "aligned" is
    the default spelled out; drawn gains keep their drawn phase."""
    tasks = make_tasks(6, 3, plant=plant_path)
    grid = np.linspace(-math.pi, math.pi, 256, endpoint=False)
    for t in tasks:
        v_aligned = _v0(t["gains"], t["initial"])
        v_grid = [_v0(t["gains"] | {"phase0": float(p)}, t["initial"]) for p in grid]
        assert v_aligned <= min(v_grid) * (1 + 1e-9), (t["initial"], t["gains"]["phase0"])
        assert v_aligned < max(v_grid)      # the phase matters at this pose: the check could fail
    assert [t["gains"]["phase0"] for t in make_tasks(6, 3, plant=plant_path, gains={"phase0": "aligned"})] == \
        [t["gains"]["phase0"] for t in tasks]
    assert {t["gains"]["phase0"] for t in make_tasks(6, 3, plant=plant_path, gains={"phase0": 0.25})} == {0.25}
    drawn = make_tasks(6, 3, plant=plant_path, random_gains=True)
    assert [t["gains"]["phase0"] for t in drawn] != [t["gains"]["phase0"] for t in tasks]
    assert all("phase0" not in t["gains"] for t in make_tasks(3, 3, plant=plant_path, controller="aicardi"))


def test_tasks_are_reproducible_prefix_stable_and_inside_the_box(plant_path):
    a = make_tasks(50, 11, plant=plant_path)
    b = make_tasks(20, 11, plant=plant_path)
    c = make_tasks(20, 12, plant=plant_path)
    assert a[:20] == b
    assert [t["initial"] for t in b] != [t["initial"] for t in c]
    init = np.array([t["initial"] for t in a])
    assert np.all(np.abs(init[:, :2]) <= 2.0) and np.all(np.abs(init[:, 2]) <= math.pi)
    # stop time from the current Dixon defaults: 1.5 x the delta_d = 1 cm time, a whole number of steps
    t_end = a[0]["stop_time"]
    assert t_end >= 1.5 * dixon_settling_estimate() and abs(t_end / a[0]["step"] - round(t_end / a[0]["step"])) < 1e-9
    rg = make_tasks(30, 11, plant=plant_path, random_gains=True)
    for t in rg:  # (29) with margin: k > 2 alpha1
        assert t["gains"]["k"] > 2 * t["gains"]["alpha1"] > 0
    with pytest.raises(SweepError):
        make_tasks(0, 1, plant=plant_path)
    with pytest.raises(SweepError):
        make_tasks(5, -1, plant=plant_path)
    with pytest.raises(SweepError):
        make_tasks(5, 1, plant=plant_path, controller="pid")


@pytest.fixture(scope="module")
def sweep_200(plant_path, tmp_path_factory):
    """``(result, progress calls, folder)`` of the 200-pose sweep (seed 2024) on two worker processes,
    made once: its first 16 runs are also the process pool's side of the executors' comparison."""
    seen = []

    def progress(done, total):  # each record is on disk before it is reported
        seen.append(done)
    out = tmp_path_factory.mktemp("sweep-200") / "sweep"
    return sweep(200, 2024, out, workers=2, plant=plant_path, progress=progress), seen, out


def test_paper_law_converges_in_every_run_of_a_200_pose_sweep(sweep_200):
    """Theorem 1 on the FMU: 200 random poses (|x|, |y| <= 2 m, any heading), h = 0.05 s, two worker processes,
    default gains: every run settles to 1 cm and 1 deg. The settling time is governed by delta_d (17) reaching
    ~1 cm (dixon_settling_estimate, 42.4 s for the defaults): all runs settle before 1.15 times that."""
    res, seen, folder = sweep_200
    assert res.n == 200 and not res.failed
    assert res.converged_fraction == 1.0, [r["index"] for r in res.runs if not r["converged"]]
    st = res.settling_times
    assert np.all(st > 0) and np.max(st) <= 1.15 * dixon_settling_estimate()
    assert seen == list(range(1, 201))
    files = sorted((folder / "runs").glob("run_*.json"))
    assert len(files) == 200
    assert json.loads(files[17].read_text()) == res.runs[17]  # the record in memory is the one on disk
    summary = json.loads((folder / "sweep.json").read_text())
    assert summary["converged"] == 200 and summary["settling_time_s"]["max"] == pytest.approx(np.max(st))
    # no gains given: sweep.json names the ones that ran (DixonGains' defaults), not {}
    from dataclasses import asdict
    from orchestrate.controllers.dixon.gains import DixonGains
    assert summary["config"]["gains"] == asdict(DixonGains()) | {"phase0": "aligned"}
    assert len((folder / "runs.csv").read_text().splitlines()) == 201
    assert (folder / "settling_hist.png").stat().st_size > 0
    assert (folder / "initial_poses.png").stat().st_size > 0


def test_process_dask_and_inline_executors_give_the_same_runs(plant_path, tmp_path, sweep_200):
    """Same seed: identical records (bit for bit) from this process, two spawned processes, and a Dask
    LocalCluster of two worker processes started here, as a user would give its address. The spawned
    processes' 16 runs are the first 16 of the 200-pose sweep (the first m runs of a sweep of n > m are
    the runs of the sweep of m: the same tasks, test_tasks_are_reproducible_prefix_stable_and_inside_the_box),
    taken from its fixture instead of a pool started again for them."""
    import distributed   # a runtime dependency (dask[distributed]): no skip
    inline = sweep(16, 2024, tmp_path / "inline", workers=0, plant=plant_path, plots=False)
    procs, _, _ = sweep_200
    procs_runs = procs.runs[:16]
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        dask = sweep(16, 2024, tmp_path / "dask", workers=2, dask_address=cluster.scheduler_address,
                     plant=plant_path, plots=False)
    assert dask.config["executor"].startswith("dask") and procs.config["executor"] == "processes x2"
    assert comparable(inline.runs) == comparable(procs_runs) == comparable(dask.runs)
    assert len({r["worker"] for r in procs_runs}) == 2  # both processes did work


def test_killed_worker_run_is_reported_failed_and_the_rest_kept(plant_path, tmp_path):
    """The run with index 3 kills its worker (os._exit) every time: it is re-run alone once, then reported;
    every other run completes with the same record as an undisturbed sweep."""
    ref = sweep(10, 9, tmp_path / "ref", workers=0, plant=plant_path, plots=False)
    res = sweep(10, 9, tmp_path / "killed", workers=2, plant=plant_path, plots=False,
                run_function=functools.partial(killing_run, kill_index=3))
    assert [r["index"] for r in res.failed] == [3]
    assert res.runs[3]["status"].startswith("failed: worker process died") and res.runs[3]["attempts"] == 2
    keep = [i for i in range(10) if i != 3]
    assert comparable([res.runs[i] for i in keep]) == comparable([ref.runs[i] for i in keep])
    assert json.loads((tmp_path / "killed" / "runs" / "run_000003.json").read_text())["status"].startswith("failed")
    assert res.converged_fraction == pytest.approx(0.9)


def test_run_whose_worker_died_once_is_retried(plant_path, tmp_path):
    res = sweep(8, 9, tmp_path / "flaky", workers=2, plant=plant_path, plots=False,
                run_function=functools.partial(killing_once_run, kill_index=5, marker_dir=str(tmp_path)))
    assert not res.failed and res.runs[5]["attempts"] == 2 and res.converged_fraction == 1.0
    ref = run_task(make_tasks(8, 9, plant=plant_path)[5])
    assert comparable([res.runs[5]]) == comparable([ref | {"attempts": 2}])


def test_killed_worker_on_the_embedded_dask_cluster(plant_path, tmp_path):
    """Dask reports KilledWorker (allowed-failures 0 on the embedded cluster); the run is retried alone once,
    then reported; the rest are kept."""
    res = sweep(6, 9, tmp_path / "dask-killed", workers=2, dask_address="local", plant=plant_path, plots=False,
                run_function=functools.partial(killing_run, kill_index=2))
    assert [r["index"] for r in res.failed] == [2] and "KilledWorker" in res.runs[2]["status"]
    assert all(r["status"] == "completed" for i, r in enumerate(res.runs) if i != 2)


def test_resume_keeps_finished_runs(plant_path, tmp_path):
    first = sweep(6, 3, tmp_path / "r", workers=0, plant=plant_path, plots=False)
    again = sweep(6, 3, tmp_path / "r", workers=0, plant=plant_path, plots=False, resume=True,
                  run_function=functools.partial(killing_run, kill_index=-1))
    assert again.config["resumed"] == 6 and comparable(again.runs) == comparable(first.runs)


def test_cli_sweep(plant_path, tmp_path, capsys):
    assert cli_sweep(["--n", "3", "--seed", "1", "--workers", "0", "--out", str(tmp_path / "c"),
                      "--plant", str(plant_path), "--no-plots"]) == 0
    out = capsys.readouterr().out
    assert "3 runs, 3 converged (100.0 %)" in out
    for bad, cause in ((["--n", "0"], "positive whole number"), (["--workers", "-1"], "non-negative"),
                       (["--controller", "pid"], "unknown controller"), (["--plant", str(tmp_path / "no.fmu")], "not found"),
                       (["--step", "-0.1"], "step")):
        assert cli_sweep(bad + ["--out", str(tmp_path / "bad")]) == 2
        err = capsys.readouterr().err
        assert cause in err and len(err.strip().splitlines()) == 1
    assert cli_sweep(["--n", "many"]) == 2  # argparse's own usage error


def test_compiled_sweep_gives_the_python_sweeps_runs(plant_path, tmp_path):
    """--compiled: the C kernel on the master's native loop; every metric of every run is identical."""
    py = sweep(8, 4, tmp_path / "py", workers=0, plant=plant_path, plots=False)
    nat = sweep(8, 4, tmp_path / "nat", workers=0, plant=plant_path, plots=False, compiled=True)
    strip = lambda recs: [{k: v for k, v in r.items() if k != "task"} for r in comparable(recs)]  # noqa: E731
    assert strip(nat.runs) == strip(py.runs) and nat.config["compiled"] is True
    assert all(r["task"]["compiled"] is True for r in nat.runs) and py.converged_fraction == 1.0
    with pytest.raises(SweepError, match="dixon controller only"):
        make_tasks(2, 0, controller="aicardi", plant=plant_path, compiled=True)


def _children(pid: int) -> list[int]:
    kids = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        kids += [int(c) for c in (task / "children").read_text().split()]
    return kids


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/status").read_text().split("State:")[1].split()[0]
    except (FileNotFoundError, IndexError):
        return False
    return state != "Z"


def _descendants(pid: int) -> list[int]:
    try:
        kids = _children(pid)
    except FileNotFoundError:           # ended meanwhile
        return []
    return kids + [g for k in kids for g in _descendants(k)]


#: Each signal on the process pool; SIGTERM (the one that left workers running) on Dask. The sweep's
#: process takes SIGINT and SIGTERM through one handler (orchestrate.errors.signals_as_interrupts: both
#: raise SignalReceived, whose signum sets only the status word and the exit code, checked here on the
#: pool), and execute_dask has no branch on the signal: SIGINT on Dask ran that same path again, at the
#: cost of a Dask cluster's start (4 CPU-s).
SIGNALLED = [("processes", 2, 130), ("processes", 15, 143), ("dask", 15, 143)]


@pytest.mark.parametrize("executor, signum, code", SIGNALLED, ids=["SIGINT-processes", "SIGTERM-processes", "SIGTERM-dask"])
def test_signalled_sweep_exits_128_plus_signum_and_its_workers_end(plant_path, tmp_path, signum, code, executor):
    """A sweep on 2 worker processes (a process pool, or the embedded Dask LocalCluster: its nannies
    and their workers), signalled while its long runs are in flight: exit code 130/143 within seconds,
    one line, sweep.json written, every worker process gone and no extracted FMU left behind
    (before: SIGTERM left the pool's workers running, and a Dask sweep's)."""
    import subprocess
    import sys
    import time

    out = tmp_path / "s"
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    extra = ["--dask", "local"] if executor == "dask" else []
    # runs of 20 000 s (400 000 steps, tens of seconds each): a sweep that waited for its workers would show
    proc = subprocess.Popen([sys.executable, "-m", "orchestrate.cli", "sweep", "--n", "6", "--workers", "2", *extra,
                             "--stop-time", "20000", "--out", str(out), "--plant", str(plant_path), "--no-plots"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=dict(os.environ, TMPDIR=str(tmp)))
    t0 = time.monotonic()
    while len(list(tmp.glob("wmr-plant-*"))) < 2:   # both workers have their plant open: both runs under way
        assert proc.poll() is None and time.monotonic() - t0 < 120, proc.stderr.read() if proc.poll() else "slow"
        time.sleep(0.05)
    time.sleep(0.2)                                 # (1 s here was two workers' CPU-s each on runs already going)
    workers = [k for k in _descendants(proc.pid) if _alive(k)]      # pool workers; Dask's nannies and workers
    assert len(workers) >= 2
    t_signal = time.monotonic()
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=120)
    assert time.monotonic() - t_signal < 20, "the sweep waited for its runs"
    assert proc.returncode == code, err
    assert len(err.strip().splitlines()) == 1 and str(out) in err, err
    deadline = time.monotonic() + 10
    while any(_alive(w) for w in workers) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not [w for w in workers if _alive(w)], "worker processes outlived the sweep"
    assert not list(tmp.glob("wmr-plant-*")), "a worker left its extracted FMU behind"
    summary = json.loads((out / "sweep.json").read_text())
    assert summary["status"] == ("interrupted" if signum == 2 else "terminated") and summary["completed"] < 6
    assert summary["config"]["executor"].startswith("dask" if executor == "dask" else "processes")


@pytest.mark.parametrize("variant, compiled", [("ME3", False), ("CS3", True), ("ME2", True), ("CS2", False)])
def test_reused_instance_records_are_bit_identical_to_fresh_ones(built_fmus, variant, compiled):
    """The sweep's per-worker plant: a kept instance reset (fmi2Reset/fmi3Reset) between runs gives
    every run's record bit for bit as a plant opened for that run alone."""
    from orchestrate.cosim.master import simulate
    from orchestrate.plant.adapter import open_plant

    path = built_fmus["Kinematic"][variant]
    poses = [t["initial"] for t in make_tasks(4, 11, plant=path)]
    kept = open_plant(path)
    kept.keep_instance = True
    loop = "native" if compiled else "python"
    resets, instances = [], set()
    for pose in poses:
        if kept._kept is not None:                         # spy: the kept instance is reset, not replaced
            if not instances:
                real_reset = kept._kept.reset
                kept._kept.reset = lambda: resets.append(1) or real_reset()
            instances.add(id(kept._kept))
        ctrl = lambda: make_controller_block("dixon", {"compiled": True} if compiled else {}, (0.0, 0.0, 0.0))  # noqa: E731
        fresh = simulate(open_plant(path), ctrl(), stop_time=3.0, step=0.01, initial_pose=pose, loop=loop, solver="rk4")
        again = simulate(kept, ctrl(), stop_time=3.0, step=0.01, initial_pose=pose, loop=loop, solver="rk4")
        assert kept._kept is not None                       # the instance stayed loaded
        assert np.array_equal(fresh.data.view(np.uint64), again.data.view(np.uint64)), pose
    assert len(resets) == len(poses) - 1 and len(instances) == 1
    kept.release()


# -- the output folder: locked, one set (issue 26) ---------------------------------------------------

def test_a_second_sweep_into_a_folder_in_use_is_refused_naming_the_first(plant_path, tmp_path, capsys):
    """Before: two sweeps into one --out both exited 0, runs.csv of one beside the other's run files.
    A real sweep process holds the folder (long runs); a second sweep is refused in one line naming
    its pid; the first, stopped by SIGTERM, commits its own set whole."""
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "s"
    proc = subprocess.Popen([sys.executable, "-m", "orchestrate.cli", "sweep", "--n", "4", "--workers", "1",
                             "--stop-time", "20000", "--out", str(out), "--plant", str(plant_path), "--no-plots"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    t0 = time.monotonic()
    while not (out / ".wmr-lock").exists() or f'"pid": {proc.pid}' not in (out / ".wmr-lock").read_text():
        assert proc.poll() is None and time.monotonic() - t0 < 60, proc.stderr.read() if proc.poll() else "slow"
        time.sleep(0.05)
    capsys.readouterr()
    assert cli_sweep(["--n", "2", "--workers", "0", "--out", str(out), "--plant", str(plant_path), "--no-plots"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"is in use by another run (pid {proc.pid}" in err[0], err
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=120)
    assert proc.returncode == 143
    summary = json.loads((out / "sweep.json").read_text())
    assert summary["status"] == "terminated" and summary["config"]["n"] == 4
    assert len(list(out.glob("runs/*"))) == summary["completed"] < 4
    assert not (out / ".wmr-lock").exists() and not list(out.glob(".wmr-run-*"))


def test_a_smaller_sweep_after_a_larger_one_leaves_no_stale_run(plant_path, tmp_path):
    out = tmp_path / "s"
    sweep(5, 1, out, workers=0, plant=plant_path, plots=True, stop_time=2.0)
    assert (out / "settling_hist.png").exists()
    res = sweep(2, 1, out, workers=0, plant=plant_path, plots=False, stop_time=2.0)
    assert sorted(p.name for p in (out / "runs").iterdir()) == ["run_000000.json", "run_000001.json"]
    assert sorted(p.name for p in out.iterdir()) == [".wmr-set.json", "runs", "runs.csv", "sweep.json"]
    assert len((out / "runs.csv").read_text().splitlines()) == 3 and res.files["runs"] == out / "runs.csv"


def test_resume_takes_the_runs_of_a_sweep_killed_by_sigkill(plant_path, tmp_path):
    """A sweep ended by ``os._exit`` (what SIGKILL leaves: its staging folder, its name in the lock
    file) with three finished runs; ``resume`` takes them and runs the rest; the folder ends as one set."""
    from orchestrate.results.outdir import OutputFolder
    from orchestrate.studies.sweep import SWEEP_KINDS

    done = sweep(5, 2, tmp_path / "ref", workers=0, plant=plant_path, plots=False, stop_time=2.0)
    out = tmp_path / "s"
    pid = os.fork()
    if pid == 0:
        try:
            folder = OutputFolder(out, SWEEP_KINDS)
            folder.open()
            (folder.staging / "runs").mkdir()
            for i in range(3):
                name = f"run_{i:06d}.json"
                (folder.staging / "runs" / name).write_bytes((tmp_path / "ref" / "runs" / name).read_bytes())
        finally:
            os._exit(0)
    assert os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1]) == 0
    with pytest.warns(UserWarning, match=f"left by sweep {pid}.*3 finished runs.*3 of them kept for --resume"):
        res = sweep(5, 2, out, workers=0, plant=plant_path, plots=False, stop_time=2.0, resume=True)
    assert res.config["resumed"] == 3 and comparable(res.runs) == comparable(done.runs)
    assert sorted(p.name for p in (out / "runs").iterdir()) == [f"run_{i:06d}.json" for i in range(5)]
    assert not list(out.glob(".wmr-run-*")) and not (out / ".wmr-lock").exists()


def test_settling_figure_sets_each_peak_against_its_own_limit_on_its_own_axes():
    """Read back from matplotlib: peak |v| [m/s] and peak |omega| [rad/s] on separate axes, each with the
    default limit drawn and the count of runs above it in the title -- a peak equal to the limit is within
    it (as summary.json's limits say), a NaN peak (a diverged run) is not counted as a number."""
    import matplotlib.pyplot as plt

    from orchestrate.scenario.schema import DEFAULT_LIMITS
    from orchestrate.studies.sweep import SweepResult, settling_figure

    v_max, om_max = DEFAULT_LIMITS["v_max"], DEFAULT_LIMITS["omega_max"]
    peaks = [(0.5, 1.0), (v_max, om_max), (2.0, om_max + 0.5), (float("nan"), 0.1)]
    runs = [{"index": i, "converged": True, "status": "completed", "settling_time_s": 10.0 + i,
             "peak_abs_v_m_s": v, "peak_abs_omega_rad_s": w} for i, (v, w) in enumerate(peaks)]
    fig = settling_figure(SweepResult({"controller": "dixon"}, runs, 0.0))
    try:
        _, axv, axw = fig.axes
        assert "[m/s]" in axv.get_xlabel() and "[rad/s]" in axw.get_xlabel()
        assert "1/3 above" in axv.get_title() and "1/4 above" in axw.get_title()
        for ax, limit in ((axv, v_max), (axw, om_max)):
            assert any(list(ln.get_xdata()) == [limit, limit] for ln in ax.get_lines())
    finally:
        plt.close(fig)
