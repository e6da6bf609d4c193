"""The tuned benchmark: the seeded search is reproducible, tuned rows respect the limits, clipping is the
flagged last resort, the Pareto fronts are the non-dominated points; tiny budgets and short horizons."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from orchestrate.cli.benchmark_controllers import cli_benchmark_controllers
from orchestrate.controllers.baselines.canudas_sordalen import CanudasSordalenRegulator
from orchestrate.controllers.saturation import LimitError, SaturatedBlock
from orchestrate.studies.benchmark_controllers import BenchmarkError, BenchmarkScenario
from orchestrate.studies.tuning import (SEARCH_SPACES, gains_of, pareto_front, run_cost, tune_controllers,
                                        tuned_benchmark)

SCENARIOS = [BenchmarkScenario("near", (-0.3, 0.2, 0.4), stop_time=10.0, step=0.05),
             BenchmarkScenario("spin", (0.0, 0.0, 1.0), stop_time=10.0, step=0.05)]
LAWS = ["canudas_sordalen", "dixon"]


@pytest.fixture(scope="module")
def plant_path(built_fmus):
    return built_fmus["Kinematic"]["ME3"]


def _points(tuning):
    return {law: [(e["point"], e["score_s"], e["peak_abs_v_m_s"]) for e in rec["evaluations"]]
            for law, rec in tuning["laws"].items()}


def test_search_is_reproducible_by_seed_on_any_executor(plant_path):
    kw = dict(limits=(0.3, 1.0), budget=4)
    a = tune_controllers(LAWS, SCENARIOS, plant_path, seed=3, workers=0, **kw)
    b = tune_controllers(LAWS, SCENARIOS, plant_path, seed=3, workers=2, **kw)
    c = tune_controllers(LAWS, SCENARIOS, plant_path, seed=4, workers=0, **kw)
    assert _points(a) == _points(b)
    assert {law: r["best"] for law, r in a["laws"].items()} == {law: r["best"] for law, r in b["laws"].items()}
    pa, pc = _points(a), _points(c)
    assert all(pa[law][0] == pc[law][0] for law in LAWS)  # evaluation 0: the default gains, whatever the seed
    assert all(pa[law][1:] != pc[law][1:] for law in LAWS)
    for law in LAWS:
        assert len(a["laws"][law]["evaluations"]) == 4
        for e in a["laws"][law]["evaluations"]:
            for p in SEARCH_SPACES[law]:
                assert p.lo <= e["point"][p.name] <= p.hi


def test_tuned_rows_respect_the_limits_and_are_the_best_feasible_point(plant_path, tmp_path):
    limits = (0.3, 1.0)
    res = tuned_benchmark(plant_path, SCENARIOS, tmp_path / "t", controllers=LAWS, limits=limits, budget=6, seed=1,
                          workers=0)
    t = res.tuning
    for law in LAWS:
        rec = t["laws"][law]
        assert not rec["limited"], law
        feasible = [e for e in rec["evaluations"] if e["feasible"]]
        # independent of the search's own bookkeeping: the lowest J among the points whose every run kept the limits
        ok = [e for e in rec["evaluations"] if all(r["peak_abs_v_m_s"] <= limits[0] and r["peak_abs_omega_rad_s"] <= limits[1]
                                                  for r in e["runs"].values())]
        assert [e["evaluation"] for e in ok] == [e["evaluation"] for e in feasible]
        worst = [max(r["settling_time_s"] if r["settling_time_s"] is not None else math.inf for r in e["runs"].values())
                 for e in ok]
        # no feasible point settles faster than the chosen one (None: none settles on both within 10 s)
        assert rec["best"]["worst_settling_s"] == (min(worst) if min(worst) < math.inf else None)
        # and J, recomputed here from the runs' figures, is lowest at the chosen point among the feasible ones
        J = [max(_cost(r, 10.0) for r in e["runs"].values()) for e in ok]
        assert len(ok) >= 2 and rec["best"]["score_s"] == pytest.approx(min(J), rel=1e-12)
        best = next(e for e in rec["evaluations"] if e["evaluation"] == rec["best"]["evaluation"])
        for sc in SCENARIOS:
            row = res.table.row(sc.name, law)
            assert row["peak_abs_v_m_s"] <= limits[0] * 1.01 and row["peak_abs_omega_rad_s"] <= limits[1] * 1.01
            assert row["within_limits"] is True and row["limited"] is False
            assert row["peak_abs_v_m_s"] == best["runs"][sc.name]["peak_abs_v_m_s"]  # the table re-runs the same point
            for name, value in gains_of(law, best["point"]).items():
                assert row["gains"][name] == pytest.approx(value, rel=1e-12)
    out = tmp_path / "t"
    disk = json.loads((out / "tuning.json").read_text())
    assert disk["seed"] == 1 and disk["laws"]["dixon"]["bounds"]["alpha0"] == [0.2, 20.0]
    with open(out / "pareto.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2 * 6
    with open(out / "benchmark.csv") as f:
        table = list(csv.DictReader(f))
    assert json.loads(table[0]["gains"]) == res.table.rows[0]["gains"] and table[0]["limited"] == "False"
    assert (out / "pareto.png").stat().st_size > 0


def _cost(run, stop_time):
    if run["settling_time_s"] is not None:
        return run["settling_time_s"]
    e = max(run["final_position_error_m"] / 0.01, run["final_heading_error_rad"] / math.radians(1.0), 1.0)
    return stop_time * (1.0 + math.log10(e))


def test_clipping_only_when_no_point_respects_the_limits(plant_path, tmp_path):
    """Limits no gain in the box can meet from 'near' (v_max 1 mm/s): the law is searched again clipped,
    flagged limited, and its rows' peaks are the limits exactly."""
    limits = (1e-3, 0.02)
    res = tuned_benchmark(plant_path, SCENARIOS[:1], tmp_path / "c", controllers=["canudas_sordalen"], limits=limits,
                          budget=2, seed=0, workers=0, plots=False)
    rec = res.tuning["laws"]["canudas_sordalen"]
    assert rec["limited"] and rec["best"]["clipped"]
    assert [e["clipped"] for e in rec["evaluations"]] == [False, False, True, True]
    row = res.table.rows[0]
    assert row["limited"] is True and row["peak_abs_v_m_s"] == limits[0] and row["peak_abs_omega_rad_s"] <= limits[1]
    assert "clipped" in res.table.files["markdown"].read_text()


