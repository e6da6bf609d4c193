"""The result store in-process: result.mat in the Dymola/OpenModelica layout (read back by the
project's reader, scipy and DyMat, an independent reader of those tools' files, bit for bit equal to
result.csv), the streamed summary against the one of the whole record (the plot decimation's exact
min/max envelope: test_plot_envelope.py), a disk error while two files stream, and the set replacing an earlier one."""

from __future__ import annotations

import errno
import json
import os

import DyMat
import numpy as np
import pytest
import scipy.io

from orchestrate.cli import main
from orchestrate.results.csvfile import read_csv
from orchestrate.results.reference_io import read_dymola_mat
from orchestrate.results.result import SimulationResult, fitted_rate, settling_time
from orchestrate.results.store import ResultStore, StoreWriteError
from orchestrate.results.summary import RunningSummary


@pytest.fixture(scope="module")
def both(built_fmus, tmp_path_factory):
    out = tmp_path_factory.mktemp("both")
    assert main(["run", "--out", str(out), "--format", "both", "--no-plots", "--quiet"]) == 0
    return out


def test_result_mat_holds_the_csv_rows_bit_for_bit(both):
    names, data = read_csv(both / "result.csv")
    ours = read_dymola_mat(both / "result.mat")
    dy = DyMat.DyMatFile(str(both / "result.mat"))
    assert np.array_equal(ours.time, data[:, 0]) and np.array_equal(dy.abscissa("x", valuesOnly=True), data[:, 0])
    for j, n in enumerate(names[1:], 1):
        assert np.array_equal(ours.signals[n], data[:, j]), n
        assert np.array_equal(dy.data(n), data[:, j]), n
    assert dy.description("x") == "[m]" and dy.description("theta") == "[rad]"
    m = scipy.io.loadmat(both / "result.mat")
    assert m["data_2"].shape == (len(names), len(data))              # binTrans: one column per time point
    assert [r.rstrip() for r in m["Aclass"]] == ["Atrajectory", "1.1", "", "binTrans"]
    assert m["dataInfo"].shape == (4, len(names)) and list(m["dataInfo"][:, 0]) == [0, 1, 0, -1]


def test_mat_only_run_writes_no_csv(built_fmus, tmp_path):
    out = tmp_path / "m"
    assert main(["run", "--out", str(out), "--format", "mat", "--stop-time", "2", "--no-plots", "--quiet"]) == 0
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == ["result.mat", "scenario.toml",
                                                                                   "summary.json"]
    assert json.loads((out / "summary.json").read_text())["rows"] == len(read_dymola_mat(out / "result.mat").time) == 201


def test_streamed_summary_equals_the_whole_record_statistics():
    """Chunked accumulation against np.polyfit / the whole-array settling time (independent code paths)."""
    rng = np.random.default_rng(3)
    t = np.arange(100_001) * 0.01
    e = np.exp(-0.37 * t) * (1 + 0.1 * np.sin(7 * t))
    names = ("time", "x", "y", "theta", "v", "omega")
    data = np.column_stack([t, e, -0.5 * e, 0.3 * e, rng.standard_normal(len(t)), rng.standard_normal(len(t))])
    acc = RunningSummary(names, decay_floor=1e-9)
    cuts = np.sort(rng.integers(0, len(t), 40))
    for chunk in np.split(data, cuts):
        acc.update(chunk)
    last_out = int(np.flatnonzero((np.hypot(data[:, 1], data[:, 2]) > 0.01) | (np.abs(data[:, 3]) > np.radians(1)))[-1])
    for split in ([last_out + 1], [last_out], [last_out + 2]):    # a chunk ending at, before, after the last row outside
        edge = RunningSummary(names, decay_floor=1e-9)
        for chunk in np.split(data, split):
            edge.update(chunk)
        assert edge.settling_time() == t[last_out + 1], split
    tail = RunningSummary(names)                                  # outside the band again at the end: None
    tail.update(data)
    tail.update(np.r_[[[t[-1] + 0.01, 1.0, 0.0, 0.0, 0.0, 0.0]]])
    assert tail.settling_time() is None
    worst = np.max(np.abs(data[:, 1:4]), axis=1)
    assert acc.fitted_rate() == pytest.approx(fitted_rate(t, worst, floor=1e-9), rel=1e-10)
    pos = np.hypot(data[:, 1], data[:, 2])
    assert acc.settling_time() == settling_time(t, pos, data[:, 3])
    assert acc.rows == len(t)
    s = acc.summary("completed", {})
    assert s["peak_abs_v"] == np.max(np.abs(data[:, 4])) and s["final_time"] == t[-1]


