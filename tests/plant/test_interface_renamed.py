"""A plant FMU "from another tool": other variable names and units, used through its interface file.

The test builds the kinematic plant as a foreign FMU would look -- OpenModelica-style names
(``chassis.x``, ``chassis.phi``, ``cmd.v``, ``cmd.w``) and the heading in degrees -- from the
project's own explicit ODE, then runs the regulator on it through an interface TOML and
checks the trajectory against the project's own FMU.
"""

from __future__ import annotations


import numpy as np
import pytest

from orchestrate.controllers.dixon.regulator import DixonRegulator
from orchestrate.controllers.dixon.gains import DixonGains
from orchestrate.cosim.master import simulate
from orchestrate.plant.adapter import PlantError, open_plant

from foreign_fmus import foreign_fmu  # noqa: F401  (fixture)


def test_renamed_fmu_runs_through_its_interface_file(built_fmus, foreign_fmu):
    gains, goal, start = DixonGains(k=1.0, alpha0=3.0, alpha1=0.4), (0.5, -0.3, 0.2), (-1.0, 0.7, 2.5)
    runs = {}
    for name, path in (("own", built_fmus["Kinematic"]["ME3"]), ("foreign", foreign_fmu)):
        plant = open_plant(path)     # the foreign one picks up Robot.toml beside it
        runs[name] = simulate(plant, DixonRegulator(gains, goal), stop_time=20.0, step=0.01, initial_pose=start)
    assert runs["foreign"].names == runs["own"].names
    np.testing.assert_allclose(runs["foreign"]["theta"][0], start[2], rtol=1e-15)   # start value went in as degrees
    # Same equations, the heading in degrees: agreement to rounding of the unit conversions.
    for c in ("x", "y", "theta", "v", "omega", "V"):
        assert np.max(np.abs(runs["foreign"][c] - runs["own"][c])) < 1e-9, c
    assert runs["foreign"].errors()["position_err"][-1] < 0.01


def test_renamed_fmu_without_interface_file_is_refused_with_a_hint(foreign_fmu, tmp_path):
    lone = tmp_path / "Robot.fmu"
    lone.write_bytes(foreign_fmu.read_bytes())
    with pytest.raises(PlantError, match="match no plant kind.*interface file"):
        open_plant(lone)
