"""`wmr-cosim run` in a child process, stopped by SIGINT, SIGTERM, SIGHUP or SIGKILL at random moments
(while rows stream, while the plots are saved), two runs into one folder, a file size limit
(``ulimit -f``) and a 1e6 s horizon -- each time with what is on disk checked against a run that
was left alone: the rows on disk are the reference's first rows bit for bit, ``summary.json``
says how the run ended and how many rows ``result.csv`` holds, no staging or ``wmr-plant-*``
folder is left behind, and the exit code is 128 + the signal number (2 for a full disk).

The moments are drawn from a seeded generator; a failure prints the seed and the delay.
"""

from __future__ import annotations

import json
import os
import random
import re
import resource
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from orchestrate.cli import main
from orchestrate.results.csvfile import read_csv
from orchestrate.results.store import STAGING_PREFIX

SEED = int(os.environ.get("WMR_SIGNAL_SEED", "15"))
KINEMATIC = ["--initial", "-1", "-1", "1.5707963267948966", "--step", "0.001"]
LOOPS = {"python": ["--loop", "python"], "native": ["--compiled", "--loop", "native", "--plant", "Kinematic_CS3.fmu"]}


@pytest.fixture(scope="module")
def reference(built_fmus, tmp_path_factory):
    """The first 3001 rows (3 s at 1 kHz) of each loop, from runs left alone (in this process)."""
    ref = {}
    for loop, args in LOOPS.items():
        out = tmp_path_factory.mktemp(f"ref-{loop}")
        assert main(["run", *KINEMATIC, *args, "--stop-time", "3", "--out", str(out), "--no-plots", "--quiet"]) == 0
        ref[loop] = read_csv(out / "result.csv")[1]
    return ref