def test_a_disk_error_in_the_second_file_cuts_both_back(tmp_path, monkeypatch):
    """result.mat's raw record refuses bytes: result.csv is cut to the same rows, summary says so."""
    names = ("time", "x", "y", "theta")
    rows = np.column_stack([np.arange(100) * 0.1, np.ones((100, 3))])
    real_write = os.write
    budget = {"raw": 8 * 4 * 60 + 17}      # 60 rows and a bit

    def write(fd, data):
        if os.readlink(f"/proc/self/fd/{fd}").endswith("record.f64"):
            if budget["raw"] <= 0:
                raise OSError(errno.ENOSPC, "No space left on device")
            data = bytes(data)[:budget["raw"]]
            budget["raw"] -= len(data)
        return real_write(fd, data)

    out = tmp_path / "o"
    with pytest.raises(StoreWriteError, match=f"cannot write the results into {out}: No space left on device"):
        with ResultStore(out, plots=False, formats=("csv", "mat")) as store:
            store.start(names, {"stop_time": 10.0}, 100)
            monkeypatch.setattr(os, "write", write)
            store.write(rows)
    monkeypatch.undo()
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "failed" and s["rows"] == 60
    assert np.array_equal(read_csv(out / "result.csv")[1], rows[:60])
    assert np.array_equal(read_dymola_mat(out / "result.mat").signals["x"], rows[:60, 1])


def test_a_new_set_replaces_the_earlier_one_whole(built_fmus, tmp_path):
    out = tmp_path / "o"
    assert main(["run", "--out", str(out), "--stop-time", "2", "--format", "both", "--quiet"]) == 0
    assert (out / "overview.png").exists() and (out / "result.mat").exists()
    assert main(["run", "--out", str(out), "--stop-time", "1", "--no-plots", "--quiet"]) == 0
    left = sorted(p.name for p in out.iterdir() if not p.name.startswith("."))
    assert left == ["result.csv", "scenario.toml", "summary.json"]     # no plot or MAT file of the earlier run
    assert json.loads((out / "summary.json").read_text())["rows"] == len(SimulationResult.from_csv(out / "result.csv")) == 101


def test_a_signal_during_the_commit_waits_for_the_whole_set(tmp_path, monkeypatch):
    """SIGTERM at the first rename of the commit: held back until the new set is complete in the folder
    (the earlier set, written by a store, had an overview.png: it goes with its set)."""
    import signal

    import orchestrate.results.outdir as outdir_module
    from orchestrate.errors import SignalReceived, signals_as_interrupts

    out = tmp_path / "o"
    rows = np.column_stack([np.arange(10) * 0.1, np.zeros((10, 3))])
    with ResultStore(out, plots=False) as store:         # the earlier set
        store.add_text("overview.png", "an earlier run's plot")
        store.start(("time", "x", "y", "theta"), {"stop_time": 1.0}, 10)
        store.write(rows[:5])
        store.finish("completed", {})
    real, sent = os.replace, []

    def signalled(src, dst):
        if not sent:
            sent.append(dst)
            os.kill(os.getpid(), signal.SIGTERM)       # arrives in the middle of the commit
        return real(src, dst)

    monkeypatch.setattr(outdir_module.os, "replace", signalled)
    with signals_as_interrupts(), pytest.raises(SignalReceived):
        with ResultStore(out, plots=False) as store:
            store.add_text("scenario.toml", "x = 1\n")
            store.start(("time", "x", "y", "theta"), {"stop_time": 1.0}, 10)
            store.write(rows)
            store.finish("completed", {})
    monkeypatch.undo()
    assert sent
    left = sorted(p.name for p in out.iterdir() if not p.name.startswith("."))
    assert left == ["result.csv", "scenario.toml", "summary.json"]
    assert json.loads((out / "summary.json").read_text())["rows"] == 10


def test_plots_of_a_long_run_get_the_decimated_rows_and_the_whole_summary(built_fmus, tmp_path, monkeypatch):
    """60 000 rows: the plots draw a few thousand rows (every bin's extremes) but the summary panel shows
    the summary.json of all rows."""
    import orchestrate.results.plots as plots

    seen = {}
    real = plots.plot_result

    def spy(res, out_dir, only=None):
        seen["rows"], seen["summary"] = len(res), res.summary()
        return real(res, out_dir, only)

    monkeypatch.setattr(plots, "plot_result", spy)
    out = tmp_path / "o"
    assert main(["run", "--compiled", "--stop-time", "60", "--step", "0.001", "--out", str(out), "--quiet"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["rows"] == 60001 and seen["rows"] < 20000
    assert seen["summary"]["rows"] == 60001
    assert seen["summary"]["fitted_decay_rate"] == s["fitted_decay_rate"]
    pngs = sorted(p.name for p in out.glob("*.png"))    # the overview composed of the panels' pixels
    assert pngs == ["commands.png", "errors.png", "lyapunov.png", "oscillator.png", "overview.png", "path.png"]
    assert sorted(s["files"]) == sorted(pngs + ["result.csv", "scenario.toml", "summary.json"])


