"""Shared pytest fixtures: the plant FMUs, built once per session by the project's own build."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
MODELICA_DIR = REPO / "modelica"
FMU_DIR = REPO / "fmus"


@pytest.fixture(scope="session")
def built_fmus() -> dict[str, dict[str, Path]]:
    """``{"Kinematic": {"ME3": path, "CS3": path, "CS2": path}, "RigidBody": {...}, ...}``.

    Runs the incremental build, so an unchanged model is not rebuilt.
    """
    from orchestrate.compiler.pipeline import build_all

    return build_all(MODELICA_DIR, FMU_DIR)


@pytest.fixture(autouse=True)
def _fmpy_fmi2_logger_restored():
    """After each test, fmpy's FMI 2 logger proxy points at its default logger again: a test's own
    logger (``simulate_fmu(..., logger=...)`` on an FMI 2 FMU) would otherwise be called, freed, by the
    next FMI 2 FMU that logs (see ``fmu_testing.restore_fmpy_logger``)."""
    yield
    from fmu_testing import restore_fmpy_logger

    restore_fmpy_logger()
