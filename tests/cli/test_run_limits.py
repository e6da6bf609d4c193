"""Command limits: ``[limits] v_max omega_max`` / ``run --limits``, one warning, and summary.json's ``limits``.

The peaks are checked against ``result.csv`` read back (the record the warning speaks of), and the
limits against what the scenario names; the README's examples are run as the README prints them.
"""

from __future__ import annotations

import json
import re
import tomllib
import warnings
from pathlib import Path

import numpy as np
import pytest

from orchestrate.cli import main
from orchestrate.results.result import SimulationResult
from orchestrate.results.summary import limits_report
from orchestrate.scenario.run import CommandLimitWarning, limits_message, run_scenario
from orchestrate.scenario.scenario import ScenarioError, default_scenario, load_scenario
from orchestrate.scenario.schema import DEFAULT_LIMITS, command_limits

REPO = Path(__file__).resolve().parents[2]

#: The README's scenario example before issue 23 (verbatim but for the stop time: the peaks come in
#: the first second), which commanded ~65-90 m/s from (2, 1, 3).
OLD_README_EXAMPLE = """\
plant = "Kinematic_CS2.fmu"
initial = [2.0, 1.0, 3.0]
setpoint = [0.0, 0.0, 0.0]
stop_time = 5.0
step = 0.01
mode = "sampled"
[controller]
type = "dixon"
k = 1.0
alpha0 = 1.0
alpha1 = 0.25
delta_min = 1e-3
"""


def _warnings(err: str) -> list[str]:
    return [line for line in err.splitlines() if line.startswith("wmr-cosim: warning:")]


def _peaks(out: Path) -> tuple[float, float]:
    res = SimulationResult.from_csv(out / "result.csv")
    return float(np.max(np.abs(res["v"]))), float(np.max(np.abs(res["omega"])))


def test_the_readme_old_example_warns_once_and_records_the_peaks(built_fmus, tmp_path, capsys):
    scenario = tmp_path / "old.toml"
    scenario.write_text(OLD_README_EXAMPLE)
    out = tmp_path / "out"
    assert main(["run", str(scenario), "--out", str(out), "--no-plots"]) == 0
    err = capsys.readouterr().err
    lines = _warnings(err)
    assert len(lines) == 1, err
    for what in ("v_max = 1", "omega_max = 3", "alpha0", 'phase0 = "aligned"', "step", "--delta-min"):
        assert what in lines[0], (what, lines[0])
    peak_v, peak_omega = _peaks(out)
    assert peak_v > 10 * DEFAULT_LIMITS["v_max"] and peak_omega > 10 * DEFAULT_LIMITS["omega_max"]
    lim = json.loads((out / "summary.json").read_text())["limits"]
    assert lim == {"v_max": 1.0, "omega_max": 3.0, "peak_v": pytest.approx(peak_v, rel=1e-12),
                   "peak_omega": pytest.approx(peak_omega, rel=1e-12), "exceeded": True}
    assert f"{peak_v:.3g} m/s" in lines[0] and f"{peak_omega:.3g} rad/s" in lines[0]


@pytest.mark.parametrize("extra", [[], ["--compiled"]])
def test_a_run_that_diverges_says_one_line_not_a_limit_warning_too(built_fmus, tmp_path, capsys, extra):
    """k = 1e12 blows the loop up at once: exit 2 and the error's one line (bad input: one line naming the
    cause); the peaks it reached stay in summary.json's limits, exceeded, for whoever reads the folder."""
    out = tmp_path / "o"
    assert main(["run", "--k", "1e12", "--stop-time", "1", "--out", str(out), "--no-plots", "--quiet", *extra]) == 2
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(err) == 1 and err[0].startswith("wmr-cosim: error:"), err
    assert json.loads((out / "summary.json").read_text())["limits"]["exceeded"] is True


def test_limits_flag_sets_the_limits_and_silences_the_warning(built_fmus, tmp_path, capsys):
    scenario = tmp_path / "old.toml"
    scenario.write_text(OLD_README_EXAMPLE)
    out = tmp_path / "out"
    assert main(["run", str(scenario), "--out", str(out), "--no-plots", "--quiet", "--limits", "200", "150"]) == 0
    assert not _warnings(capsys.readouterr().err)
    lim = json.loads((out / "summary.json").read_text())["limits"]
    assert (lim["v_max"], lim["omega_max"], lim["exceeded"]) == (200.0, 150.0, False)
    # the written scenario repeats the limits
    assert load_scenario(out / "scenario.toml").command_limits() == {"v_max": 200.0, "omega_max": 150.0}


