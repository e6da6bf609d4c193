"""orchestrate.plant.linearize on the MotorDriven FMU against the analytic Jacobians of its equations.

The FMU's directional derivatives are CasADi forward-mode AD of the same equations, so the two
agree to rounding: 1e-6 relative is the brief's bound, the observed error is ~1e-16.
"""

from __future__ import annotations

import numpy as np
import pytest

from orchestrate.plant.interface import interface_from_dict
from orchestrate.plant.linearize import LinearizationError, linearize
from orchestrate.studies.motor_analysis import (MOVING_POINT, PLANT_OUTPUTS, MotorParams, analytic_linearization,
                                        motor_interface)
from orchestrate.plant.adapter import open_plant

RTOL = 1e-6


@pytest.fixture(scope="module")
def motor_fmu(built_fmus):
    return built_fmus["MotorDriven"]["ME3"]


def _assert_matrices_equal(fmu_sys, ref_sys):
    for m in "ABCD":
        a, b = getattr(fmu_sys, m), getattr(ref_sys, m)
        assert a.shape == b.shape, m
        # relative to the matrix's largest entry (rows differ by 1e3: der(i) vs der(v))
        scale = max(np.abs(b).max(), 1.0)
        assert np.abs(a - b).max() <= RTOL * scale, f"{m}: max diff {np.abs(a - b).max():.3e}"
        # and entry-wise where the entry is not tiny
        big = np.abs(b) > 1e-9 * scale
        assert np.all(np.abs(a - b)[big] <= RTOL * np.abs(b)[big]), m


@pytest.mark.parametrize("point", ["rest", "moving"])
def test_fmu_linearization_equals_analytic_model(motor_fmu, point):
    plant = open_plant(motor_fmu, motor_interface())
    plant.initialize()
    try:
        x, u = (np.zeros(7), np.zeros(2)) if point == "rest" else MOVING_POINT
        sys = linearize(plant, 0.0, x, u)
        params = MotorParams.from_plant(plant)
        _assert_matrices_equal(sys, analytic_linearization(params, x, u))
        assert list(sys.state_labels) == ["x", "y", "theta", "v", "omega", "i_R", "i_L"]
        assert list(sys.input_labels) == ["V_R", "V_L"]
        assert list(sys.output_labels) == list(PLANT_OUTPUTS)
    finally:
        plant.close()


def test_nonlinear_terms_with_offset_centre_of_mass(motor_fmu):
    # d != 0: the m d omega^2 and m d omega v terms make A depend on (v, omega); the FMU must
    # see the changed parameter (start value at initialization) and so must the analytic model.
    d = 0.05
    plant = open_plant(motor_fmu, motor_interface())
    plant.initialize({"d": d})
    try:
        x, u = MOVING_POINT
        sys = linearize(plant, 0.0, x, u)
        params = MotorParams.from_plant(plant, {"d": d})
        assert params.d == d
        ref = analytic_linearization(params, x, u)
        _assert_matrices_equal(sys, ref)
        # the coupling entries really are there (and differ from the d = 0 model)
        Mv, Mw = np.diag(params.mass_matrix)
        assert sys.A[3, 4] == pytest.approx(2 * params.m * d * x[4] / Mv, rel=1e-12)
        assert sys.A[4, 3] == pytest.approx(-params.m * d * x[4] / Mw, rel=1e-12)
        no_d = analytic_linearization(MotorParams(**(params.as_dict() | {"d": 0.0})), x, u)
        assert np.abs(sys.A - no_d.A).max() > 1e-2
    finally:
        plant.close()


def test_subsets_names_and_unit_scaling(motor_fmu):
    plant = open_plant(motor_fmu, motor_interface())
    plant.initialize()
    full = linearize(plant)
    part = linearize(plant, inputs=["V_L"], outputs=["w_R", "i_L"])
    np.testing.assert_array_equal(part.B[:, 0], full.B[:, 1])
    np.testing.assert_array_equal(part.C, full.C[[7, 6], :])
    plant.close()
    # an interface that says the FMU's voltage is in mV and its currents in mA: B in A/(V s)
    # of SI roles must then be 1000x the raw one, C of the currents 1e-3x.
    milli = interface_from_dict({"plant": "motor_driven",
                                 "inputs": {"V_R": {"name": "V_R", "unit": "mV"}, "V_L": {"name": "V_L", "unit": "mV"}},
                                 "outputs": {"i_R": {"name": "i_R", "unit": "mA"}, "i_L": {"name": "i_L", "unit": "mA"}}})
    plant = open_plant(motor_fmu, milli)
    plant.initialize()
    scaled = linearize(plant)
    plant.close()
    np.testing.assert_allclose(scaled.B, full.B[:, :2] * 1e3, rtol=1e-15)
    rows = [list(scaled.output_labels).index(n) for n in ("i_R", "i_L")]
    np.testing.assert_allclose(scaled.C[rows], full.C[[5, 6]] * 1e-3, rtol=1e-15)
    np.testing.assert_array_equal(scaled.A, full.A)


def test_bad_requests_are_one_line_errors(built_fmus, motor_fmu):
    plant = open_plant(motor_fmu, motor_interface())
    with pytest.raises(LinearizationError, match="x must have 7 entries"):
        linearize(plant, x=[0.0, 1.0])
    with pytest.raises(LinearizationError, match="neither an output role"):
        linearize(plant, outputs=["nope"])
    with pytest.raises(LinearizationError, match="not an input"):
        linearize(plant, inputs=["v"])
    plant.close()
    cs = open_plant(built_fmus["MotorDriven"]["CS3"], motor_interface())
    with pytest.raises(LinearizationError, match="Model Exchange"):
        linearize(cs)


def test_the_directional_derivative_flag_is_read_from_the_archive_once(motor_fmu, monkeypatch):
    """A Jacobian asks the flag once per column: the archive is opened for it once per plant, not 7 times."""
    import zipfile

    from orchestrate.plant import variable_access

    opened: list[str] = []
    real = zipfile.ZipFile

    class Counting(real):
        def __init__(self, file, *args, **kwargs):
            opened.append(str(file))
            super().__init__(file, *args, **kwargs)

    plant = open_plant(motor_fmu, motor_interface())
    plant.initialize()
    try:
        monkeypatch.setattr(variable_access.zipfile, "ZipFile", Counting)
        linearize(plant, 0.0, np.zeros(7), np.zeros(2))
        assert plant.provides_directional_derivatives is True
        assert opened == [str(motor_fmu)]
    finally:
        plant.close()
