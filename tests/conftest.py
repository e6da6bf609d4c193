"""Shared pytest fixtures: the plant FMUs, built once per session by the project's own build."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
MODELICA_DIR = REPO / "modelica"
FMU_DIR = REPO / "fmus"


@pytest.fixture(scope="session")
def built_fmus(tmp_path_factory) -> dict[str, dict[str, Path]]:
    """``{"Kinematic": {"ME3": path, "CS3": path, "CS2": path}, "RigidBody": {...}, ...}``.

    Runs the incremental build, so an unchanged model is not rebuilt; one xdist worker at a time, so
    a missing model is built once and the other workers find it up to date.
    """
    from orchestrate.compiler.pipeline import build_all
    from shared_builds import run_lock

    with run_lock(tmp_path_factory, "built_fmus"):
        return build_all(MODELICA_DIR, FMU_DIR)


@pytest.fixture(autouse=True)
def _fmpy_fmi2_logger_restored():
    """After each test, fmpy's FMI 2 logger proxy points at its default logger again: a test's own
    logger (``simulate_fmu(..., logger=...)`` on an FMI 2 FMU) would otherwise be called, freed, by the
    next FMI 2 FMU that logs (see ``fmu_testing.restore_fmpy_logger``)."""
    yield
    from fmu_testing import restore_fmpy_logger

    restore_fmpy_logger()


#: The slow part of the suite, marked ``slow`` so that ``pytest -m "not slow"`` is a fast loop while
#: working (the README's command runs everything). Whole files whose module fixtures build FMUs or run
#: studies, and single tests of 4 s or more, measured with ``pytest --durations=100`` on a 2-core
#: machine (tests/architecture/test_slow_marker.py checks every entry still names a test).
SLOW_FILES = frozenset({
    "tests/compiler/test_build_robust.py", "tests/compiler/test_build_events.py", "tests/compiler/test_cosim_wrap.py",
    "tests/compiler/test_build_event_semantics.py",
    "tests/compiler/test_pipeline_plants.py", "tests/studies/test_compiler_compare.py", "tests/studies/test_sweep.py",
    "tests/cli/test_run_signals.py", "tests/cosim/test_stiff_models.py", "tests/cosim/test_cascade_closed_loop.py",
    "tests/cli/test_cross_check.py", "tests/cli/test_build_library.py", "tests/studies/test_benchmark_controllers.py",
    "tests/studies/test_robustness.py", "tests/studies/test_motor_analysis.py", "tests/cli/test_fmu_faults.py",
    "tests/results/test_theorem1_bound.py", "tests/cli/test_study_progress.py",
    "tests/plant/test_friction_plant.py",
})
SLOW_TESTS = frozenset({
    "tests/results/test_csvfile.py::test_writer_bytes_are_csv_writer_with_repr",
    "tests/cli/test_bad_input.py::test_stiff_or_exploding_loop_ends_naming_gains_and_step",
    "tests/cli/test_bad_input.py::test_no_progress_guard_names_the_solver",
    "tests/cli/test_run.py::test_backstepping_current_run_writes_motor_columns",
    "tests/cli/test_run.py::test_example_script_runs",
    "tests/cli/test_lazy_imports.py::test_simulate_without_plots_loads_no_matplotlib_compiler_or_cluster",
    "tests/ssp/test_ssp_run.py::test_a_voltage_law_on_the_split_plant_follows_the_one_fmu_plant",
    "tests/ssp/test_ssp_run.py::test_run_loop_ssp_on_the_command_line_writes_a_runs_folder",
    # measured under xdist (docs/testing.md): the longest of the fast subset, each with its package still run
    "tests/compiler/test_dependencies.py::test_lists_are_the_model_sparsity_restricted_to_each_variants_knowns",
    "tests/compiler/test_dependencies.py::test_feedthrough_model_lists",
    "tests/compiler/test_fmu_writer_me.py::test_me_fmu_validates_without_problems",
    "tests/compiler/test_object_cache.py::test_a_models_four_fmus_compile_its_model_code_once_and_export_only_fmi_functions",
    "tests/compiler/test_cs_adaptive.py::test_cs_agrees_with_cvode_within_1e_8_of_each_range",
    "tests/controllers/test_unicycle_closed_loop.py::test_120s_with_default_floor_is_finite_and_ends_in_delta_min_ball",
    "tests/controllers/test_compiled.py::test_identical_to_python_on_random_points",
    "tests/controllers/test_sensors.py::test_issue_measurement_default_floor_blows_up_and_safe_floor_stays_bounded_600_s",
    "tests/controllers/test_sensors.py::test_noise_statistics_are_those_asked_for",
    "tests/cosim/test_integrators.py::test_cvode_on_the_stiff_motor_plant_matches_radau",
    "tests/results/test_compare.py::test_write_report_files",
    "tests/cli/test_run.py::test_compare_cascades_command",
    "tests/testing/test_never_vacuous.py::test_exponential_passes_an_exact_decay_with_noise_below_the_tolerance",
    "tests/testing/test_never_vacuous.py::test_converges_fails_on_a_run_that_does_not_reach_its_setpoint",
    "tests/testing/test_never_vacuous.py::test_exponential_fails_when_the_signal_rises_after_the_envelope_fell_below_the_floor",
    "tests/testing/test_never_vacuous.py::test_exponential_fails_on_data_that_breaks_the_claim",
    "tests/testing/test_never_vacuous.py::test_in_tube_passes_a_result_inside_the_tube",
    "tests/testing/test_never_vacuous.py::test_in_tube_fails_on_rows_outside_the_reference_span_unless_told",
    "tests/testing/test_never_vacuous.py::test_exponential_fails_with_a_huge_rate_on_random_data",
    "tests/testing/test_never_vacuous.py::test_in_tube_fails_on_a_result_outside_the_tube_or_the_span",
})


def pytest_collection_modifyitems(config, items):
    """Mark :data:`SLOW_FILES` and :data:`SLOW_TESTS` ``slow`` (a parametrized test by its name)."""
    for item in items:
        path, _, rest = item.nodeid.partition("::")
        if path in SLOW_FILES or f"{path}::{rest.split('[')[0]}" in SLOW_TESTS:
            item.add_marker(pytest.mark.slow)
