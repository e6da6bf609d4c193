"""FMI 3.0 Model Exchange FMUs written by orchestrate.compiler.fmu_writer, on synthetic ExplicitODEs."""

from __future__ import annotations

import ctypes
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest
from fmpy.fmi3 import FMU3Model, fmi3Boolean, fmi3Float64, fmi3OK
from fmpy.validation import validate_fmu

from orchestrate.compiler.fmu_writer import FMUBuildError, unit_definition, write_me_fmu
from orchestrate.compiler.ode import ExplicitODE, Variable

from fmu_testing import SYNTHETIC_MODELS, me_eval, me_instance, me_jacobian, open_fmu


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """``{name: (ode, OpenedFMU)}``: each synthetic model written once for this module."""
    root = tmp_path_factory.mktemp("me_fmus")
    out = {}
    for name, make in SYNTHETIC_MODELS.items():
        ode = make()
        path = write_me_fmu(ode, root / f"{name}_ME3.fmu")
        out[name] = (ode, open_fmu(path, root / f"{name}_unzipped"))
    return out


MODELS = list(SYNTHETIC_MODELS)


def _xml(fmu) -> ET.Element:
    with zipfile.ZipFile(fmu.path) as archive:
        return ET.fromstring(archive.read("modelDescription.xml"))


def _random_points(ode: ExplicitODE, n: int, seed: int):
    """Points (t, x, u, p) around the start values; t in [0, 3] s."""
    rng = np.random.default_rng(seed)
    x0 = np.array([v.start for v in ode.states])
    u0 = np.array([v.start for v in ode.inputs])
    for _ in range(n):
        yield (float(rng.uniform(0.0, 3.0)), x0 + rng.uniform(-1, 1, x0.shape),
               u0 + rng.uniform(-1, 1, u0.shape))


@pytest.mark.parametrize("name", MODELS)
def test_me_fmu_validates_without_problems(built, name):
    # Without the XML fixes fmpy reports the __assign__ names, the undefined units and the
    # InitialUnknowns of exact outputs (seen on the raw CasADi export).
    assert validate_fmu(str(built[name][1].path)) == []


@pytest.mark.parametrize("name", MODELS)
def test_units_descriptions_and_model_info_in_xml(built, name):
    ode, fmu = built[name]
    root = _xml(fmu)
    assert root.get("modelName") == ode.name
    assert root.get("description") == ode.description
    assert root.find("ModelExchange").get("modelIdentifier") == ode.model_identifier
    assert root.find("ModelExchange").get("providesDirectionalDerivatives") == "true"
    defined = {u.get("name") for u in root.iter("Unit")}
    by_name = {v.get("name"): v for v in root.find("ModelVariables")}
    for var in [*ode.states, *ode.inputs, *ode.parameters, *ode.outputs]:
        element = by_name[var.name]
        assert element.get("description") == (var.description or None)
        assert element.get("unit") == (var.unit or None)
        if var.unit:
            assert var.unit in defined
    assert not [n for n in by_name if n.startswith("__")]  # CasADi's eq() helpers are gone
    for state in ode.states:  # der(x) carries x's unit per second (CasADi leaves it blank)
        der = by_name[f"der({state.name})"]
        assert der.get("description") == f"time derivative of {state.name}"
        if state.unit:
            assert der.get("unit") in defined and der.get("unit").startswith(state.unit.split("/")[0])


@pytest.mark.parametrize("name", MODELS)
def test_causality_variability_and_start(built, name):
    ode, fmu = built[name]
    variables = {v.name: v for v in fmu.md.modelVariables}
    output_names = {v.name for v in ode.outputs}
    assert fmu.states == [v.name for v in ode.states]
    for var in ode.states:
        v = variables[var.name]
        assert v.causality == ("output" if var.name in output_names else "local")
        assert (v.initial, float(v.start)) == ("exact", var.start)
        assert variables[f"der({var.name})"].derivative is v
    for var in ode.inputs:
        assert (variables[var.name].causality, float(variables[var.name].start)) == ("input", var.start)
    for var in ode.parameters:
        v = variables[var.name]
        assert (v.causality, v.variability, float(v.start)) == ("parameter", "tunable", var.start)
    for var in ode.outputs:
        assert variables[var.name].causality == "output"
    assert [v.name for v in fmu.md.modelVariables if v.causality == "independent"] == ["time"]


