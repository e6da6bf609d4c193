"""Row and size caps (issue 26): every path that allocates by a number the user gives refuses an
absurd one up front, exit 2 and one line naming the number of rows (or runs) and the limit, before
any run starts or any file is written -- instead of a MemoryError (44.7 GiB for ``simulate
--output-interval 1e-9``), per-run failures under a ``sweep.json`` saying completed, or a task list
of 1e12 entries."""

from __future__ import annotations

import math

import numpy as np
import pytest

from orchestrate.cli import main
from orchestrate.cosim import master
from orchestrate.cosim.master import MAX_KEPT_ROWS, SimulationConfigError, check_kept_rows
from orchestrate.studies.benchmark_controllers import BenchmarkError, BenchmarkScenario
from orchestrate.studies.sweep import MAX_RUNS, SweepError, make_tasks


def one_line(capsys, rc, *causes):
    err = capsys.readouterr().err
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("wmr-cosim: error: ") and "Traceback" not in err, err
    for cause in causes:
        assert cause in lines[0], (cause, lines[0])
    return lines[0]


def test_kept_rows_at_the_limit_pass_and_one_more_is_refused():
    # 1 s at 1/(N-1) s is exactly N rows (the start row included): allowed; at a step a little smaller
    # the run needs N + 1 rows and is refused. The count is checked against ceil(span/step) + 1.
    n = MAX_KEPT_ROWS
    assert check_kept_rows(1.0, 1.0 / (n - 1)) == n
    assert check_kept_rows(1.0, 0.3) == 5                  # 0.3, 0.6, 0.9, 1.0: a shorter last step
    assert check_kept_rows(1.0, 0.25) == 5
    with pytest.raises(SimulationConfigError, match=r"is 1e\+07 rows; at most 1e\+07 rows are kept"):
        check_kept_rows(1.0, 1.0 / n)
    for span, step in ((1e12, 0.01), (math.inf, 1.0), (1.0, 1e-300)):
        with pytest.raises(SimulationConfigError, match="rows are kept in memory"):
            check_kept_rows(span, step)
    # a step of 0 divided by zero (ZeroDivisionError), a negative span or step counted -9 rows
    for span, step in ((1.0, 0.0), (1.0, -0.1), (-1.0, 0.1), (1.0, math.nan), (math.nan, 0.1)):
        with pytest.raises(SimulationConfigError, match="a record needs a step > 0 and a span >= 0"):
            check_kept_rows(span, step)
    assert check_kept_rows(0.0, 0.1) == 1                 # the start row only


def test_simulate_output_interval_1e_9_is_refused_naming_rows_and_limit(tmp_path, capsys, built_fmus):
    out = tmp_path / "out"
    rc = main(["simulate", str(built_fmus["Kinematic"]["ME2"]), "--output-interval", "1e-9", "--no-plots",
               "--out", str(out)])
    one_line(capsys, rc, "1e+09 rows", "at most 1e+07 rows", "a larger output interval")
    assert not out.exists() or not any(out.iterdir())


def test_simulate_below_the_cap_still_runs(tmp_path, capsys, built_fmus, monkeypatch):
    # The cap is read when the run is checked: at 101 rows allowed, 1 s at 0.01 s runs; at 100 it is refused.
    monkeypatch.setattr(master, "MAX_KEPT_ROWS", 101)
    argv = ["simulate", str(built_fmus["Kinematic"]["ME2"]), "--stop-time", "1", "--output-interval", "0.01",
            "--no-plots", "--output-file", str(tmp_path / "r.csv")]
    assert main(argv) == 0
    capsys.readouterr()
    assert len((tmp_path / "r.csv").read_text().splitlines()) == 102          # header + 101 rows
    monkeypatch.setattr(master, "MAX_KEPT_ROWS", 100)
    one_line(capsys, main(argv[:-1] + [str(tmp_path / "r2.csv")]), "is 101 rows; at most 100 rows")


def test_the_master_refuses_before_allocating(built_fmus):
    from orchestrate.controllers.dixon.regulator import DixonRegulator
    from orchestrate.plant.adapter import open_plant
    plant = open_plant(built_fmus["Kinematic"]["ME3"])
    try:
        with pytest.raises(SimulationConfigError, match=r"1e\+12 s at a step of 0.01 s is 1e\+14 rows"):
            master.simulate(plant, DixonRegulator(), stop_time=1e12, step=0.01)
    finally:
        plant.close()


def test_benchmark_scenario_stop_time_1e12_is_refused(tmp_path, capsys, built_fmus):
    with pytest.raises(BenchmarkError, match=r"scenario 'far': 1e\+12 s at a step of 0.01 s is 1e\+14 rows"):
        BenchmarkScenario("far", (1.0, 0.0, 0.0), stop_time=1e12, step=0.01)
    p = tmp_path / "s.toml"
    p.write_text("[[scenario]]\nname = 'far'\ninitial = [1, 0, 0]\nstop_time = 1e12\nstep = 0.01\n")
    rc = main(["benchmark-controllers", "--plant", str(built_fmus["Kinematic"]["ME3"]), "--scenarios", str(p),
               "--out", str(tmp_path / "b"), "--no-plots"])
    one_line(capsys, rc, "1e+14 rows", "at most 1e+07 rows")


@pytest.mark.parametrize("pose, needle", [((1.0, "0", 0.0), "must be 3 numbers"),
                                          ((1.0, math.nan, 0.0), "must be finite"),
                                          ((1.0, 0.0), "must be 3 numbers, got 2")])
def test_benchmark_scenario_poses_are_checked(pose, needle):
    with pytest.raises(BenchmarkError, match=needle):
        BenchmarkScenario("p", pose)


def test_sweep_stop_time_1e12_is_refused_before_any_run(tmp_path, capsys, built_fmus):
    out = tmp_path / "sw"
    rc = main(["sweep", "--n", "3", "--stop-time", "1e12", "--plant", str(built_fmus["Kinematic"]["ME3"]),
               "--out", str(out), "--workers", "0", "--no-plots"])
    one_line(capsys, rc, "run 0:", "1e+12 s at a step of 0.05 s", "at most 1e+07 rows")
    assert not (out / "sweep.json").exists()


def test_sweep_n_over_the_cap_is_refused_without_building_the_tasks(tmp_path, capsys, built_fmus):
    rc = main(["sweep", "--n", str(10**12), "--plant", str(built_fmus["Kinematic"]["ME3"]),
               "--out", str(tmp_path / "sw"), "--workers", "0", "--no-plots"])
    one_line(capsys, rc, f"number of runs {10**12} is more than the {MAX_RUNS}")
    assert len(make_tasks(3, 0)) == 3 and len(make_tasks(np.int64(2), 0)) == 2
    for n, needle in ((MAX_RUNS + 1, "is more than"), (0, "must be a positive whole number"),
                      (2.0, "must be a positive whole number, got 2.0"), (True, "got True")):
        with pytest.raises(SweepError, match=needle):
            make_tasks(n, 0)
