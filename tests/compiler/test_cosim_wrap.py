"""FMI 3.0 / 2.0 Co-Simulation FMUs made by orchestrate.compiler.cosim_wrap from the ME FMUs."""

from __future__ import annotations

import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from orchestrate.compiler.cosim_wrap import experiment_tolerance, wrap_cosim
from orchestrate.compiler.fmu_writer import DEFAULT_TOLERANCE, FMUBuildError, write_me_fmu

from fmu_testing import SYNTHETIC_MODELS, cs_run, me_held_inputs, open_fmu

STEP = 1e-3  # the CS FMUs' DefaultExperiment stepSize [s]
LOOSE = 1e-4  # a loose default tolerance, where the integrator's error shows in the result
MODELS = list(SYNTHETIC_MODELS)
VERSIONS = (3, 2)


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """``{name: {"ode", "ME3", "CS3", "CS2"}}``: every FMU built once for this module (the gcc objects
    shared as ``wmr-cosim build`` shares them: each model's CasADi code compiled once)."""
    root = tmp_path_factory.mktemp("cs_fmus")
    objects = root / ".objects"
    out = {}
    for name, make in SYNTHETIC_MODELS.items():
        ode = make()
        me = write_me_fmu(ode, root / f"{name}_ME3.fmu", object_cache=objects)
        entry = {"ode": ode, "ME3": open_fmu(me, root / f"{name}_ME3")}
        for version in VERSIONS:
            cs = wrap_cosim(me, root / f"{name}_CS{version}.fmu", fmi_version=version, step=STEP,
                            object_cache=objects)
            entry[f"CS{version}"] = open_fmu(cs, root / f"{name}_CS{version}")
            if name == "oscillator":
                cs = wrap_cosim(me, root / f"{name}_CS{version}_loose.fmu", fmi_version=version, step=STEP,
                                tolerance=LOOSE, object_cache=objects)
                entry[f"CS{version}_loose"] = open_fmu(cs, root / f"{name}_CS{version}_loose")
        out[name] = entry
    return out


def _inputs(ode):
    """Time-varying inputs around the start values (held per communication step by both sides)."""
    def inputs(t: float) -> dict[str, float]:
        return {v.name: v.start + 0.4 * np.sin(1.7 * t + i) for i, v in enumerate(ode.inputs)}
    return inputs


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("name", MODELS)
def test_cs_fmu_validates_without_problems(built, name, version):
    assert validate_fmu(str(built[name][f"CS{version}"].path)) == []


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("name", MODELS)
def test_cs_interface_equals_me_interface(built, name, version):
    me, cs = built[name]["ME3"], built[name][f"CS{version}"]
    assert cs.md.coSimulation is not None and cs.md.modelExchange is None
    assert (cs.md.modelName, cs.md.description) == (me.md.modelName, me.md.description)

    def interface(fmu):
        return {v.name: (v.causality, v.variability, v.unit, v.description,
                         None if v.start is None else float(v.start), v.valueReference)
                for v in fmu.md.modelVariables if v.causality in ("input", "output", "parameter")}

    assert interface(cs) == interface(me)
    with zipfile.ZipFile(cs.path) as archive:
        root = ET.fromstring(archive.read("modelDescription.xml"))
    assert {u.get("name") for u in root.iter("Unit")} == {v.unit for v in me.md.modelVariables if v.unit}
    experiment = root.find("DefaultExperiment")
    assert experiment.get("stepSize") == repr(STEP)
    assert float(experiment.get("tolerance")) == DEFAULT_TOLERANCE == float(me.md.defaultExperiment.tolerance)
    assert cs.md.coSimulation.fixedInternalStepSize is None      # the internal steps follow the error control


