"""benchmark_controllers: every controller on the same scenarios, the table's figures, files and CLI."""

from __future__ import annotations

import csv
import math
from dataclasses import replace

import numpy as np
import pytest

from orchestrate.cli.benchmark_controllers import cli_benchmark_controllers
from orchestrate.studies.benchmark_controllers import (
    CONTROLLER_TYPES,
    BenchmarkError,
    BenchmarkScenario,
    benchmark_controllers,
    default_scenarios,
    default_stop_time,
    dixon_settling_estimate,
    load_benchmark_scenarios,
)
from orchestrate.controllers import DixonGains, delta_d


@pytest.fixture(scope="module")
def plant_path(built_fmus):
    return built_fmus["Kinematic"]["ME3"]


def test_stop_time_follows_the_current_dixon_gains():
    """delta_d(t_est) = 1 cm exactly (independent: the controller's own delta_d); stop = 1.5 t_est rounded up to 5 s."""
    for g in (DixonGains(), DixonGains(alpha0=3.0, alpha1=0.2, k=0.5), DixonGains(delta_min=0.0)):
        t_est = dixon_settling_estimate(g)
        assert float(delta_d(t_est, g)) == pytest.approx(0.01, rel=1e-12)
        stop = default_stop_time(g)
        assert stop % 5 == 0 and 1.5 * t_est <= stop < 1.5 * t_est + 5
    assert math.isinf(dixon_settling_estimate(DixonGains(delta_min=0.02)))
    assert all(sc.stop_time == default_stop_time() for sc in default_scenarios())


def test_default_scenarios_table_on_the_plant(plant_path, tmp_path):
    """The five default starts (coarse h = 0.05 s to keep it fast), all six controllers: Dixon and the
    exponential laws settle everywhere, the smooth time-varying laws (Teel, Samson) only where the position is
    already at the goal (Teel's t^-1/2 decay needs ~1e4 s for 1 cm; Samson's is slower still);
    the path length is the distance driven, sum |v_i| h (exact under the hold; chords are within 1 %).
    Dixon runs with the former slow gains (k = 0.3, alpha0 = 2, alpha1 = 0.125), and the runs last as
    long as they need (65 s): the default gains turn at ~10 rad/s on `far`, where a chord at h = 0.05 s
    is 1.1 % short of |v| h, and their stop time (~25 s) is too short for McCloskey-Murray on `lateral`."""
    slow = {"k": 0.3, "alpha0": 2.0, "alpha1": 0.125}
    slow_stop = default_stop_time(DixonGains(**slow))
    scenarios = [replace(sc, step=0.05, stop_time=slow_stop) for sc in default_scenarios()]
    table = benchmark_controllers(plant_path, scenarios, tmp_path / "b", gains={"dixon": slow})
    assert len(table.rows) == len(scenarios) * len(CONTROLLER_TYPES)
    for r in table.rows:
        res = table.results[(r["scenario"], r["controller"])]
        assert r["status"] == "completed"
        settled = r["settling_time_s"] is not None
        assert settled == (r["controller"] not in ("teel", "samson") or r["scenario"] == "at_setpoint"), r
        driven = float(np.sum(np.abs(res["v"][:-1])) * 0.05)
        assert r["path_length_m"] <= driven * (1 + 1e-9) and r["path_length_m"] >= 0.99 * driven
        sc = next(s for s in scenarios if s.name == r["scenario"])
        assert r["path_length_m"] >= math.dist(sc.initial[:2], sc.setpoint[:2]) - r["final_position_error_m"] - 1e-9
        assert r["peak_abs_v_m_s"] == pytest.approx(np.max(np.abs(res["v"])))
    with open(table.files["csv"]) as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(table.rows) and rows[0]["controller"] == "dixon"
    md = table.files["markdown"].read_text()
    assert "| lateral | teel | not settled |" in md
    for key in ("paths", "errors"):
        assert table.files[key].stat().st_size > 0
    assert (tmp_path / "b" / "runs" / "far" / "aicardi.csv").is_file()


