"""FMI 2.0 Model Exchange FMUs made by orchestrate.compiler.me2_wrap from the ME3 FMUs (fmus/<Model>_ME2.fmu).

The ME2 FMU recompiles the ME3 FMU's C code behind FMI 2 calls, so everything it computes
(derivatives, outputs, directional derivatives, whole trajectories) must equal ME3's bit for
bit; these tests also drive orchestrate.plant.adapter's FMI 2 ME path, which no other FMU exercises.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from orchestrate.compiler.me2_wrap import wrap_me2
from orchestrate.compiler.fmu_writer import FMUBuildError
from orchestrate.controllers.dixon.regulator import DixonRegulator
from orchestrate.controllers.dixon.gains import DixonGains
from orchestrate.plant.interface import PlantInterface, RoleMap
from orchestrate.plant.linearize import linearize
from orchestrate.cosim.master import simulate
from orchestrate.plant.adapter import Plant, open_plant

from dependency_testing import check_initial, check_me_runtime, listed_dependencies, test_plant

MODELS = ["Kinematic", "RigidBody", "MotorDriven", "MotorDrivenFlat", "KinematicClosedLoop"]


def _interface(fmu):
    """The plants use the project's default interface; the closed loop (no inputs) reads every output."""
    if "ClosedLoop" not in fmu.name:
        return None
    md = read_model_description(str(fmu), validate=False)
    return PlantInterface("closed_loop", (), tuple(RoleMap(v.name, v.name) for v in md.modelVariables
                                                  if v.causality == "output"), "test")


def _plant(fmu) -> Plant:
    return open_plant(fmu, _interface(fmu))


def _reals(plant: Plant) -> list[str]:
    """Every variable but the time: states, inputs, parameters, outputs, der(x)."""
    return [v.name for v in plant.model_description.modelVariables if v.causality != "independent"]


def _random_point(rng, plant: Plant):
    return rng.uniform(0.0, 20.0), rng.normal(0.0, 1.5, plant.nx), rng.normal(0.0, 2.0, len(plant.input_roles))


def _random_parameters(rng, plant: Plant) -> dict[str, float]:
    return {v.name: float(v.start) * rng.uniform(0.7, 1.3) + (0.02 if float(v.start) == 0.0 else 0.0)
            for v in plant.model_description.modelVariables if v.causality == "parameter"}


@pytest.mark.parametrize("model", MODELS)
def test_me2_fmu_validates_without_problems(built_fmus, model):
    assert validate_fmu(str(built_fmus[model]["ME2"])) == []


@pytest.mark.parametrize("model", MODELS)
def test_me2_variables_equal_me3_variables(built_fmus, model):
    me3, me2 = (read_model_description(str(built_fmus[model][v])) for v in ("ME3", "ME2"))
    assert (me2.fmiVersion, me2.coSimulation, me2.modelExchange is not None) == ("2.0", None, True)
    assert (me2.modelName, me2.description, me2.guid) == (me3.modelName, me3.description, me3.instantiationToken)
    assert me2.modelExchange.modelIdentifier == me3.modelExchange.modelIdentifier

    def table(md):
        return [(v.name, v.valueReference, v.causality, v.variability, v.initial, v.unit, v.description,
                 None if v.start is None else float(v.start),
                 None if v.derivative is None else v.derivative.name) for v in md.modelVariables]

    assert table(me2) == table(me3)
    # the state order (Derivatives) is the ME3 one, so state vectors are interchangeable
    assert [d.variable.name for d in me2.derivatives] == [d.variable.name for d in me3.derivatives]
    # every unit has a definition
    with zipfile.ZipFile(built_fmus[model]["ME2"]) as archive:
        root = ET.fromstring(archive.read("modelDescription.xml"))
    assert {u.get("name") for u in root.iter("Unit")} == {v.unit for v in me3.modelVariables if v.unit}
    assert root.find("ModelExchange").get("providesDirectionalDerivative") == "true"
    assert root.get("numberOfEventIndicators") == "0"