@pytest.mark.parametrize("grid_step", [10 * STEP, 12.5 * STEP])  # a multiple of the default step, and not
@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("name", MODELS)
def test_cs_trajectory_agrees_with_solve_ivp_over_the_me_fmu(built, name, version, grid_step):
    # the reference: scipy's DOP853 (rtol 1e-12) on the ME FMU's derivatives, inputs held per interval
    entry = built[name]
    ode, outputs = entry["ode"], [v.name for v in entry["ode"].outputs]
    t_grid = 0.2 + grid_step * np.arange(41)
    reference = me_held_inputs(entry["ME3"], t_grid, _inputs(ode), outputs=outputs)
    result = cs_run(entry[f"CS{version}"], t_grid, _inputs(ode), outputs=outputs, tolerance=1e-10)
    # local errors below 1e-10 * (1 + |x|) per step, over ~0.5 s of smooth motion with O(1) states:
    # measured <= 1.2e-12 (the oscillator); 1e-9 bounds it with the reference's own error
    np.testing.assert_allclose(result, reference, rtol=0, atol=1e-9)


@pytest.mark.parametrize("version", VERSIONS)
def test_the_default_tolerance_is_the_one_built_in_and_a_passed_one_overrides_it(built, version):
    # the oscillator built with a loose default tolerance (1e-4): without a tolerance from the importer
    # its run is the one at 1e-4 bit for bit and far off the reference; with 1e-10 passed it is close
    entry = built["oscillator"]
    params, outputs = {"k": 9.0, "c": 0.1, "m": 0.5}, ["pos", "energy"]  # omega ~ 4.2 rad/s
    t_grid = 0.25 * np.arange(17)
    inputs = _inputs(entry["ode"])
    fmu = entry[f"CS{version}_loose"]
    assert float(fmu.md.defaultExperiment.tolerance) == LOOSE
    reference = me_held_inputs(entry["ME3"], t_grid, inputs, params=params, outputs=outputs)
    default = cs_run(fmu, t_grid, inputs, params=params, outputs=outputs)
    np.testing.assert_array_equal(default, cs_run(fmu, t_grid, inputs, params=params, outputs=outputs, tolerance=LOOSE))
    tight = cs_run(fmu, t_grid, inputs, params=params, outputs=outputs, tolerance=1e-10)
    assert np.abs(tight - reference).max() < 1e-8         # measured 1.3e-9 (energy ~4.5)
    assert np.abs(default - reference).max() > 1e-5       # the loose tolerance shows (measured 5e-4)
    # the project's default build: without a tolerance, the run at DEFAULT_TOLERANCE
    own = entry[f"CS{version}"]
    np.testing.assert_array_equal(cs_run(own, t_grid, inputs, params=params, outputs=outputs),
                                  cs_run(own, t_grid, inputs, params=params, outputs=outputs, tolerance=DEFAULT_TOLERANCE))


@pytest.mark.parametrize("version", VERSIONS)
def test_cs_unicycle_matches_the_exact_solution(built, version):
    # constant v, omega: theta = theta0 + omega t, x = x0 + v/omega (sin theta - sin theta0), ...
    fmu = built["unicycle"][f"CS{version}"]
    v, omega, (x0, y0, th0) = 0.8, -1.3, (0.1, -0.2, 0.3)
    t_grid = np.linspace(0.0, 2.0, 21)
    out = cs_run(fmu, t_grid, lambda t: {"v": v, "omega": omega}, outputs=["x", "y", "theta"], tolerance=1e-12)
    theta = th0 + omega * t_grid
    exact = np.column_stack([x0 + v / omega * (np.sin(theta) - np.sin(th0)),
                             y0 - v / omega * (np.cos(theta) - np.cos(th0)), theta])
    # local errors below 1e-12 * (1 + |x|) per step over 2 s: measured 1.2e-13; 1e-10 leaves margin
    np.testing.assert_allclose(out, exact, rtol=0, atol=1e-10)


