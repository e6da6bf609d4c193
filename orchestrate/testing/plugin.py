"""The pytest plugin of wmr-cosim (registered through the ``pytest11`` entry point ``wmr_cosim``).

Fixtures a user's test can take (no ``conftest.py`` needed once the package is installed):

``open_fmu(path, interface=None, interface_type="auto")``
    an opened :class:`~orchestrate.plant.adapter.Plant` (not yet initialized), closed when the
    test ends.
``scenario_run(scenario=None, **overrides)``
    runs a scenario -- a :class:`~orchestrate.scenario.scenario.Scenario`, a TOML path, a dict of
    scenario keys or ``None`` for the default -- into the test's ``tmp_path`` (no plots, no
    progress bar) and returns the :class:`~orchestrate.results.result.SimulationResult`.
``project_fmu(name)``
    the path of one of the project's FMUs (``"Kinematic_ME3.fmu"``), built on first use.
"""

from __future__ import annotations

from pathlib import Path

import pytest

# The package is imported inside the fixtures: pytest loads this plugin in every session of an
# environment where wmr-cosim is installed, and importing the master, fmpy and scipy up front
# would add ~3.5 s to each of them.

__all__ = ["open_fmu", "scenario_run", "project_fmu"]


@pytest.fixture
def open_fmu():
    """Factory: ``open_fmu(path, interface=None, interface_type="auto") -> Plant``, closed at teardown."""
    opened = []

    def _open(path, interface=None, interface_type: str = "auto"):
        from orchestrate.plant.adapter import open_plant

        plant = open_plant(Path(path), interface, interface_type)
        opened.append(plant)
        return plant

    yield _open
    for plant in opened:
        plant.close()


@pytest.fixture
def scenario_run(tmp_path):
    """Factory: ``scenario_run(scenario=None, **overrides) -> SimulationResult`` (files in ``tmp_path``)."""
    count = [0]

    def _run(scenario=None, **overrides):
        from orchestrate.scenario.run import run_scenario
        from orchestrate.scenario.scenario import default_scenario, load_scenario, Scenario

        if scenario is None:
            sc = default_scenario()
        elif isinstance(scenario, Scenario):
            sc = scenario
        elif isinstance(scenario, dict):        # scenario keys; [controller] entries as its parameters
            keys = dict(scenario)
            sc = default_scenario().with_overrides(**keys.pop("controller", {}), **keys)
        else:
            sc = load_scenario(scenario)
        count[0] += 1
        sc = sc.with_overrides(**overrides, out=str(tmp_path / f"run{count[0]}"))
        return run_scenario(sc, progress=False, plots=False)

    return _run


@pytest.fixture
def project_fmu():
    """Factory: ``project_fmu("Kinematic_ME3.fmu") -> Path`` of the project's FMU, built if missing."""

    def _path(name: str) -> Path:
        from orchestrate.scenario.project import ensure_project_fmu
        from orchestrate.scenario.scenario import PROJECT_FMU_DIR

        return ensure_project_fmu(PROJECT_FMU_DIR / name)

    return _path
