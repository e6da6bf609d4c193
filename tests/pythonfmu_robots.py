"""Robot FMUs built at test time by other tools: pythonfmu3 (FMI 3.0 Co-Simulation, units declared)
and pythonfmu (FMI 2.0 Co-Simulation, no units), from the slave scripts in
``tests/plant/pythonfmu_src`` (fixture ``pythonfmu_robots``)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from shared_builds import shared_build

SOURCES = Path(__file__).resolve().parent / "plant" / "pythonfmu_src"


def build_pythonfmu(tool: str, script: str, out: Path) -> Path:
    """Build ``pythonfmu_src/<script>`` with ``tool`` (``"pythonfmu"`` or ``"pythonfmu3"``) into
    ``out``; returns the FMU. pythonfmu and pythonfmu3 are test dependencies (pyproject's test extra):
    a missing one is an error, not a silent skip of every foreign-FMU test."""
    subprocess.run([sys.executable, "-m", tool, "build", "-f", str(SOURCES / script), "-d", str(out),
                    str(SOURCES / "robot_kinematics.py")], check=True, capture_output=True, text=True)
    return out / script.replace(".py", ".fmu")


@pytest.fixture(scope="session")
def pythonfmu_robots(tmp_path_factory) -> dict[str, Path]:
    """``{"fmi3": ForeignRobot3.fmu (pythonfmu3), "fmi2": ForeignRobot2.fmu (pythonfmu),
    "stopper2": Stopper2.fmu (pythonfmu, terminates itself at 0.5 s)}``."""
    return shared_build(tmp_path_factory, "pythonfmu", lambda d: {
        "fmi3": build_pythonfmu("pythonfmu3", "ForeignRobot3.py", d),
        "fmi2": build_pythonfmu("pythonfmu", "ForeignRobot2.py", d),
        "stopper2": build_pythonfmu("pythonfmu", "Stopper2.py", d)})
