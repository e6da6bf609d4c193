"""Fixtures of the export and engine tests (imported by them: a ``conftest.py`` here would shadow the
suite's ``import conftest``). FMUs the project did not make, built at test time with pythonfmu (FMI 2.0
Co-Simulation, what libcosim and fmpy's SSP runner step):

* ``DixonController.fmu`` -- a stand-in for the controller FMU ``WMR.Control.DixonController``: the
  project's sampled law (``DixonRegulator``) behind the controller FMU's interface
  (``pythonfmu_src/DixonController.py``), so the engines can be tested before that FMU exists;
* ``ForeignKinematic2.fmu`` -- a unicycle plant written with pythonfmu (RK4 on 1 ms sub-steps),
  in place of the project's ``Kinematic_CS2.fmu``.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from shared_builds import shared_build
from systems import build_pythonfmu


@pytest.fixture(scope="session")
def ssp_fmus(tmp_path_factory) -> dict[str, Path]:
    """``{"controller": DixonController.fmu, "plant": ForeignKinematic2.fmu}`` (pythonfmu, FMI 2 CS)."""
    return shared_build(tmp_path_factory, "ssp_fmus", lambda d: {
        "controller": build_pythonfmu("DixonController.py", d), "plant": build_pythonfmu("ForeignKinematic2.py", d)})


@pytest.fixture(scope="session")
def kinematic_cs2() -> Path:
    """The project's kinematic plant as FMI 2 Co-Simulation (built on first use)."""
    from orchestrate.scenario.project import ensure_project_fmu
    from orchestrate.scenario.scenario import PROJECT_FMU_DIR
    return ensure_project_fmu(PROJECT_FMU_DIR / "Kinematic_CS2.fmu")


@pytest.fixture(scope="session")
def echo_plant(tmp_path_factory) -> tuple[Path, Path]:
    """``(EchoKinematic2.fmu, its interface file)``: a kinematic plant whose outputs include ``v``,
    ``omega`` (half its commands ``u_v``, ``u_omega``), pythonfmu, FMI 2 CS."""
    d = tmp_path_factory.mktemp("echo_plant")
    iface = d / "echo.toml"
    iface.write_text('plant = "kinematic"\n[inputs]\nv = "u_v"\nomega = "u_omega"\n'
                     '[outputs]\nx = "x"\ny = "y"\ntheta = "theta"\nv = "v"\nomega = "omega"\n')
    return build_pythonfmu("EchoKinematic2.py", d), iface
