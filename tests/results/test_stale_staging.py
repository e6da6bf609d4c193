"""A run killed with SIGKILL (a real signal to a real ``wmr-cosim run`` process) leaves its staging
folder and a lock file; the next run into the folder is not blocked, says in one line what it found
(whose folder, its complete rows, where the last complete set is), removes it, and commits its own set.

Reference: the killed run's staging ``result.csv`` is read here (its complete lines counted) before the
second run; the folder's earlier set is one written by a first, completed run.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

from orchestrate.results.csvfile import read_csv


def run(*args, **kw):
    return subprocess.run([sys.executable, "-m", "orchestrate.cli", "run", *args], capture_output=True, text=True, **kw)


def test_a_killed_runs_staging_folder_is_reported_and_removed_by_the_next_run(built_fmus, tmp_path):
    out = tmp_path / "o"
    first = run("--stop-time", "2", "--no-plots", "--quiet", "--out", str(out))
    assert first.returncode == 0, first.stderr
    proc = subprocess.Popen([sys.executable, "-m", "orchestrate.cli", "run", "--compiled", "--step", "0.001",
                             "--stop-time", "100000", "--no-plots", "--quiet", "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    staging = out / f".wmr-run-{proc.pid}"
    t0 = time.monotonic()
    while not (staging / "result.csv").exists() or (staging / "result.csv").stat().st_size < 200_000:
        assert proc.poll() is None and time.monotonic() - t0 < 60, proc.stderr.read()
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    assert staging.is_dir() and (out / ".wmr-lock").exists()
    killed_rows = len(read_csv(staging / "result.csv")[1])
    assert killed_rows > 1000
    assert json.loads((out / "summary.json").read_text())["rows"] == 201     # the first run's set untouched

    second = run("--stop-time", "1", "--no-plots", "--quiet", "--out", str(out), timeout=120)
    assert second.returncode == 0, second.stderr                              # the dead run's lock blocks nothing
    lines = second.stderr.strip().splitlines()
    assert len(lines) == 1, second.stderr
    line = lines[0]
    assert line.startswith("wmr-cosim: warning: ") and str(staging) in line and f"run {proc.pid}" in line
    assert "no longer running" in line and "removed" in line
    assert f"{killed_rows} complete rows" in line                              # the complete rows it had
    assert f"last complete set in {out} is the earlier run's (completed, 201 rows)" in line
    assert not list(out.glob(".wmr-run-*"))
    assert json.loads((out / "summary.json").read_text())["rows"] == 101
    third = run("--stop-time", "1", "--no-plots", "--quiet", "--out", str(out))
    assert third.returncode == 0 and third.stderr == ""                       # nothing left to report
