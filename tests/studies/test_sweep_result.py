"""A sweep's result and its files (:mod:`orchestrate.studies.sweep_result`) from hand-made records.

No run: four records written by hand (one failed with NaN metrics, one not converged), so every
aggregate below is counted by hand. ``sweep.json`` is read with a strict JSON parser (``NaN`` is not
JSON: Python's ``json`` writes it unless the value was made ``None``).
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from orchestrate.studies.sweep import SweepResult as ReExported
from orchestrate.results.summary import jsonable
from orchestrate.studies.sweep_result import SweepResult, write_outputs


def _record(i: int, status: str = "completed", converged: bool = True, settling: float | None = 10.0, **extra):
    return {"index": i, "task": {"initial": [float(i), -float(i), 0.5]}, "status": status, "converged": converged,
            "settling_time_s": settling, "final_position_error_m": 1e-3, "attempts": 1} | extra


RECORDS = [_record(0, settling=12.0), _record(1, settling=8.0),
           _record(2, converged=False, settling=None),
           _record(3, status="failed: the closed loop diverged", converged=False, settling=None,
                   final_position_error_m=math.nan, peak_abs_v_m_s=math.inf)]


def _strict(text: str):
    def refuse(name):
        raise ValueError(f"not JSON: {name}")
    return json.loads(text, parse_constant=refuse)


def test_sweep_re_exports_the_result():
    assert ReExported is SweepResult


def test_records_are_made_json_as_the_sweep_writes_them():
    obj = {1: (np.float64(0.5), np.int64(3), np.bool_(True), Path("/a/b")), "x": [np.float32(np.nan), math.inf]}
    out = jsonable(obj)
    assert out == {"1": [0.5, 3, True, "/a/b"], "x": [None, None]}
    assert [type(v) for v in out["1"]] == [float, int, bool, str]
    _strict(json.dumps(out))


def test_the_aggregates_count_the_records():
    res = SweepResult({"controller": "dixon", "setpoint": [0.0, 0.0, 0.0]}, RECORDS, wall_time_s=2.0)
    assert res.n == 4 and [r["index"] for r in res.converged] == [0, 1]
    assert res.converged_fraction == 0.5
    assert [r["index"] for r in res.failed] == [3]
    assert res.throughput == 1.5                       # 3 completed runs in 2 s
    assert list(res.settling_times) == [12.0, 8.0]
    assert [r["index"] for r in res.worst(3)] == [2, 3, 0]   # not converged first, then the longest settling
    s = res.summary()
    assert (s["n"], s["completed"], s["converged"]) == (4, 3, 2)
    assert s["settling_time_s"]["median"] == 10.0 and s["settling_time_s"]["max"] == 12.0
    assert s["failed"] == [{"index": 3, "status": RECORDS[3]["status"]}]


def test_no_converged_run_has_no_settling_statistics():
    res = SweepResult({}, [_record(0, converged=False, settling=None)], wall_time_s=0.0)
    assert res.converged_fraction == 0.0 and math.isnan(res.throughput)
    assert set(res.summary()["settling_time_s"].values()) == {None}


def test_the_files_are_strict_json_and_one_csv_row_a_run(tmp_path):
    res = SweepResult({"controller": "dixon", "setpoint": [0.0, 0.0, 0.0]}, [jsonable(r) for r in RECORDS], 2.0)
    write_outputs(res, tmp_path, plots=False)
    assert set(res.files) == {"summary", "runs"}
    summary = _strict((tmp_path / "sweep.json").read_text())
    assert summary["converged_fraction"] == 0.5 and summary["worst"][0]["index"] == 2
    rows = list(csv.DictReader((tmp_path / "runs.csv").open()))
    assert [r["index"] for r in rows] == ["0", "1", "2", "3"]
    assert (rows[1]["x0"], rows[1]["y0"], rows[1]["theta0"]) == ("1.0", "-1.0", "0.5")
    assert rows[2]["settling_time_s"] == "" and rows[3]["final_position_error_m"] == ""   # None and NaN: empty
    assert rows[3]["peak_abs_v_m_s"] == ""


@pytest.mark.parametrize("plots, expected", [(True, {"summary", "runs", "settling_hist", "initial_poses"}),
                                             (False, {"summary", "runs"})])
def test_the_figures_are_drawn_when_asked(tmp_path, plots, expected):
    res = SweepResult({"controller": "dixon", "setpoint": [0.0, 0.0, 0.0]}, [jsonable(r) for r in RECORDS], 2.0)
    write_outputs(res, tmp_path, plots=plots)
    assert set(res.files) == expected
    for key in expected - {"summary", "runs"}:
        assert res.files[key].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