@pytest.mark.parametrize("model", MODELS)
def test_me2_model_structure(built_fmus, model):
    """Outputs, Derivatives, InitialUnknowns by the FMI 2.0 rules; the dependencies are the ME3 lists
    (FMI 3 knowns: also the parameters) without the parameters; InitialUnknowns are ordered by index."""
    me3, me2 = (read_model_description(str(built_fmus[model][v])) for v in ("ME3", "ME2"))
    index = {v.name: i for i, v in enumerate(me2.modelVariables, start=1)}
    assert [u.variable.name for u in me2.outputs] == [v.name for v in me2.modelVariables if v.causality == "output"]
    initial = [index[u.variable.name] for u in me2.initialUnknowns]
    assert initial == sorted(initial)
    assert {u.variable.name for u in me2.initialUnknowns} == {u.variable.name for u in me3.initialUnknowns}
    states = {d.variable.derivative.name for d in me2.derivatives}
    inputs = {v.name for v in me2.modelVariables if v.causality == "input"}
    fmi3 = {u.variable.name: {v.name for v in u.dependencies} for u in [*me3.outputs, *me3.derivatives]}
    for u in [*me2.outputs, *me2.derivatives]:
        deps = {v.name for v in u.dependencies}
        assert deps <= states | inputs | {"time"}, u.variable.name
        assert deps == fmi3[u.variable.name] & (states | inputs | {"time"}), u.variable.name
    exact = {v.name for v in me2.modelVariables if v.initial == "exact"}
    fmi3 = {u.variable.name: {v.name for v in u.dependencies} for u in me3.initialUnknowns}
    for u in me2.initialUnknowns:
        assert {v.name for v in u.dependencies} <= exact | inputs | {"time"}, u.variable.name
        assert {v.name for v in u.dependencies} == fmi3[u.variable.name], u.variable.name


@pytest.mark.parametrize("model", MODELS)
def test_me2_dependencies_list_every_known_that_changes_an_unknown(built_fmus, model):
    """Perturbing a known not listed in an unknown's ``dependencies`` leaves it bit-identical:
    at random points for Outputs/Derivatives (time, states, inputs), and at initialization for
    InitialUnknowns (inputs, start values of states and parameters, start time).
    (ME3, CS3 and CS2: tests/compiler/test_dependencies.py, with the same checks.)"""
    rng = np.random.default_rng(7)
    plant = test_plant(built_fmus[model]["ME2"])
    seen = check_me_runtime(plant, rng, parameters=False)  # FMI 2: parameters are no run-time knowns
    listed = dict(zip(*listed_dependencies([*plant.model_description.outputs,
                                            *plant.model_description.derivatives])))
    if model == "KinematicClosedLoop":  # delta_d = alpha0 exp(-alpha1 t): time is listed (CasADi omits it)
        assert "time" in listed["delta_d"] and "time" in seen["delta_d"]
    check_initial(plant, rng)


@pytest.mark.parametrize("model", MODELS)
def test_me2_derivatives_and_outputs_equal_me3_at_random_points(built_fmus, model):
    """Through orchestrate.plant.adapter (its FMI 2 ME path): the same C code, so bit-identical values,
    including after non-default parameters and a non-zero start time."""
    rng = np.random.default_rng(2000)
    plants = {v: _plant(built_fmus[model][v]) for v in ("ME3", "ME2")}
    params = _random_parameters(rng, plants["ME3"])
    t0 = 0.25
    try:
        for p in plants.values():
            p.initialize(params, start_time=t0)
        names = _reals(plants["ME3"])
        # after initialization, before any SetTime: the start time reached the model
        first = {v: p.get_values(names) for v, p in plants.items()}
        assert np.array_equal(first["ME2"], first["ME3"])
        assert np.array_equal(plants["ME2"].states(), plants["ME3"].states())
        for _ in range(50):
            t, x, u = _random_point(rng, plants["ME3"])
            got = {}
            for v, p in plants.items():
                dx = p.derivatives(t, x, u)
                y = p.outputs_at(t, x, u)
                got[v] = (dx, y, p.outputs(), p.get_values(names))
            for a, b in zip(got["ME2"], got["ME3"]):
                assert np.array_equal(a, b), model
        assert plants["ME2"].nx == plants["ME3"].nx and plants["ME2"].state_names == plants["ME3"].state_names
        for p in plants.values():
            p.completed_step(t, x)  # completedIntegratorStepNotNeeded, but callable
        assert plants["ME2"].needs_completed_step is False
    finally:
        for p in plants.values():
            p.close()


def test_me2_sees_the_fmi2_time(built_fmus):
    """fmi2SetTime and fmi2SetupExperiment reach the FMI 3 code (the patched stale-time defect):
    the closed loop's delta_d = alpha0 exp(-alpha1 t) follows the time alone."""
    plant = _plant(built_fmus["KinematicClosedLoop"]["ME2"])
    a0, a1, floor = (plant.start_value(n) for n in ("alpha0", "alpha1", "delta_min"))

    def delta_d(t):  # the floored (17) of WMR.Control.DixonRegulator
        return np.sqrt(a0**2 * np.exp(-2.0 * a1 * t) + floor**2)

    no_u = np.zeros(0)
    try:
        plant.initialize(start_time=2.0)
        assert plant.get_values(["delta_d"])[0] == pytest.approx(delta_d(2.0), rel=1e-14)
        x, col = plant.states(), plant.output_roles.index("delta_d")
        for t in (0.0, 3.0, 7.5, 3.0):
            plant.state_derivatives(t, x)
            assert plant.get_values(["delta_d"])[0] == pytest.approx(delta_d(t), rel=1e-14)
            assert plant.outputs_at(t, x, no_u)[col] == pytest.approx(delta_d(t), rel=1e-14)
    finally:
        plant.close()