def _child(out: Path, args: list[str], tmp: Path, **kw) -> subprocess.Popen:
    tmp.mkdir(exist_ok=True)
    env = dict(os.environ, TMPDIR=str(tmp), PYTHONUNBUFFERED="1")
    return subprocess.Popen([sys.executable, "-m", "orchestrate.cli", "run", *args, "--out", str(out), "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, text=True, **kw)


def _staging(out: Path, pid: int) -> Path:
    return out / f"{STAGING_PREFIX}{pid}"


def _wait_for(cond, proc, what: str, timeout: float = 120.0) -> None:
    t0 = time.monotonic()
    while not cond():
        if proc.poll() is not None:
            raise AssertionError(f"the run ended (exit {proc.returncode}) before {what}: {proc.stderr.read()}")
        if time.monotonic() - t0 > timeout:
            proc.kill()
            raise AssertionError(f"no {what} within {timeout} s")
        time.sleep(0.01)


def _rows_streaming(out: Path, proc) -> bool:
    csv = _staging(out, proc.pid) / "result.csv"
    return csv.exists() and csv.stat().st_size > 200


def _check_prefix(data: np.ndarray, ref: np.ndarray) -> None:
    """The rows on disk are the run-alone rows, bit for bit, as far as both go."""
    n = min(len(data), len(ref))
    assert n > 0
    assert np.array_equal(data[:n].view(np.uint64), ref[:n].view(np.uint64))


def _check_clean(out: Path, tmp: Path, pid: int) -> None:
    assert not _staging(out, pid).exists(), "staging folder left behind"
    assert not list(tmp.glob("wmr-plant-*")), "extracted FMU folder left behind"


SIGNALS = [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated"), (signal.SIGHUP, 129, "terminated")]
#: The longest delay [s] from the first rows on disk to the signal (stream, SIGKILL), per loop. What the moment
#: falls on is the run's cycle of computing and writing a chunk of rows; the native loop goes through it
#: every few ms (~900 000 rows/s on an idle machine), so 0.3 s are already ~270 000 rows and hundreds of
#: chunks, where 1.5 s were 1.3 million rows to write and read back (4 CPU-s a test). Each delay is the
#: same fraction of its range as before (same seeds).
STREAM_DELAY = {"python": 1.5, "native": 0.3}
KILL_DELAY = {"python": 1.0, "native": 0.2}


@pytest.mark.parametrize("loop", sorted(LOOPS))
@pytest.mark.parametrize("signum, code, word", SIGNALS, ids=[s[0].name for s in SIGNALS])
def test_signal_while_rows_stream_leaves_a_consistent_set(reference, tmp_path, loop, signum, code, word):
    rng = random.Random(f"{SEED}-{loop}-{signum}")
    delay = rng.uniform(0.0, STREAM_DELAY[loop])
    out = tmp_path / "out"
    proc = _child(out, [*KINEMATIC, *LOOPS[loop], "--stop-time", "100000", "--no-plots"], tmp_path / "tmp")
    _wait_for(lambda: _rows_streaming(out, proc), proc, "rows on disk")
    time.sleep(delay)
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=120)
    ctx = f"seed {SEED}, delay {delay:.3f} s, stderr {err!r}"
    assert proc.returncode == code, ctx
    assert len(err.strip().splitlines()) == 1 and word in err, ctx
    s = json.loads((out / "summary.json").read_text())
    names, data = read_csv(out / "result.csv")
    assert s["status"] == word and s["rows"] == len(data) > 0, ctx
    kept = re.search(r"; (\d+) rows kept", err)                  # every row the run computed is on disk
    assert kept and int(kept[1]) == s["rows"], ctx
    assert (out / "result.csv").read_bytes().endswith(b"\r\n")
    assert sorted(s["files"]) == ["result.csv", "scenario.toml", "summary.json"]
    _check_prefix(data, reference[loop])
    assert s["final_time"] == data[-1, 0]
    _check_clean(out, tmp_path / "tmp", proc.pid)


@pytest.fixture(scope="module")
def earlier_set(built_fmus, tmp_path_factory):
    """A full set with plots (a 2 s run, in this process), made once and copied into each folder that
    needs one: ``copytree`` keeps each file's size and nanosecond time, the proof the folder's record
    holds, so the copy is that earlier run's set to the next run (orchestrate.results.outdir)."""
    out = tmp_path_factory.mktemp("earlier") / "out"
    assert main(["run", "--stop-time", "2", "--out", str(out), "--quiet"]) == 0
    return out


@pytest.mark.parametrize("signum, code, word", SIGNALS[:2], ids=["SIGINT", "SIGTERM"])
def test_signal_while_the_plots_are_saved(earlier_set, tmp_path, signum, code, word):
    """A signal in the save: all rows stay, summary.json says the save was stopped, no plot of the
    earlier run is left beside the new files."""
    out = tmp_path / "out"
    shutil.copytree(earlier_set, out)                                              # an earlier run's full set
    assert (out / "overview.png").exists()
    rng = random.Random(f"{SEED}-save-{signum}")
    delay = rng.uniform(0.0, 0.3)
    proc = _child(out, ["--stop-time", "20"], tmp_path / "tmp")
    _wait_for(lambda: any(_staging(out, proc.pid).glob("*.png")), proc, "a plot in the staging folder")
    time.sleep(delay)
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=120)
    ctx = f"seed {SEED}, delay {delay:.3f} s, stderr {err!r}"
    s = json.loads((out / "summary.json").read_text())
    names, data = read_csv(out / "result.csv")
    if proc.returncode == 0:          # the signal came after the commit: a completed run, nothing mixed
        pytest.skip(f"the save finished before the signal ({ctx})")
    assert proc.returncode == code, ctx
    assert s["status"] == word and "saving the plots" in s["status_detail"], ctx
    assert s["rows"] == len(data) == 2001
    on_disk = sorted(p.name for p in out.iterdir() if not p.name.startswith("."))
    assert on_disk == sorted(s["files"]), "files of the earlier run mixed with the new ones"
    _check_clean(out, tmp_path / "tmp", proc.pid)


@pytest.mark.parametrize("loop", sorted(LOOPS))
def test_sigkill_leaves_the_csv_readable_and_the_earlier_set_intact(reference, tmp_path, loop):
    out = tmp_path / "out"
    assert main(["run", "--stop-time", "1", "--out", str(out), "--no-plots", "--quiet"]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file() and not p.name.startswith(".")}
    delay = random.Random(f"{SEED}-kill-{loop}").uniform(0.0, KILL_DELAY[loop])
    proc = _child(out, [*KINEMATIC, *LOOPS[loop], "--stop-time", "100000", "--no-plots"], tmp_path / "tmp")
    _wait_for(lambda: _rows_streaming(out, proc), proc, "rows on disk")
    time.sleep(delay)
    proc.kill()
    proc.communicate(timeout=60)
    after = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file() and not p.name.startswith(".")}
    assert after == before, "the earlier run's files changed"
    names, data = read_csv(_staging(out, proc.pid) / "result.csv")
    assert names[0] == "time"
    _check_prefix(data, reference[loop])
    # the next run into the folder takes the lock the killed one held (the kernel released it)
    assert main(["run", "--stop-time", "1", "--out", str(out), "--no-plots", "--quiet"]) == 0