@pytest.mark.parametrize("name", MODELS)
def test_derivatives_and_outputs_equal_the_rhs(built, name):
    ode, fmu = built[name]
    points = list(_random_points(ode, 8, seed=1))
    p = np.array([v.start for v in ode.parameters])
    results = me_eval(fmu, [(t, x, dict(zip([v.name for v in ode.inputs], u))) for t, x, u in points],
                      outputs=[v.name for v in ode.outputs])
    for (t, x, u), (xdot, y) in zip(points, results):
        xdot_ref, y_ref = (np.asarray(a, dtype=float).ravel() for a in ode.rhs(t, x, u, p))
        # same double-precision expression graph in C and in CasADi's VM: a few ulp at most
        np.testing.assert_allclose(xdot, xdot_ref, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(y, y_ref, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("name", MODELS)
def test_directional_derivatives_match_finite_differences(built, name):
    ode, fmu = built[name]
    states, inputs = [v.name for v in ode.states], [v.name for v in ode.inputs]
    unknowns = [f"der({s})" for s in states] + [v.name for v in ode.outputs]
    for t, x, u in _random_points(ode, 3, seed=2):
        u = dict(zip(inputs, u))
        exact = me_jacobian(fmu, t, x, u, unknowns=unknowns, knowns=states + inputs)
        fd = me_jacobian(fmu, t, x, u, unknowns=unknowns, knowns=states + inputs, fd_step=1e-6)
        # central differences, h = 1e-6 on O(1) smooth functions: truncation ~1e-12, rounding ~1e-10
        err = np.abs(exact - fd) / np.maximum(1.0, np.abs(fd))
        assert err.max() <= 1e-5, f"[A B; C D] mismatch {err.max():.2e} at t={t}"


def test_directional_derivative_uses_current_time(built):
    # r' = cos(t) r: d r'/d r = cos(t). CasADi's wrapper passed t = 0 (giving 1) before the patch.
    ode, fmu = built["time_dependent"]
    t = 2.0
    jac = me_jacobian(fmu, t, [0.5, 2.0], {"u": 0.25}, unknowns=["der(r)"], knowns=["r"])
    assert jac[0, 0] == pytest.approx(np.cos(t), rel=1e-14)


def test_directional_derivative_takes_a_seed_on_the_time(built):
    # q' = sin(t) + u, r' = cos(t) r: d q'/dt = cos(t), d r'/dt = -sin(t) r. CasADi's wrapper
    # dropped the time's seed (both read 0) before the patch.
    ode, fmu = built["time_dependent"]
    t, r = 2.0, 2.0
    jac = me_jacobian(fmu, t, [0.5, r], {"u": 0.25}, unknowns=["der(q)", "der(r)"], knowns=["time"])
    np.testing.assert_allclose(jac[:, 0], [np.cos(t), -np.sin(t) * r], rtol=1e-14)
    both = me_jacobian(fmu, t, [0.5, r], {"u": 0.25}, unknowns=["der(r)"], knowns=["r"])
    assert both[0, 0] == pytest.approx(np.cos(t), rel=1e-14)   # the time's seed is cleared after use


def test_time_dependent_rhs_is_not_stale_after_set_time(built):
    # q' = sin(t) + u at two times, nothing else changed between: CasADi's fmi3SetTime did not
    # invalidate its cache, so the second value used to equal the first.
    _, fmu = built["time_dependent"]
    with me_instance(fmu) as model:
        values = []
        for t in (0.3, 1.1):
            model.setTime(t)
            xdot = (fmi3Float64 * 2)()
            model.getContinuousStateDerivatives(xdot, 2)
            values.append(xdot[0])
    assert values == pytest.approx([np.sin(0.3) + 0.25, np.sin(1.1) + 0.25], rel=1e-14)


def test_enter_initialization_mode_sets_time_of_the_next_evaluation(built):
    # Evaluated once before initialisation, then EnterInitializationMode(startTime=1): the cached
    # value at the old time used to survive.
    _, fmu = built["time_dependent"]
    model = FMU3Model(guid=fmu.md.guid, unzipDirectory=str(fmu.unzipdir),
                      modelIdentifier=fmu.md.modelExchange.modelIdentifier, instanceName="init")
    model.instantiate()
    try:
        before = model.getFloat64([fmu.vr["der(q)"]])[0]
        model.enterInitializationMode(startTime=1.0)
        after = model.getFloat64([fmu.vr["der(q)"]])[0]
        model.exitInitializationMode()
    finally:
        model.freeInstance()
    assert (before, after) == pytest.approx([np.sin(0.0) + 0.25, np.sin(1.0) + 0.25], rel=1e-14)


def test_completed_integrator_step_writes_its_flags(built):
    _, fmu = built["unicycle"]
    with me_instance(fmu) as model:
        enter_event_mode, terminate = fmi3Boolean(True), fmi3Boolean(True)  # garbage the FMU must overwrite
        status = model.dll.fmi3CompletedIntegratorStep(ctypes.c_void_p(model.component), fmi3Boolean(True),
                                                      ctypes.byref(enter_event_mode), ctypes.byref(terminate))
        assert status == fmi3OK
        assert (enter_event_mode.value, terminate.value) == (False, False)
        # and a model without event indicators answers fmi3GetEventIndicators(n = 0) with OK
        assert model.dll.fmi3GetEventIndicators(ctypes.c_void_p(model.component), None, ctypes.c_size_t(0)) == fmi3OK


def test_parameter_start_values_change_the_derivatives(built):
    ode, fmu = built["oscillator"]
    x, force = np.array([0.7, -0.4]), 1.5
    params = {"k": 9.0, "c": 1.2, "m": 0.5}
    (xdot, y), = me_eval(fmu, [(0.0, x, {"F": force})], params=params, outputs=["energy"])
    # the ODE by hand: vel' = (F - k pos - c vel) / m, energy = m vel^2/2 + k pos^2/2
    assert xdot == pytest.approx([-0.4, (force - 9.0 * 0.7 - 1.2 * -0.4) / 0.5], rel=1e-14)
    assert y[0] == pytest.approx(0.5 * 0.5 * 0.16 + 0.5 * 9.0 * 0.49, rel=1e-14)
    (xdot_default, _), = me_eval(fmu, [(0.0, x, {"F": force})])
    assert xdot_default[1] == pytest.approx((force - 4.0 * 0.7 - 0.3 * -0.4) / 2.0, rel=1e-14)


def test_failing_compile_raises_and_leaves_nothing(tmp_path):
    ode = SYNTHETIC_MODELS["unicycle"]()
    out = tmp_path / "broken_ME3.fmu"
    with pytest.raises(FMUBuildError) as info:
        write_me_fmu(ode, out, optimise="-O2 --no-such-gcc-option")
    message = str(info.value)
    assert "\n" not in message and message.startswith(ode.name) and "gcc" in message
    assert list(tmp_path.iterdir()) == []


def test_existing_fmu_is_replaced_atomically(tmp_path):
    ode = SYNTHETIC_MODELS["unicycle"]()
    out = tmp_path / "uni_ME3.fmu"
    out.write_bytes(b"old")
    with pytest.raises(FMUBuildError):
        write_me_fmu(ode, out, optimise="--no-such-gcc-option")
    assert out.read_bytes() == b"old"  # a failed build keeps the previous FMU
    write_me_fmu(ode, out)
    assert validate_fmu(str(out)) == [] and sorted(p.name for p in tmp_path.iterdir()) == ["uni_ME3.fmu"]


def test_inconsistent_odes_are_rejected(tmp_path):
    import casadi as ca

    t, x, u, p = ca.SX.sym("t"), ca.SX.sym("x", 1), ca.SX.sym("u", 0), ca.SX.sym("p", 0)
    rhs = ca.Function("rhs", [t, x, u, p], [-x, 2 * x])  # "output x" that is not the state x
    ode = ExplicitODE(name="Test.Bad", description="", states=[Variable("x", start=1.0)], inputs=[],
                      outputs=[Variable("x")], parameters=[], rhs=rhs)
    with pytest.raises(FMUBuildError, match="Test.Bad: output 'x' has a state's name but is not that state"):
        write_me_fmu(ode, tmp_path / "bad.fmu")
    ode.outputs = []
    ode.states = [Variable("x"), Variable("x2")]
    with pytest.raises(FMUBuildError, match=r"Test.Bad: rhs input 'i1' has shape \(1, 1\), expected \(2, 1\)"):
        write_me_fmu(ode, tmp_path / "bad.fmu")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("unit, base", [
    ("m/s2", {"m": "1", "s": "-2"}),
    ("N.m/rad", {"kg": "1", "m": "2", "s": "-2", "rad": "-1"}),
    ("kg.m2", {"kg": "1", "m": "2"}),
    ("1/s", {"s": "-1"}),
    ("mm", {"m": "1", "factor": "0.001"}),
    ("V.s/rad", {"kg": "1", "m": "2", "s": "-2", "A": "-1", "rad": "-1"}),
])
def test_unit_definitions_give_si_base_units(unit, base):
    element = unit_definition(unit)
    assert element.get("name") == unit and element.find("BaseUnit").attrib == base


def test_unknown_unit_is_defined_without_base_unit():
    element = unit_definition("furlong/fortnight")
    assert element.get("name") == "furlong/fortnight" and element.find("BaseUnit") is None