def test_figures_against_closed_form_turn_on_the_spot(plant_path):
    """Canudas-Sordalen from the goal position with heading error a0: v = 0 and omega = -k alpha, so in
    continuous mode theta~ = a0 e^(-kt) exactly: energy = k a0^2 (1 - e^(-2kT)) / 2, settling when
    a0 e^(-kt) = 1 deg (to one 0.01 s sample), fitted rate k, no path."""
    a0, k, T = 1.2, 2.0, 10.0
    sc = BenchmarkScenario("spin", (0.5, -0.5, 0.3 + a0), (0.5, -0.5, 0.3), stop_time=T, step=0.01)
    r = benchmark_controllers(plant_path, [sc], None, controllers=["canudas_sordalen"], mode="continuous").rows[0]
    trapezoid_err = 0.01 ** 2 / 12 * 2 * k * (k * a0) ** 2  # h^2/12 |f'(0)| for f = omega^2 (continuous mode)
    assert r["control_energy"] == pytest.approx(k * a0 ** 2 * (1 - math.exp(-2 * k * T)) / 2, abs=1.1 * trapezoid_err)
    assert r["settling_time_s"] == pytest.approx(math.log(a0 / math.radians(1)) / k, abs=0.011)
    assert r["fitted_rate_1_s"] == pytest.approx(k, rel=1e-6)
    assert r["path_length_m"] == 0.0 and r["peak_abs_omega_rad_s"] == pytest.approx(k * a0)


def test_control_energy_of_a_zero_order_hold_against_the_exact_sum(plant_path):
    """Sampled mode, the same turn on the spot: omega_i = -k a_i is held over [t_i, t_i + h) and the kinematic
    plant integrates a constant rate exactly, so a_(i+1) = q a_i, q = 1 - k h, and the energy of the held
    command is the geometric sum h (k a0)^2 (1 - q^(2N)) / (1 - q^2), N = T / h steps -- each step's
    command counted from its left end (the one that acts over it). Tolerance 1e-9 relative: the plant's
    integration of a constant rate over 200 steps (rounding and the master's integrator tolerance)."""
    a0, k, T, h = 1.2, 2.0, 10.0, 0.05
    sc = BenchmarkScenario("spin", (0.5, -0.5, 0.3 + a0), (0.5, -0.5, 0.3), stop_time=T, step=h)
    r = benchmark_controllers(plant_path, [sc], None, controllers=["canudas_sordalen"], mode="sampled").rows[0]
    q, n = 1.0 - k * h, round(T / h)
    exact = h * (k * a0) ** 2 * (1.0 - q ** (2 * n)) / (1.0 - q ** 2)
    assert r["control_energy"] == pytest.approx(exact, rel=1e-9)
    # the right-end sum would be q^2 = 0.81 of it: far outside the tolerance
    assert abs(q ** 2 * exact - exact) > 1e-3 * exact


SCENARIO_FILE = """
[[scenario]]
name = "short"
initial = [0.0, 0.5, 0.0]
stop_time = 4.0
step = 0.02

[[scenario]]
initial = [-0.5, 0.0, 1.0]
setpoint = [0.1, 0.1, 0.0]
stop_time = 2.0
"""