def test_pareto_front_is_the_set_of_non_dominated_points():
    rng = np.random.default_rng(0)
    pts = [tuple(p) for p in rng.uniform(0, 1, (60, 2))]
    brute = {i for i, p in enumerate(pts)
             if not any(q[0] <= p[0] and q[1] <= p[1] and q != p for q in pts)}
    front = pareto_front(pts)
    assert set(front) == brute
    assert [pts[i][0] for i in front] == sorted(pts[i][0] for i in front)


def test_pareto_front_drops_points_dominated_through_a_tie():
    """Points on a small integer grid, so many share one coordinate: (2, 1) is dominated by (1, 1) though
    their second coordinates tie. Brute force from the definition -- q dominates p if q <= p in both and
    q != p -- and of exact duplicates only the first is kept (the docstring's "ties keep the first")."""
    rng = np.random.default_rng(4)
    for _ in range(20):
        pts = [tuple(float(c) for c in p) for p in rng.integers(0, 4, (25, 2))]
        brute = {i for i, p in enumerate(pts)
                 if not any(q[0] <= p[0] and q[1] <= p[1] and q != p for q in pts) and pts.index(p) == i}
        assert set(pareto_front(pts)) == brute, pts
    assert pareto_front([(1.0, 1.0), (2.0, 1.0), (1.0, 2.0), (1.0, 1.0)]) == [0]


@pytest.fixture(scope="module")
def small_search(plant_path):
    """Two laws, one short scenario, budget 6 (3 global points per law: the two anchors and one random draw);
    limits between the laws' peaks of |v| and |omega|, so some points are infeasible on one limit only."""
    sc = [BenchmarkScenario("near", (-0.3, 0.2, 0.4), stop_time=4.0, step=0.05)]
    limits = (0.15, 0.6)
    return limits, tune_controllers(LAWS, sc, plant_path, limits=limits, budget=6, seed=5, workers=0)


def test_feasibility_and_violation_are_recomputed_from_the_runs(small_search):
    """The module's definitions, written again from each evaluation's per-run peaks: feasible iff every run
    has peak |v| <= v_max and peak |omega| <= omega_max; violation = max(peak |v| / v_max, peak |omega| /
    omega_max) over the runs (the worse of the two limits ranks an infeasible point). Exact: the same
    floating-point divisions of the same numbers."""
    (v_max, om_max), tuning = small_search
    seen_infeasible = False
    for law in LAWS:
        for e in tuning["laws"][law]["evaluations"]:
            runs = list(e["runs"].values())
            pv = max(r["peak_abs_v_m_s"] for r in runs)
            po = max(r["peak_abs_omega_rad_s"] for r in runs)
            assert e["feasible"] == (pv <= v_max and po <= om_max), (law, e["evaluation"], pv, po)
            assert e["violation"] == max(pv / v_max, po / om_max), (law, e["evaluation"])
            seen_infeasible |= not e["feasible"]
    assert seen_infeasible
    # the data tell the limits apart: some point's peak |omega| lies between v_max and omega_max
    peaks = [max(r["peak_abs_omega_rad_s"] for r in e["runs"].values())
             for law in LAWS for e in tuning["laws"][law]["evaluations"]]
    assert any(v_max < p <= om_max for p in peaks) or any(om_max < p for p in peaks)