def test_second_run_into_the_same_folder_exits_2_naming_the_other(built_fmus, tmp_path):
    out = tmp_path / "out"
    first = _child(out, [*KINEMATIC, "--loop", "python", "--stop-time", "100000", "--no-plots"], tmp_path / "tmp")
    _wait_for(lambda: _rows_streaming(out, first), first, "rows on disk")
    second = subprocess.run([sys.executable, "-m", "orchestrate.cli", "run", "--stop-time", "1", "--out", str(out),
                             "--no-plots", "--quiet"], capture_output=True, text=True, timeout=120)
    first.send_signal(signal.SIGINT)
    first.communicate(timeout=60)
    assert second.returncode == 2
    lines = second.stderr.strip().splitlines()
    assert len(lines) == 1 and str(out) in lines[0] and f"pid {first.pid}" in lines[0], lines
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "interrupted"                        # the first run's set, alone
    assert s["rows"] == len(read_csv(out / "result.csv")[1])
    assert "stop_time = 100000" in (out / "scenario.toml").read_text().replace(".0", "")


def test_file_size_limit_exits_2_naming_the_folder(built_fmus, tmp_path):
    """``ulimit -f 200``: the CSV stops at its last complete row, summary.json says failed and how many."""
    out = tmp_path / "out"
    limit = 200 * 1024

    def cap():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    proc = _child(out, ["--stop-time", "30", "--no-plots"], tmp_path / "tmp", preexec_fn=cap)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and str(out) in lines[0] and "File too large" in lines[0], lines
    raw = (out / "result.csv").read_bytes()
    assert len(raw) <= limit and raw.endswith(b"\r\n")
    names, data = read_csv(out / "result.csv")
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "failed" and s["rows"] == len(data) > 0
    ref = tmp_path / "ref"
    assert main(["run", "--stop-time", "30", "--out", str(ref), "--no-plots", "--quiet"]) == 0
    assert raw == (ref / "result.csv").read_bytes()[:len(raw)]
    _check_clean(out, tmp_path / "tmp", proc.pid)


def _peak_kb(pid: int) -> int:
    """The process's peak resident memory (``VmHWM``) [kB]."""
    status = Path(f"/proc/{pid}/status").read_text()
    return int(next(line for line in status.splitlines() if line.startswith("VmHWM")).split()[1])


def _csv_at_least(out: Path, proc, size: int) -> bool:
    csv = _staging(out, proc.pid) / "result.csv"
    return csv.exists() and csv.stat().st_size >= size


#: Bytes of result.csv on disk (~280 bytes a row) when the peak memory is read: once the run's start-up
#: allocations are done (measured: they end before 20 MB), and again 72 MB (~255 000 rows) later.
#: Streaming, the peak stays put between the two (measured +0.1 MB over 220 MB of rows); a run that
#: keeps its rows in memory grows ~115 bytes a row (measured with keep=True: 50 MB/s at 435 000 rows/s),
#: ~28 MB here.
CSV_FIRST, CSV_SECOND, GROWTH_KB = 24_000_000, 96_000_000, 12_000


def test_a_1e6_s_horizon_runs_in_bounded_memory_and_stops_cleanly(built_fmus, tmp_path):
    """1e8 rows would be 10 GB in memory: the run streams, its peak memory stays small and does not grow
    with the rows written, SIGINT then leaves the rows computed so far, all of them on disk.

    The peak is read at two amounts of rows on disk, not after a few seconds: 3 s of this run are
    ~2.7 million rows on an idle machine (760 MB to write and read back, 10 CPU-s), and at 3 s a run
    keeping its rows in memory was still under the 400 MB bound (190 MB): its growth shows it."""
    out = tmp_path / "out"
    proc = _child(out, ["--compiled", "--plant", "Kinematic_CS3.fmu", "--stop-time", "1e6", "--step", "0.01"],
                  tmp_path / "tmp")
    _wait_for(lambda: _csv_at_least(out, proc, CSV_FIRST), proc, f"{CSV_FIRST} bytes of rows on disk")
    first_kb = _peak_kb(proc.pid)
    _wait_for(lambda: _csv_at_least(out, proc, CSV_SECOND), proc, f"{CSV_SECOND} bytes of rows on disk")
    peak_kb = _peak_kb(proc.pid)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    s = json.loads((out / "summary.json").read_text())
    names, data = read_csv(out / "result.csv")
    assert s["status"] == "interrupted" and s["rows"] == len(data) > 4096
    assert peak_kb < 400_000, f"peak memory {peak_kb} kB"
    assert peak_kb - first_kb < GROWTH_KB, f"peak memory grew from {first_kb} to {peak_kb} kB with the rows"
    np.testing.assert_array_equal(data[:, 0], np.arange(len(data)) * 0.01)
    _check_clean(out, tmp_path / "tmp", proc.pid)
