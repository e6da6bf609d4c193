"""The motor analysis' report entries built by its stages (open-loop report, PI designs), read back from
``report.json``: each design's separation is its own achieved bandwidth over the outer loop's (the ratio
the report's >= 10x rule is about), and the cross-coupling is read at the requested bandwidth.

The reference for the coupling is python-control's frequency response of the per-wheel transfer functions
at the bandwidth, evaluated here, not the study's number."""

from __future__ import annotations

import json

import numpy as np
import pytest

from orchestrate.studies.motor_analysis import MotorParams, run_motor_analysis, wheel_transfer_functions


@pytest.fixture(scope="module")
def report(built_fmus, tmp_path_factory):
    out = tmp_path_factory.mktemp("motor")
    run_motor_analysis(built_fmus["MotorDriven"]["ME3"], out, bandwidth=250.0, outer_bandwidth=2.0,
                       plots=False, fmu_checks=False)
    return json.loads((out / "report.json").read_text())


def test_each_design_reports_its_separation_from_the_outer_loop(report):
    designs = {k: v for k, v in report["current_loop"].items() if "error" not in v}
    assert "continuous" in designs
    for label, d in designs.items():
        assert d["separation"] == pytest.approx(d["bandwidth"] / 2.0, rel=1e-12), label
        assert d["bandwidth"] / 2.0 >= 10.0, label


def test_the_coupling_is_read_at_the_requested_bandwidth(report):
    c = report["wheel"]["coupling_ratio_i"]
    assert c["bandwidth"] == 250.0
    wheel = wheel_transfer_functions(MotorParams(**report["parameters"]))
    resp = {k: complex(np.squeeze(wheel[k].frequency_response([250.0]).complex)) for k in ("V_R->i_L", "V_R->i_R")}
    # the same rational function evaluated two ways (G(j w) against frequency_response): rounding only
    assert c["at_bandwidth"] == pytest.approx(abs(resp["V_R->i_L"]) / abs(resp["V_R->i_R"]), rel=1e-9)
    assert c["max_above_1_rad_s"] >= c["at_bandwidth"]