@pytest.mark.parametrize("version", VERSIONS)
def test_cs_time_dependent_model_matches_the_exact_solution(built, version):
    # q' = sin t + u (u constant): q = q0 + cos t0 - cos t + u (t - t0); output s = t q
    fmu = built["time_dependent"][f"CS{version}"]
    t_grid = np.linspace(0.5, 3.0, 11)
    out = cs_run(fmu, t_grid, lambda t: {"u": 0.25}, outputs=["q", "s"], tolerance=1e-12)
    q = 0.5 + np.cos(0.5) - np.cos(t_grid) + 0.25 * (t_grid - 0.5)
    np.testing.assert_allclose(out, np.column_stack([q, t_grid * q]), rtol=0, atol=1e-11)


@pytest.mark.parametrize("version", VERSIONS)
def test_cs_parameters_set_by_start_values(built, version):
    entry = built["oscillator"]
    params = {"k": 9.0, "c": 0.1, "m": 0.5}
    t_grid = np.linspace(0.0, 2.0, 41)
    outputs = ["pos", "energy"]
    free = cs_run(entry[f"CS{version}"], t_grid, lambda t: {"F": 0.0}, params=params, outputs=outputs, tolerance=1e-12)
    reference = me_held_inputs(entry["ME3"], t_grid, lambda t: {"F": 0.0}, params=params, outputs=outputs)
    np.testing.assert_allclose(free, reference, rtol=0, atol=1e-10)
    # as the ODE says: underdamped oscillation, omega_d = sqrt(k/m - (c/2m)^2), pos0 = 1, vel0 = 0
    zeta_w, w_d = params["c"] / (2 * params["m"]), np.sqrt(params["k"] / params["m"] - (params["c"] / (2 * params["m"])) ** 2)
    pos = np.exp(-zeta_w * t_grid) * (np.cos(w_d * t_grid) + zeta_w / w_d * np.sin(w_d * t_grid))
    np.testing.assert_allclose(free[:, 0], pos, rtol=0, atol=1e-9)
    default = cs_run(entry[f"CS{version}"], t_grid, lambda t: {"F": 0.0}, outputs=outputs)
    assert np.abs(default[:, 0] - free[:, 0]).max() > 0.1


def test_wrap_cosim_rejects_what_it_cannot_wrap(built, tmp_path):
    out = tmp_path / "x_CS3.fmu"
    with pytest.raises(FMUBuildError, match="not an FMI 3.0 Model Exchange FMU"):
        wrap_cosim(built["unicycle"]["CS3"].path, out, fmi_version=3)
    with pytest.raises(FMUBuildError, match="fmi_version must be 2 or 3"):
        wrap_cosim(built["unicycle"]["ME3"].path, out, fmi_version=1)
    for bad in (0.0, -1e-8, float("nan"), float("inf"), "1e-8"):
        with pytest.raises(FMUBuildError, match="tolerance must be a positive number"):
            wrap_cosim(built["unicycle"]["ME3"].path, out, fmi_version=3, tolerance=bad)
    (tmp_path / "junk.fmu").write_bytes(b"not a zip")
    with pytest.raises(FMUBuildError, match="not an FMU archive"):
        wrap_cosim(tmp_path / "junk.fmu", out, fmi_version=2)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["junk.fmu"]


@pytest.mark.parametrize("text, expected", [("1e-07", 1e-7), ("0.5", 0.5), (None, None)])
def test_the_default_experiment_tolerance_is_read(text, expected):
    root = ET.fromstring('<fmiModelDescription modelName="M"><DefaultExperiment stepSize="0.1"/></fmiModelDescription>')
    if text is not None:
        root.find("DefaultExperiment").set("tolerance", text)
    assert experiment_tolerance(root) == expected
    assert experiment_tolerance(ET.fromstring('<fmiModelDescription modelName="M"/>')) is None


@pytest.mark.parametrize("text", ["0", "-1e-8", "nan", "inf", "abc", ""])
def test_a_bad_default_experiment_tolerance_is_refused(text):
    root = ET.fromstring(f'<fmiModelDescription modelName="M"><DefaultExperiment tolerance="{text}"/></fmiModelDescription>')
    with pytest.raises(FMUBuildError, match="M: DefaultExperiment tolerance must be a positive number"):
        experiment_tolerance(root)