def test_scenario_file_and_its_errors(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(SCENARIO_FILE)
    sc = load_benchmark_scenarios(p)
    assert [s.name for s in sc] == ["short", "scenario2"] and sc[1].setpoint == (0.1, 0.1, 0.0)
    assert sc[0].step == 0.02 and sc[1].stop_time == 2.0
    bad = {
        "missing.toml": None,
        "syntax.toml": "[[scenario]\ninitial = [0,0,0]",
        "empty.toml": "title = 'x'",
        "noinit.toml": "[[scenario]]\nname = 'a'",
        "key.toml": "[[scenario]]\ninitial = [0, 0, 0]\nspeed = 3",
        "pose.toml": "[[scenario]]\ninitial = [0, 0]",
        "nan.toml": "[[scenario]]\ninitial = [0, nan, 0]",
        "steps.toml": "[[scenario]]\ninitial = [0, 0, 1]\nstop_time = 1.0\nstep = 0.3",
        "neg.toml": "[[scenario]]\ninitial = [0, 0, 1]\nstop_time = -1.0",
        "dupe.toml": "[[scenario]]\nname='a'\ninitial = [0, 0, 1]\n[[scenario]]\nname='a'\ninitial = [0, 1, 1]",
    }
    for name, text in bad.items():
        f = tmp_path / name
        if text is not None:
            f.write_text(text)
        with pytest.raises(BenchmarkError) as info:
            load_benchmark_scenarios(f)
        assert "\n" not in str(info.value) and name in str(info.value)


def test_cli(plant_path, tmp_path, capsys):
    p = tmp_path / "s.toml"
    p.write_text(SCENARIO_FILE)
    out = tmp_path / "out"
    assert cli_benchmark_controllers(["--plant", str(plant_path), "--scenarios", str(p), "--out", str(out),
                                      "--controllers", "dixon,aicardi", "--no-plots"]) == 0
    text = capsys.readouterr().out
    # the conclusions on stdout, the table in the files (issue 23: no raw table dump)
    assert "| short | aicardi |" not in text and "| short | aicardi |" in (out / "benchmark.md").read_text()
    assert text.startswith("benchmark: 2 law(s) x 2 scenario(s)\n"), text
    # the headline's verdict read back against the table it summarises (benchmark.csv)
    import csv
    rows = list(csv.DictReader((out / "benchmark.csv").open()))
    unsettled = sorted({r["controller"] for r in rows if not r["settling_time_s"]})
    line = next((ln for ln in text.splitlines() if "did not settle" in ln), "")
    assert sorted(w.split(" (")[0] for w in line.split(": ", 1)[1].split(", ")) == unsettled if unsettled else not line
    assert (out / "benchmark.csv").is_file() and not (out / "paths.png").exists()
    for argv in (["--scenarios", str(tmp_path / "none.toml")], ["--controllers", "dixon,pid", "--scenarios", str(p)],
                 ["--plant", str(tmp_path / "no.fmu"), "--scenarios", str(p)]):
        assert cli_benchmark_controllers(argv + ["--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert err.startswith("wmr-cosim: error:") and len(err.strip().splitlines()) == 1


def test_errors_figure_labels_its_axes_and_names_a_law_whose_error_stays_below_the_axis(plant_path):
    """Read back from matplotlib. A turn on the spot (Canudas-Sordalen at the goal position: v = 0, so
    the position error is 0 throughout) leaves its position panel without a visible curve: the panel
    names the law instead of being blank. Its heading error starts at 1.2 rad, visible: no such note."""
    import matplotlib.pyplot as plt

    from orchestrate.studies.benchmark_controllers import ERROR_FLOOR, errors_figure, paths_figure

    # at the origin, as the default at_setpoint scenario: there matplotlib's quiver(angles="xy") divides
    # by a zero extent and would draw both headings as 0
    spin = BenchmarkScenario("spin", (0.0, 0.0, 1.5), (0.0, 0.0, 0.3), stop_time=3.0, step=0.05)
    near = BenchmarkScenario("near", (-0.3, 0.2, 0.4), stop_time=3.0, step=0.05)
    table = benchmark_controllers(plant_path, [spin, near], None, controllers=["canudas_sordalen"])
    fig = errors_figure(table, [spin, near], ["canudas_sordalen"])
    try:
        (pos_spin, pos_near), (head_spin, head_near) = np.asarray(fig.axes).reshape(2, 2)
        for ax, unit in ((pos_spin, "[m]"), (pos_near, "[m]"), (head_spin, "[rad]"), (head_near, "[rad]")):
            assert unit in ax.get_ylabel() and "[s]" in ax.get_xlabel(), ax.get_title()
            assert ax.get_ylim()[0] == pytest.approx(ERROR_FLOOR)
        notes = {ax: " ".join(t.get_text() for t in ax.texts) for ax in fig.axes}
        assert "canudas_sordalen" in notes[pos_spin] and "below" in notes[pos_spin]
        assert notes[head_spin] == notes[pos_near] == notes[head_near] == ""
    finally:
        plt.close(fig)
    # paths.png: the start and setpoint arrows point along their headings even when the robot never
    # leaves the point (the turn on the spot: a path of zero extent)
    fig = paths_figure(table, [spin, near], ["canudas_sordalen"])
    try:
        fig.canvas.draw()
        for ax, sc in zip(fig.axes, (spin, near)):
            assert "[m]" in ax.get_xlabel() and "[m]" in ax.get_ylabel()
            arrows = [c for c in ax.collections if c.get_label().endswith("rad")]
            assert len(arrows) == 2, [c.get_label() for c in ax.collections]
            for q, pose in zip(arrows, (sc.initial, sc.setpoint)):
                verts = q.get_paths()[0].vertices           # the arrow from its tail at 0, rotated by its angle
                tip = verts[np.argmax(np.hypot(verts[:, 0], verts[:, 1]))]
                assert math.atan2(tip[1], tip[0]) == pytest.approx(pose[2], abs=1e-6), (sc.name, q.get_label())
    finally:
        plt.close(fig)