def test_each_law_draws_its_own_documented_stream(small_search):
    """The docstring's generator default_rng(SeedSequence([seed, crc32(law)])) per law: the third global point
    (after the two anchors) is exp(uniform(log lo, log hi)) per coordinate in the space's order, drawn here
    from numpy directly; exact. Two laws with one generator would share it and fail for one of them."""
    import zlib

    _, tuning = small_search
    for law in LAWS:
        rng = np.random.default_rng(np.random.SeedSequence([5, zlib.crc32(law.encode())]))
        expected = {p.name: math.exp(rng.uniform(math.log(p.lo), math.log(p.hi))) for p in SEARCH_SPACES[law]}
        point = tuning["laws"][law]["evaluations"][2]["point"]
        assert point == pytest.approx(expected, rel=1e-15), law


def test_run_cost():
    m = {"status": "completed", "settling_time_s": 3.5}
    assert run_cost(m, 10.0) == 3.5
    m = {"status": "completed", "settling_time_s": None, "final_position_error_m": 0.1, "final_heading_error_rad": 0.0}
    assert run_cost(m, 10.0) == pytest.approx(20.0)  # 10 cm = 10 bands: T (1 + log10 10)
    assert run_cost({"status": "failed: NaN"}, 10.0) == math.inf


def test_saturated_block_clips_the_commands_only():
    inner = CanudasSordalenRegulator(setpoint=(0.0, 0.0, 0.0))
    block = SaturatedBlock(inner, 0.1, 0.2)
    pose = np.array([-2.0, 1.0, 0.3])
    free = inner.signals(0.0, pose, inner.initial_state())
    row = block.signals(0.0, pose, block.initial_state())
    assert abs(free[0]) > 0.1 and abs(free[1]) > 0.2
    assert row[0] == math.copysign(0.1, free[0]) and row[1] == math.copysign(0.2, free[1])
    np.testing.assert_array_equal(row[2:], free[2:])
    assert block.clipped_rows == 1 and block.describe()["limits"] == [0.1, 0.2]
    for bad in ((0.0, 1.0), (1.0, math.inf), (True, 1.0)):
        with pytest.raises(LimitError):
            SaturatedBlock(inner, *bad)


def test_bad_search_options():
    for kw in ({"budget": 0}, {"seed": -1}, {"limits": (-1.0, 1.0)}):
        with pytest.raises((BenchmarkError, LimitError)):
            tune_controllers(LAWS, SCENARIOS, None, **({"limits": (1.0, 1.0)} | kw))


def test_cli_tune(plant_path, tmp_path, capsys):
    p = tmp_path / "s.toml"
    p.write_text("[[scenario]]\nname = 'near'\ninitial = [-0.3, 0.2, 0.4]\nstop_time = 6.0\nstep = 0.05\n")
    out = tmp_path / "out"
    assert cli_benchmark_controllers(["--plant", str(plant_path), "--scenarios", str(p), "--out", str(out), "--tune",
                                      "--limits", "0.3", "1.0", "--budget", "2", "--workers", "0", "--no-plots",
                                      "--controllers", "canudas_sordalen", "aicardi", "--table"]) == 0
    captured = capsys.readouterr()
    text = captured.out
    assert "| near | aicardi |" in text and (out / "tuning.json").is_file() and (out / "pareto.csv").is_file()
    # budget 2 leaves no refinement round: each law is warned about on stderr, nothing of it on stdout
    assert captured.err.count("wmr-cosim: warning: tuning budget: ") == 2 and "too small" in captured.err, captured.err
    assert "global round" in captured.err and "global round" not in text
    for argv in (["--tune", "--limits", "-1", "1"], ["--budget", "3"], ["--tune", "--budget", "0"],
                 ["--tune", "--controllers", "pid"]):
        assert cli_benchmark_controllers(argv + ["--plant", str(plant_path), "--scenarios", str(p), "--out",
                                                 str(out)]) == 2
        err = capsys.readouterr().err
        assert err.startswith("wmr-cosim: error:") and len(err.strip().splitlines()) == 1, err


