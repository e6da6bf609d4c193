"""``SimulationResult.save`` (the scripts' path) writes through the result store: a failure in the
middle of the save leaves one consistent set -- ``summary.json`` saying ``failed`` and counting exactly
the complete rows ``result.csv`` holds, those rows bit for bit the record's first rows, none of the
earlier set's files beside it, no staging folder -- never a cut CSV without a word or a mixed set.

References: the record is made here (so its rows are known independently of what is read back); the
failures are a writer that raises after two chunks (monkeypatched) and a real file-size limit
(``RLIMIT_FSIZE``, EFBIG from the kernel) in a child process.
"""

from __future__ import annotations

import errno
import json
import resource
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import orchestrate.results.store as store_module
from orchestrate.results.csvfile import read_csv
from orchestrate.results.outdir import SET_RECORD, read_set_record
from orchestrate.results.result import SimulationResult

NAMES = ("time", "x", "y", "theta", "v", "omega")


def record(n: int) -> SimulationResult:
    t = np.arange(n) * 0.001
    rng = np.random.default_rng(4)
    data = np.column_stack([t, np.exp(-t), -np.exp(-t), 0.5 * np.exp(-t), rng.standard_normal(n), rng.standard_normal(n)])
    return SimulationResult(NAMES, data, {"setpoint": (0.0, 0.0, 0.0), "stop_time": float(t[-1])})


def listing(folder):
    """The folder's files but the set's record (checked against summary.json's list in check_one_set)."""
    return sorted(p.name for p in folder.iterdir() if p.name != SET_RECORD)


def check_one_set(out, res: SimulationResult, status: str) -> int:
    s = json.loads((out / "summary.json").read_text())
    names, rows = read_csv(out / "result.csv")
    assert s["status"] == status and s["rows"] == len(rows) and names == NAMES
    assert np.array_equal(rows, res.data[:len(rows)])                   # the record's first rows, exact
    assert (out / "result.csv").read_bytes().endswith(b"\r\n")          # ends with a complete row
    assert listing(out) == sorted(s["files"])                            # nothing else: not mixed, no staging, no lock
    assert sorted(read_set_record(out)) == sorted(s["files"])            # the record proves the set it committed
    return len(rows)


def test_save_is_one_set_that_replaces_the_earlier_one(tmp_path):
    out = tmp_path / "o"
    res = record(30_000)
    files = res.save(out)                                                # plots: drawn from the envelope
    assert {"csv", "summary", "overview", "errors", "path", "commands"} <= set(files)
    assert check_one_set(out, res, "completed") == 30_000
    small = record(50)
    small.save(out, plots=False)
    assert listing(out) == ["result.csv", "summary.json"]               # the earlier plots went with their set
    assert check_one_set(out, small, "completed") == 50


def test_a_writer_failing_mid_save_leaves_a_failed_set_of_the_complete_rows(tmp_path, monkeypatch):
    out = tmp_path / "o"
    record(3000).save(out)                                               # an earlier set, with plots
    real, calls = store_module.rows_bytes, []

    def failing(rows):
        calls.append(len(rows))
        if len(calls) == 3:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(rows)

    monkeypatch.setattr(store_module, "rows_bytes", failing)
    res = record(20_000)
    with pytest.raises(OSError):
        res.save(out)
    assert check_one_set(out, res, "failed") == 2 * 4096                 # two chunks were written whole
    assert not (out / "overview.png").exists()                           # not the earlier run's plot beside it


def test_a_file_size_limit_mid_save_leaves_a_failed_set_naming_the_folder(tmp_path):
    out = tmp_path / "o"
    script = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(__import__('pathlib').Path(__file__).parent)!r})
        from test_result_save import record
        record(200_000).save({str(out)!r}, plots=False)
    """)
    limit = 3_000_000          # bytes: the CSV of 200 000 rows is ~20 MB
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit)))
    assert proc.returncode != 0
    assert f"cannot write the results into {out}" in proc.stderr
    n = check_one_set(out, record(200_000), "failed")
    assert 0 < n < 200_000 and (out / "result.csv").stat().st_size <= limit
    assert "File too large" in json.loads((out / "summary.json").read_text())["status_detail"]
