"""The studies' closing lines (:mod:`orchestrate.studies.headlines`) and the tuning budget's verdict
(:func:`orchestrate.studies.tuning.budget_warnings`), on rows and records written here by hand, where
the right conclusion is known: the fastest law, the unsettled ones, the limits, a budget with too
few points, a search still improving, one that has settled."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from orchestrate.studies.headlines import (benchmark_headline, compare_headline, motor_headline, robustness_headline,
                                           sweep_headline)
from orchestrate.studies.tuning import _rounds, budget_warnings, minimum_budget


def _row(law, sc, settle, v=0.3, w=0.5, energy=1.0, within=True):
    return {"controller": law, "scenario": sc, "settling_time_s": settle, "peak_abs_v_m_s": v,
            "peak_abs_omega_rad_s": w, "control_energy": energy, "within_limits": within}


def test_the_benchmark_ranks_by_the_worst_scenario_and_names_what_did_not_settle():
    rows = [_row("a", "s1", 3.0), _row("a", "s2", 9.0),            # a: worst 9 s
            _row("b", "s1", 5.0), _row("b", "s2", 6.0, energy=0.1),  # b: worst 6 s, least energy
            _row("c", "s1", None, v=2.0, within=False), _row("c", "s2", 1.0)]
    lines = benchmark_headline(rows, limits=(0.5, 1.5))
    assert lines[0] == "benchmark: 3 law(s) x 2 scenario(s)"
    assert lines[1].endswith("b 6 s, a 9 s")                        # c is not ranked: it did not settle on s1
    assert lines[2] == "  did not settle on every scenario: c (1/2)"
    assert lines[3].endswith("on every scenario: a, b") and "c (peak |v| 2 m/s" in lines[4]
    assert lines[5] == "  least control energy (sum over the scenarios): b 1.1"
    assert benchmark_headline([]) == ["benchmark: no runs"]
    # one row, no limits, energy missing: no limits line, no energy line, no crash
    one = benchmark_headline([_row("a", "s", 2.0, energy=None)])
    assert len(one) == 2 and "a 2 s" in one[1]


def test_the_sweep_headline_names_the_slowest_and_the_failed_runs():
    summary = {"n": 4, "converged": 2, "converged_fraction": 0.5,
               "failed": [{"index": 3, "status": "failed: NaN"}],
               "settling_time_s": {"min": 1.0, "median": 2.0, "p90": 3.5, "max": 4.0},
               "worst": [{"index": 2, "initial": [1.0, -2.0, 0.5], "settling_time_s": 4.0}]}
    lines = sweep_headline(summary)
    assert lines[0] == "sweep: 2/4 runs converged (50.0 %), 1 failed"
    assert lines[1].endswith("1 / 2 / 3.5 / 4 s")
    assert lines[2] == "  slowest: run 2 from (1.0, -2.0, 0.5), 4 s" and lines[3] == "  failed: run 3: failed: NaN"
    empty = dict(summary, converged=0, converged_fraction=0.0, failed=[], worst=[],
                 settling_time_s={"min": None, "median": None, "max": None})
    assert sweep_headline(empty)[1].endswith("n/a / n/a / n/a / n/a s") and len(sweep_headline(empty)) == 2


def test_the_robustness_headline_gives_each_laws_range_and_divergences():
    cells = [{"law": "dixon", "noise": 1e-4, "delay": 0.0, "encoder_ticks": None, "seeds": 4, "diverged": 0,
              "ultimate_bound_m_max": 2e-3},
             {"law": "dixon", "noise": 1e-2, "delay": 0.05, "encoder_ticks": None, "seeds": 4, "diverged": 1,
              "ultimate_bound_m_max": math.inf},
             {"law": "dixon", "noise": 1e-3, "delay": 0.0, "encoder_ticks": 512, "seeds": 4, "diverged": 0,
              "ultimate_bound_m_max": 8e-3}]
    lines = robustness_headline(cells)
    assert lines[0] == "robustness: 3 cell(s), 1 diverged run(s)"
    assert lines[1] == ("  dixon: ultimate bound 0.002 m (noise 0.0001, delay 0 s) to 0.008 m (noise 0.001, delay 0 s, "
                        "512 ticks); diverged at noise 0.01, delay 0.05 s (1/4)")
    assert robustness_headline([]) == ["robustness: no cells"]


def test_the_motor_headline_reads_the_report():
    rep = {"current_loop": {"continuous": {"kp": 0.2, "ki": 222.0, "bandwidth": 300.0, "phase_margin": 92.9}},
           "linearization": {"rest": {"rel_err_A": 1e-16, "rel_err_B": 3e-16}, "moving": {"rel_err_A": 2e-16}},
           "fmu_current_step": {"max_dev_i_R_A": 1e-7, "rise_time_fmu_s": 8.4e-3, "rise_time_model_s": 8.4e-3},
           "fmu_anti_windup": {"runs": {"clamping": {"recovery_time_s": 9.7e-3}, "none": {"recovery_time_s": 0.196}}}}
    lines = motor_headline(rep)
    assert "3e-16" in lines[1] and "2 points" in lines[1]
    assert "rise time 8.4 ms (designed 8.4 ms)" in lines[2] and lines[3].endswith("(fastest: clamping)")
    assert motor_headline(rep | {"linearization": "skipped: CS", "fmu_anti_windup": {}})[1] == \
        "  linearization check skipped: CS"


def test_the_compare_headline_is_the_signal_nearest_its_edge():
    sig = lambda name, dev, width: SimpleNamespace(name=name, max_abs_deviation=dev, tube_width=width)  # noqa: E731
    assert compare_headline(SimpleNamespace(signals=[sig("x", 1.0, 4.0), sig("y", 3.0, 4.0)])) == \
        "closest to its tube's edge: y, max|dev| = 0.75 x the tube's half-width"
    assert compare_headline(SimpleNamespace(signals=[sig("x", math.nan, 1.0)])).endswith("inf x the tube's half-width (outside)")
    assert compare_headline(SimpleNamespace(signals=[])) == ""


# --- the tuning budget --------------------------------------------------------------------------
def _tuning(budget: int, scores_per_round: list[list[float]], dims: int = 3, step: float = 0.05) -> dict:
    evals, n = [], 0
    for scores in scores_per_round:
        for s in scores:
            evals.append({"evaluation": n, "score_s": s, "feasible": True, "violation": 0.0, "control_energy": 1.0,
                          "clipped": False})
            n += 1
    return {"budget": budget, "scenarios": [{"step": step}, {"step": step / 5}],
            "laws": {"law": {"bounds": {f"g{i}": [0.1, 10] for i in range(dims)}, "limited": False,
                             "evaluations": evals}}}


def test_the_rounds_are_the_searchs_and_the_minimum_budget_gives_each_round_d_plus_1_points():
    assert _rounds(24) == (12, [6, 6]) and _rounds(2) == (1, [1]) and _rounds(1) == (1, [])
    for d in range(1, 8):
        b = minimum_budget(d)
        assert min(_rounds(b)[1]) >= d + 1 and len(_rounds(b)[1]) == 2
        assert len(_rounds(b - 1)[1]) < 2 or min(_rounds(b - 1)[1]) < d + 1       # and it is the smallest


@pytest.mark.parametrize("budget", [1, 2, 4, 8, 14])
def test_a_budget_whose_rounds_cannot_probe_every_direction_is_too_small(budget):
    n_global, rounds = _rounds(budget)
    warn = budget_warnings(_tuning(budget, [[10.0] * n_global] + [[10.0] * r for r in rounds], dims=3))
    assert len(warn) == 1 and "too small to conclude" in warn[0] and f"--budget >= {minimum_budget(3)}" in warn[0]
    assert minimum_budget(3) == 15           # rounds of 4 and 4 points for 3 gains; the default 24 gives 6 and 6


def test_a_search_still_improving_in_its_last_round_is_reported_and_a_settled_one_is_not():
    still = _tuning(24, [[10.0] * 12, [8.0] * 6, [8.0] * 5 + [7.9]])       # last round: 0.1 s > the step 0.05 s
    warn = budget_warnings(still)
    assert len(warn) == 1 and "still improved the score (the worst cost over the scenarios) by 0.1 s" in warn[0]
    settled = _tuning(24, [[10.0] * 12, [8.0] * 6, [8.0] * 5 + [7.97]])    # 0.03 s: below the grid's resolution
    assert budget_warnings(settled) == []
    early = _tuning(24, [[10.0] * 12, [7.0] * 6, [8.0] * 6])               # the best came before the last round
    assert budget_warnings(early) == []


def test_a_number_that_is_not_finite_reads_n_a_without_its_unit_as_in_the_summary():
    """The headlines format numbers through :func:`orchestrate.results.summary.format_number` (the
    summary's lines): NaN, inf and None read ``n/a``; a numpy float and a number given as text too."""
    import numpy as np

    summary = {"n": 1, "converged": 0, "converged_fraction": 0.0, "failed": [], "worst": [{
        "index": 0, "initial": [0.0, 0.0, 0.0], "settling_time_s": np.float32("nan")}],
        "settling_time_s": {"min": math.nan, "median": math.inf, "p90": "1.23456", "max": np.float64(2.5)}}
    lines = sweep_headline(summary)
    assert lines[1].endswith("= n/a / n/a / 1.23 / 2.5 s")
    assert lines[2] == "  slowest: run 0 from (0.0, 0.0, 0.0), n/a"


def test_a_nan_settling_time_is_not_ranked_as_fastest():
    """A NaN settling time (a run the metric could not time) is "did not settle", never a rank."""
    lines = benchmark_headline([_row("a", "s", math.nan), _row("b", "s", 5.0)])
    assert lines[1].endswith("b 5 s") and "a" not in lines[1].split(":", 1)[1]
    assert lines[2] == "  did not settle on every scenario: a (1/1)"


def test_a_law_with_no_finite_bound_and_no_divergence_says_so():
    cells = [{"law": "dixon", "noise": 1e-4, "delay": 0.0, "encoder_ticks": None, "seeds": 2, "diverged": 0,
              "ultimate_bound_m_max": math.nan}]
    assert robustness_headline(cells)[1] == "  dixon: no finite ultimate bound"
