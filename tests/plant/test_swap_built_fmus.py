"""Swap-and-compare on the project's own FMUs (needs the `built_fmus` fixture, i.e. a working build).

Kept to a minimum; the core tests of fmu_safety, inspect_fmu, reference_io and compare use
small synthetic files (test_safety.py, test_inspect_fmu.py, ...).
"""

from __future__ import annotations

import numpy as np

from orchestrate.cli.compare import cli_compare
from orchestrate.controllers.dixon.regulator import DixonRegulator
from orchestrate.controllers.dixon.gains import DixonGains
from orchestrate.plant.safety import check_fmu_archive
from orchestrate.plant.inspect_fmu import inspect_fmu
from orchestrate.cosim.master import simulate
from orchestrate.plant.adapter import open_plant
from orchestrate.results.reference_io import write_dymola_mat

KIND = {"Kinematic": "kinematic", "RigidBody": "rigid_body", "MotorDriven": "motor_driven",
        "MotorDrivenFlat": "motor_driven", "MotorDrivenFriction": "motor_driven"}


def test_built_fmus_pass_the_safety_check_and_match_their_kind(built_fmus):
    for plant, variants in built_fmus.items():
        for variant, path in variants.items():
            info = check_fmu_archive(path)
            assert info.interface_type == variant[:2] and info.fmi_version[0] == variant[2]
            rep = inspect_fmu(path)
            if plant in KIND:
                assert KIND[plant] in rep.satisfied_kinds, (path, rep.kinds[KIND[plant]].problems)


def test_swapped_fmu_variant_reproduces_the_reference(built_fmus, tmp_path):
    """The same Modelica plant as FMI 3 ME (the master's RK4) and as FMI 2 CS (the FMU's own
    stepping) under the same controller: the CS run must lie in the default tube (1 % of each
    signal's range, +-0.2 % of the time span) around the ME run, written as a Dymola MAT reference."""
    runs = {}
    for variant in ("ME3", "CS2"):
        ctrl = DixonRegulator(DixonGains(k=1.0, alpha0=1.0, alpha1=0.25), setpoint=(0.0, 0.0, 0.0))
        plant = open_plant(built_fmus["Kinematic"][variant])
        try:
            runs[variant] = simulate(plant, ctrl, stop_time=10.0, step=0.01, initial_pose=(-1.0, -1.0, 1.0))
        finally:
            plant.close()
    ref = runs["ME3"]
    write_dymola_mat(tmp_path / "ref.mat", ref.time, {n: ref[n] for n in ("x", "y", "theta")})
    runs["CS2"].to_csv(tmp_path / "result.csv")
    assert cli_compare([str(tmp_path / "result.csv"), str(tmp_path / "ref.mat"), "--no-plots"]) == 0
    perturbed = runs["CS2"]
    perturbed.data[:, perturbed.names.index("theta")] += 0.05  # 0.05 rad: 5x the tube's half-width of ~0.01 rad
    perturbed.to_csv(tmp_path / "bad.csv")
    assert cli_compare([str(tmp_path / "bad.csv"), str(tmp_path / "ref.mat"), "--signals", "theta"]) == 1
    assert np.ptp(ref["theta"]) > 0.5  # the tube is 1 % of a real range: the robot actually turned