def _dixon():
    return DixonRegulator(DixonGains(k=1.0, alpha0=3.0, alpha1=0.4))


def test_master_records_on_me2_equal_me3(built_fmus):
    """The master's Python loop: sampled (RK4) identical, continuous (DOP853) identical too."""
    for mode in ("sampled", "continuous"):
        res = {v: simulate(open_plant(built_fmus["Kinematic"][v]), _dixon(), stop_time=5.0, step=0.01,
                           initial_pose=(-1.0, -1.0, 1.57), loop="python", mode=mode)
               for v in ("ME3", "ME2")}
        assert res["ME2"].status == res["ME3"].status == "completed"
        assert res["ME2"].names == res["ME3"].names
        assert np.array_equal(res["ME2"].data, res["ME3"].data), mode
        assert res["ME2"].meta["fmi_version"] == "2.0"
    assert np.abs(res["ME2"]["x"][-1] + 1.0) > 0.5  # the robot moved


def test_master_dop853_on_me2_equals_me3(built_fmus):
    res = {v: simulate(open_plant(built_fmus["Kinematic"][v]), _dixon(), stop_time=2.0, step=0.01,
                       initial_pose=(-1.0, -1.0, 1.57), loop="python", integrator="dop853")
           for v in ("ME3", "ME2")}
    assert np.array_equal(res["ME2"].data, res["ME3"].data)


@pytest.mark.parametrize("mode", ["sampled", "continuous"])
def test_backstepping_on_rigid_body_me2_equals_me3(built_fmus, mode):
    """A dynamic plant with parameters the controller reads from the FMU (FMI 2 start values)."""
    from orchestrate.controllers.dynamic.backstepping import make_backstepping

    res = {}
    for v in ("ME3", "ME2"):
        plant = open_plant(built_fmus["RigidBody"][v])
        ctrl = make_backstepping({}, (0.0, 0.0, 0.0), plant, start_values={"m": 10.0})
        res[v] = simulate(plant, ctrl, stop_time=2.0, step=1e-2, mode=mode, initial_pose=(-1.0, -1.0, 1.0),
                          start_values={"m": 10.0}, loop="python")
    assert res["ME2"].status == "completed"
    assert np.array_equal(res["ME2"].data, res["ME3"].data)


@pytest.mark.parametrize("solver", ["CVode", "Euler"])
def test_fmpy_simulate_fmu_on_me2_equals_me3(built_fmus, solver):
    """fmpy's own FMI 2 ME driver (event iteration, completedIntegratorStep, CVode or Euler)."""
    kw = dict(solver=solver, stop_time=3.0, output_interval=0.01,
              start_values={"v": 0.5, "omega": 0.3, "theta": 0.2, "x": -1.0})
    r = {v: simulate_fmu(str(built_fmus["Kinematic"][v]), **kw) for v in ("ME3", "ME2")}
    assert r["ME2"].dtype.names == r["ME3"].dtype.names == ("time", "x", "y", "theta")
    for name in r["ME3"].dtype.names:
        assert np.array_equal(r["ME2"][name], r["ME3"][name]), name
    assert r["ME2"]["theta"][-1] == pytest.approx(0.2 + 0.3 * 3.0, rel=1e-9)  # theta' = omega
    assert r["ME2"]["time"][-1] == pytest.approx(3.0)


@pytest.mark.parametrize("model", ["Kinematic", "RigidBody", "MotorDriven", "KinematicClosedLoop"])
def test_me2_directional_derivatives_equal_me3(built_fmus, model):
    """fmi2GetDirectionalDerivative is fmi3GetDirectionalDerivative: the full Jacobian of
    (der(x), outputs) w.r.t. (states, inputs) at random points, bit-identical."""
    rng = np.random.default_rng(3)
    plants = {v: _plant(built_fmus[model][v]) for v in ("ME3", "ME2")}
    try:
        for p in plants.values():
            p.initialize()
        md = plants["ME3"].model_description
        unknowns = [d.variable.name for d in md.derivatives] + [v.name for v in md.modelVariables
                                                                if v.causality == "output"]
        knowns = list(plants["ME3"].state_names) + [v.name for v in md.modelVariables if v.causality == "input"]
        for _ in range(5):
            t, x, u = _random_point(rng, plants["ME3"])
            jac = {}
            for v, p in plants.items():
                p.derivatives(t, x, u)
                jac[v] = np.column_stack([p.directional_derivative(unknowns, [k], [1.0]) for k in knowns])
            assert np.array_equal(jac["ME2"], jac["ME3"])
            assert np.any(jac["ME2"] != 0.0)
    finally:
        for p in plants.values():
            p.close()