def _synthetic_tuning(points, clipped_law=False):
    """A search record of two laws whose evaluations are ``points`` = (peak |v|, energy, worst settling)."""
    def ev(i, v, e, s):
        return {"evaluation": i, "point": [float(i)], "gains": {"k": float(i)}, "score_s": s, "worst_settling_s": s,
                "peak_abs_v_m_s": v, "peak_abs_omega_rad_s": v, "control_energy": e, "feasible": v <= 1.0,
                "clipped": False, "violation": v}
    laws = {}
    for law, pts in points.items():
        evals = [ev(i, *p) for i, p in enumerate(pts)]
        laws[law] = {"evaluations": evals, "best": evals[0], "limited": False, "bounds": {}}
    return {"laws": laws, "limits": {"v_max_m_s": 1.0, "omega_max_rad_s": 3.0}}


def test_pareto_figure_draws_each_front_as_the_staircase_of_its_non_dominated_points():
    """Read back from matplotlib: each law's 'Pareto front' line passes through exactly the points no other
    point dominates (checked here by brute force over all pairs, not by pareto_front), as a staircase
    (each step right then down, so it never cuts through the region a front point dominates); every
    dominated point lies on or above the staircase; the axes carry units; v_max is drawn."""
    import matplotlib.pyplot as plt

    from orchestrate.studies.tuning import pareto_figure, pareto_rows

    rng = np.random.default_rng(4)
    pts = {"dixon": [(float(v), float(e), float(s)) for v, e, s in
                     zip(rng.uniform(0.2, 5, 25), rng.uniform(1, 50, 25), rng.uniform(5, 30, 25))],
           "aicardi": [(0.5, 2.0, 20.0), (0.8, 3.0, 12.0), (0.9, 1.5, 12.0), (2.0, 9.0, 6.0)]}
    pts["aicardi"].append((None, None, None))     # a point that never settled: never on any axis
    tuning = _synthetic_tuning({k: [p for p in v if p[0] is not None] for k, v in pts.items()})
    fig = pareto_figure(pareto_rows(tuning), tuning)
    try:
        for ax, j in zip(fig.axes[:2], (0, 1)):
            assert "[m/s]" in ax.get_xlabel() if j == 0 else "[" in ax.get_xlabel()
            assert "[s]" in ax.get_ylabel()
            for law, p in pts.items():
                xy = [(q[j], q[2]) for q in p if q[0] is not None]
                nd = {(x, y) for x, y in xy
                      if not any(x2 <= x and y2 <= y and (x2, y2) != (x, y) for x2, y2 in xy)}
                line, = [ln for ln in ax.get_lines() if ln.get_label().startswith(f"{law}: Pareto front")]
                sx, sy = np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)
                assert np.all(np.diff(sx) >= 0) and np.all(np.diff(sy) <= 0)       # right, then down
                assert np.all((np.diff(sx) == 0) | (np.diff(sy) == 0))              # axis-parallel steps
                corners = {(x, y) for x, y in zip(sx, sy)}
                assert nd <= corners and {c for c in corners if c in set(xy)} == nd, (law, j)
                for x, y in xy:         # every point is on or above the staircase at its x
                    k = np.searchsorted(sx, x, side="right") - 1
                    assert k < 0 or y >= sy[k] - 1e-12, (law, x, y)
        assert any("v_max" in t.get_text() for t in fig.axes[0].get_legend().get_texts())
    finally:
        plt.close(fig)


def test_evaluate_points_is_the_searchs_objective(plant_path):
    """``evaluate_points`` (the objective the DE benchmark gives scipy) scores a point as the search did:
    the search's own records of its evaluations are the reference, point for point."""
    from orchestrate.studies.tuning import evaluate_points

    kw = dict(limits=(0.3, 1.0))
    rec = tune_controllers(["canudas_sordalen"], SCENARIOS, plant_path, budget=2, seed=1, workers=0, **kw)
    evals = [e for e in rec["laws"]["canudas_sordalen"]["evaluations"] if not e["clipped"]]   # (a clipped re-search follows)
    again = evaluate_points("canudas_sordalen", [e["point"] for e in evals], SCENARIOS, plant_path, **kw)
    keys = ("score_s", "feasible", "violation", "peak_abs_v_m_s", "control_energy", "worst_settling_s")
    assert [{k: e[k] for k in keys} for e in again] == [{k: e[k] for k in keys} for e in evals]
    assert evals[0]["score_s"] != evals[1]["score_s"]           # two different points: the check can tell them apart
    with pytest.raises(BenchmarkError, match="unknown controller"):
        evaluate_points("pid", [{}], SCENARIOS, plant_path)
