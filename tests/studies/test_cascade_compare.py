"""compare_cascades: the table it writes, and its energy figures against the plant's energy balance."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from orchestrate.studies.cascade_compare import COLUMNS, CascadeCompareError, compare_cascades
from orchestrate.studies.motor_analysis import MotorParams
from orchestrate.plant.adapter import open_plant
from orchestrate.results.result import SimulationResult


@pytest.fixture(scope="module")
def report(built_fmus, tmp_path_factory):
    out = tmp_path_factory.mktemp("cascade-compare")
    return compare_cascades({"stop_time": 3.0, "plant": str(built_fmus["MotorDriven"]["ME3"])}, out), out


def test_table_files_hold_the_returned_rows(report):
    rep, out = report
    assert [r["law"] for r in rep["rows"]] == ["PI cascade", "voltage backstepping"]
    with open(out / "comparison.csv") as f:
        rows = list(csv.DictReader(f))
    assert tuple(rows[0]) == COLUMNS
    for mine, written in zip(rep["rows"], rows):
        assert float(written["peak_abs_V_V"]) == pytest.approx(mine["peak_abs_V_V"], rel=1e-12)
        assert float(written["energy_net_J"]) == pytest.approx(mine["energy_net_J"], rel=1e-12)
    md = (out / "comparison.md").read_text()
    assert "| PI cascade |" in md and "| voltage backstepping |" in md
    # 3 s is too short to settle to 1 cm / 1 degree from 1.41 m: reported as such, not as a number
    assert all(r["settling_time_s"] is None for r in rep["rows"]) and "not settled" in md


def test_energy_matches_the_plant_energy_balance(report, built_fmus):
    """int V.i dt = copper loss + gear loss (1 - eta) K_e int w.i dt + viscous friction + change of kinetic
    (effective M) and magnetic energy. The right side is computed independently from the recorded states; the
    sampled left side holds V and averages i over each 1 ms step: measured 4e-4 and 2e-4 relative, bound 2e-3.
    Net, abs and drawn energies obey net = 2 drawn - abs (regeneration counted -, +, 0)."""
    rep, out = report
    mp = MotorParams.from_plant(open_plant(built_fmus["MotorDriven"]["ME3"]))
    M = mp.mass_matrix
    for row, folder in zip(rep["rows"], ("pi-cascade", "voltage-backstepping")):
        res = SimulationResult.from_csv(out / folder / "result.csv")
        t = res.time

        def trapz(y):
            return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))

        def stored(k):
            return (0.5 * M[0, 0] * res["v"][k] ** 2 + 0.5 * M[1, 1] * res["omega"][k] ** 2
                    + 0.5 * mp.L_a * (res["i_R"][k] ** 2 + res["i_L"][k] ** 2))

        copper = trapz(mp.R_a * (res["i_R"] ** 2 + res["i_L"] ** 2))
        friction = trapz(mp.f_v * res["v"] ** 2 + mp.f_omega * res["omega"] ** 2)
        gear = trapz((1 - mp.eta) * mp.emf_constant * (res["w_R"] * res["i_R"] + res["w_L"] * res["i_L"]))
        balance = stored(-1) - stored(0) + friction + gear + copper
        assert row["copper_loss_J"] == pytest.approx(copper, rel=1e-12)
        assert row["energy_net_J"] == pytest.approx(balance, rel=2e-3)
        assert row["energy_abs_J"] >= row["energy_drawn_J"] >= row["energy_net_J"] > 0
        assert row["energy_net_J"] == pytest.approx(2 * row["energy_drawn_J"] - row["energy_abs_J"], abs=1e-12)


def test_bad_law_raises(tmp_path):
    with pytest.raises(CascadeCompareError, match="law"):
        compare_cascades({}, tmp_path, laws={"x": ("dixon", {})})