def test_linearize_on_me2_equals_me3(built_fmus):
    lin = {}
    for v in ("ME3", "ME2"):
        plant = open_plant(built_fmus["MotorDriven"][v])
        try:
            lin[v] = linearize(plant, 0.5, x=[0.1, -0.2, 0.3, 0.4, 0.1, 1.0, 2.0], u=[6.0, 4.0])
        finally:
            plant.close()
    for m in ("A", "B", "C", "D"):
        assert np.array_equal(getattr(lin["ME2"], m), getattr(lin["ME3"], m)), m


def test_me2_state_vector_length_is_checked(built_fmus):
    """fmi2GetDerivatives etc. refuse a wrong nx (CasADi's FMI 3 function would write N_X values)."""
    from ctypes import c_double

    plant = _plant(built_fmus["Kinematic"]["ME2"])
    try:
        plant.initialize()
        fmu = plant._fmu
        buf = (c_double * 8)()
        for name in ("fmi2GetDerivatives", "fmi2GetContinuousStates", "fmi2SetContinuousStates",
                     "fmi2GetNominalsOfContinuousStates"):
            assert fmu._functions[name](fmu.component, buf, 2) == 3, name  # fmi2Error
            assert fmu._functions[name](fmu.component, buf, 3) == 0, name
        assert fmu._functions["fmi2GetEventIndicators"](fmu.component, buf, 0) == 0
        assert fmu.newDiscreteStates() == (False, False, False, False, False, 0.0)
        assert fmu.completedIntegratorStep() == (False, False)
    finally:
        plant.close()


def test_wrap_me2_refuses_what_it_cannot_wrap(tmp_path, built_fmus):
    with pytest.raises(FMUBuildError, match="not found"):
        wrap_me2(tmp_path / "missing.fmu", tmp_path / "out.fmu")
    with pytest.raises(FMUBuildError, match="not an FMI 3.0 Model Exchange FMU"):
        wrap_me2(built_fmus["Kinematic"]["CS2"], tmp_path / "out.fmu")
    broken = tmp_path / "broken.fmu"
    broken.write_bytes(b"not a zip")
    with pytest.raises(FMUBuildError, match="not an FMU archive"):
        wrap_me2(broken, tmp_path / "out.fmu")
    assert not (tmp_path / "out.fmu").exists()


def test_missing_project_me2_fmu_is_recognised_for_auto_build():
    from orchestrate.compiler.pipeline import VARIANTS
    from orchestrate.scenario.project import _PROJECT_FMU

    assert "ME2" in VARIANTS
    for variant in VARIANTS:
        m = _PROJECT_FMU.match(f"MotorDrivenFlat_{variant}.fmu")
        assert m and (m["model"], m["variant"]) == ("MotorDrivenFlat", variant)


def test_plant_runs_the_initial_event_iteration_to_its_end(built_fmus, monkeypatch):
    """Plant.initialize calls fmi2NewDiscreteStates until newDiscreteStatesNeeded is false (the
    project's FMUs need one call; an FMU with initial events may need more), and gives up
    with a PlantError on an iteration that never ends."""
    from fmpy.fmi2 import FMU2Model

    from orchestrate.plant.adapter import PlantError

    calls = []
    original = FMU2Model.newDiscreteStates

    def needs(n):
        def new_discrete_states(self):
            calls.append(1)
            flags = original(self)
            assert flags[0] is False  # the ME2 FMU itself never asks for another update
            return (len(calls) < n,) + flags[1:]
        return new_discrete_states

    plant = _plant(built_fmus["Kinematic"]["ME2"])
    monkeypatch.setattr(FMU2Model, "newDiscreteStates", needs(3))
    plant.initialize()
    plant.close()
    assert len(calls) == 3
    calls.clear()
    monkeypatch.setattr(FMU2Model, "newDiscreteStates", needs(10**6))
    with pytest.raises(PlantError, match="event iteration did not end"):
        plant.initialize()
    plant.close()