def test_only_omega_over_its_limit_names_omega_only(built_fmus, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", "--stop-time", "2", "--out", str(out), "--no-plots", "--quiet", "--limits", "5", "0.2"]) == 0
    lines = _warnings(capsys.readouterr().err)
    assert len(lines) == 1 and "omega_max = 0.2" in lines[0] and "v_max" not in lines[0], lines


def _readme_toml() -> str:
    """The documented scenario-file example (docs/cli.md, where the README points for scenario files)."""
    text = (REPO / "docs" / "cli.md").read_text()
    after = text[text.index("A scenario file holds only"):]
    return re.search(r"```toml\n(.*?)```", after, re.S).group(1)


def test_the_readme_example_runs_within_the_limits(built_fmus, tmp_path, capsys):
    scenario = tmp_path / "readme.toml"
    scenario.write_text(_readme_toml())          # as printed: the plant by its bare name, out left as is
    out = tmp_path / "out"
    assert main(["run", str(scenario), "--out", str(out), "--no-plots", "--quiet"]) == 0
    assert not _warnings(capsys.readouterr().err)
    s = json.loads((out / "summary.json").read_text())
    peak_v, peak_omega = _peaks(out)
    limits = tomllib.loads(_readme_toml()).get("limits", {})
    assert peak_v < limits.get("v_max", DEFAULT_LIMITS["v_max"])
    assert peak_omega < limits.get("omega_max", DEFAULT_LIMITS["omega_max"])
    assert s["limits"]["exceeded"] is False
    assert s["status"] == "completed" and s["settling_time_1cm_1deg"] is not None


def test_the_default_run_is_within_the_limits(built_fmus, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", "--out", str(out), "--no-plots", "--quiet"]) == 0
    assert not _warnings(capsys.readouterr().err)
    lim = json.loads((out / "summary.json").read_text())["limits"]
    assert lim["exceeded"] is False and lim["peak_v"] == pytest.approx(_peaks(out)[0], rel=1e-12)


def test_run_scenario_warns_once_from_python(built_fmus, tmp_path):
    sc = load_scenario(_write(tmp_path, OLD_README_EXAMPLE)).with_overrides(out=str(tmp_path / "out"))
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        run_scenario(sc, progress=False, plots=False)
    assert [w.category for w in seen if issubclass(w.category, CommandLimitWarning)] == [CommandLimitWarning]


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "s.toml"
    p.write_text(text)
    return p


@pytest.mark.parametrize("table, cause", [
    ("v_mx = 1.0", "unknown key 'v_mx' (did you mean 'v_max'?)"),
    ("v_max = -1.0", "'limits.v_max' must be a positive number"),
    ("omega_max = 0.0", "'limits.omega_max' must be a positive number"),
    ("v_max = true", "'limits.v_max' must be a positive finite number"),
    ("v_max = nan", "'limits.v_max' must be a positive finite number"),
    ("v_max = inf", "'limits.v_max' must be a positive finite number"),
    ('omega_max = "3"', "'limits.omega_max' must be a positive finite number"),
])
def test_bad_limits_are_refused_in_one_line(tmp_path, capsys, table, cause):
    p = _write(tmp_path, f"[limits]\n{table}\n")
    assert main(["run", str(p), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("wmr-cosim: error: ") and cause in err[0], err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("args", [["nan", "3"], ["1", "0"], ["-1", "3"]])
def test_bad_limits_flag_is_refused_in_one_line(tmp_path, capsys, args):
    assert main(["run", "--limits", *args, "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("wmr-cosim: error: ") and "limits" in err[0], err


def test_limits_not_a_table_and_partial_tables():
    with pytest.raises(ScenarioError, match="must be a table"):
        command_limits([1.0, 3.0])
    assert command_limits({}) == DEFAULT_LIMITS
    assert command_limits({"omega_max": 2}) == {"v_max": DEFAULT_LIMITS["v_max"], "omega_max": 2.0}
    with pytest.raises(ScenarioError, match="limits"):
        default_scenario().with_overrides(limits={"v_max": 0.0})


@pytest.mark.parametrize("peak_v, peak_omega, exceeded", [
    (1.0, 3.0, False),                 # at the limit: not above it
    (1.0 + 1e-12, 3.0, True),
    (0.5, 3.0 + 1e-12, True),
    (None, None, False),               # a record without the columns exceeds nothing
    (float("inf"), 0.0, True),         # a diverged run exceeds every limit
    (float("nan"), 0.0, True),
])
def test_limits_report(peak_v, peak_omega, exceeded):
    lim = limits_report({"v_max": 1.0, "omega_max": 3.0}, peak_v, peak_omega)
    assert lim["exceeded"] is exceeded
    message = limits_message({"limits": lim})
    assert (message is not None) is exceeded
    if exceeded:
        assert ("|v|" in message) is (peak_v is not None and not peak_v <= 1.0)
    assert limits_message({}) is None
