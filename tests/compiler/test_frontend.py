"""The Modelica front end (orchestrate.compiler.frontend): plants vs independent numpy models,
component model vs flat model, workarounds for pymoca 0.12 / CasADi 3.8, and the errors."""

from __future__ import annotations

import re
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from orchestrate.compiler.frontend import ModelicaBuildError, load_explicit_ode
from default_odes import default_odes
from reference_plants import PLANTS

REPO = Path(__file__).resolve().parents[2]
MODELICA = REPO / "modelica"
OK = Path(__file__).resolve().parent / "data" / "modelica_ok"
BAD = Path(__file__).resolve().parent / "data" / "modelica_bad"


@pytest.fixture(scope="module")
def odes(tmp_path_factory):
    """The plants' ExplicitODEs, as ``load_explicit_ode(MODELICA, spec[0])`` gives them (loaded once per
    run with the other default models, tests/default_odes.py; each test checks ``ode.name``)."""
    loaded = default_odes(tmp_path_factory)
    return {short: loaded[short] for short in PLANTS}


def _random_params(defaults: dict[str, float], rng) -> dict[str, float]:
    """Each parameter scaled by a factor in [0.5, 1.5]; the COM offset d in [-0.1, 0.1] m."""
    p = {k: v * rng.uniform(0.5, 1.5) for k, v in defaults.items()}
    if "d" in p:
        p["d"] = rng.uniform(-0.1, 0.1)
    return p


def _eval(ode, x, u, params: dict[str, float]):
    xdot, y = ode.rhs(0.0, x, u, [params[v.name] for v in ode.parameters])
    return np.array(xdot).ravel(), np.array(y).ravel()


@pytest.mark.parametrize("short", list(PLANTS))
def test_variables_names_and_defaults_match_the_reference(odes, short):
    name, _, _, defaults, states, inputs, outputs = PLANTS[short]
    ode = odes[short]
    assert ode.name == name
    assert [v.name for v in ode.states] == states
    assert [v.name for v in ode.inputs] == inputs
    assert [v.name for v in ode.outputs] == outputs
    # the settable parameters are exactly the reference's, with the same default values
    assert {v.name: v.start for v in ode.parameters} == defaults
    assert not ode.time_dependent


@pytest.mark.parametrize("short", list(PLANTS))
def test_rhs_matches_the_independent_numpy_plant(odes, short):
    _, rhs, outputs, defaults, states, inputs, _ = PLANTS[short]
    ode = odes[short]
    rng = np.random.default_rng(1234)
    for k in range(40):
        x = rng.uniform(-2.0, 2.0, len(states))
        u = rng.uniform(-6.0, 6.0, len(inputs))
        params = defaults if k == 0 else _random_params(defaults, rng)
        xdot, y = _eval(ode, x, u, params)
        ref_xdot, ref_y = rhs(0.0, x, u, params), outputs(0.0, x, u, params)
        # Same physics, different formulation (reduced form vs Newton-Euler solved with
        # numpy.linalg.solve): only round-off differs, ~1e-15 relative; 1e-11 leaves margin
        # for the conditioning of the 5x5 solve with the 1/L_a = 1500 1/H scaling.
        np.testing.assert_allclose(xdot, ref_xdot, rtol=1e-11, atol=1e-11 * np.abs(ref_xdot).max())
        np.testing.assert_allclose(y, ref_y, rtol=1e-13, atol=1e-13)


def test_component_motor_driven_equals_flat_model(odes):
    comp, flat = odes["MotorDriven"], odes["MotorDrivenFlat"]
    for attr in ("states", "inputs", "outputs", "parameters"):
        assert getattr(comp, attr) == getattr(flat, attr), attr  # names, units, descriptions, starts
    rng = np.random.default_rng(7)
    defaults = {v.name: v.start for v in comp.parameters}
    for _ in range(40):
        x, u = rng.uniform(-2, 2, 7), rng.uniform(-12, 12, 2)
        p = _random_params(defaults, rng)
        a, b = _eval(comp, x, u, p), _eval(flat, x, u, p)
        # identical equations reached through different flattening: round-off only
        np.testing.assert_allclose(a[0], b[0], rtol=1e-12, atol=1e-12 * np.abs(b[0]).max())
        np.testing.assert_allclose(a[1], b[1], rtol=1e-14, atol=1e-14)


@pytest.mark.parametrize("short", list(PLANTS))
def test_every_variable_has_a_description_and_si_unit(odes, short):
    ode = odes[short]
    units = {"x": "m", "y": "m", "theta": "rad", "v": "m/s", "omega": "rad/s", "w_R": "rad/s",
             "w_L": "rad/s", "i_R": "A", "i_L": "A", "tau_R": "N.m", "tau_L": "N.m", "V_R": "V",
             "V_L": "V", "m": "kg", "I": "kg.m2", "d": "m", "r": "m", "L": "m", "f_v": "N.s/m",
             "f_omega": "N.m.s/rad", "R_a": "Ohm", "L_a": "H", "k": "N.m/A", "J_m": "kg.m2",
             "J_w": "kg.m2", "N": "", "eta": ""}
    for var in ode.states + ode.inputs + ode.outputs + ode.parameters:
        assert var.description.strip(), var
        assert var.unit == units[var.name], var
    for var in ode.parameters:  # every default names its source or is marked as an estimate
        assert "estimate" in var.description or "data sheet" in var.description, var


def test_source_files_are_the_dependencies(odes):
    kin = [Path(f).name for f in odes["Kinematic"].source_files]
    motor = [Path(f).name for f in odes["MotorDriven"].source_files]
    assert "Kinematic.mo" in kin and not {"DCMotor.mo", "Resistor.mo", "Flange.mo"} & set(kin)
    assert {"DCMotor.mo", "Resistor.mo", "Flange.mo", "Units.mo", "MotorDriven.mo"} <= set(motor)
    assert not {"Kinematic.mo", "TorqueSource.mo", "FrictionParameters.mo"} & set(motor)   # one class per file


def test_top_level_modifiers_and_dependent_parameters():
    # pymoca turns a(rate=R) into a.rate = a.R when Top is flattened directly; the front end
    # flattens Top as a component of a wrapper. 'half = R/2' also exercises '/' (MX.__div__).
    ode = load_explicit_ode(OK, "Modifiers.Top")
    assert [v.name for v in ode.parameters] == ["R"]          # 'half' depends on R: substituted
    assert [v.name for v in ode.states] == ["xa", "b.x"]      # a.x is named after its output
    assert ode.states[0].unit == "m" and ode.states[1].description == "Decaying state"
    for rate in (3.0, 5.0):
        xdot, y = ode.rhs(0.0, [2.0, 4.0], [], [rate])
        np.testing.assert_allclose(np.array(xdot).ravel(), [-rate * 2.0, -rate / 2 * 4.0], rtol=1e-15)
        assert float(y) == 2.0


def test_linear_algebraic_loop_is_solved_symbolically():
    ode = load_explicit_ode(OK, "LinearLoop")
    rng = np.random.default_rng(3)
    for _ in range(10):
        x, u, c = rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(0.5, 4)
        xdot, y = ode.rhs(0.0, [x], [u], [c])
        a, b = (c * u + x) / (1 + c), (u - x) / (1 + c)     # a + b = u, a - c b = x
        np.testing.assert_allclose(np.array(y).ravel(), [a, b], rtol=1e-13, atol=1e-14)
        np.testing.assert_allclose(float(xdot), -a, rtol=1e-13, atol=1e-14)


def _held(ode, t, x, u, p):
    """The modes and discrete values after the event iteration at (t, x, u, p), from the start values."""
    d = ode.events.iterate(t, x, u, p, [v.start for v in ode.events.discrete])
    assert d is not None
    return d


def test_if_expressions_on_states_time_and_algebraics():
    # if-expressions become CasADi if_else on modes (events: one indicator per relation, each
    # depending on a state, the time or an input); y's condition references the algebraic s only
    # inside the condition, so s must be solved before y. The modes after the event iteration give
    # the if-expressions' values away from the thresholds.
    ode = load_explicit_ode(OK, "Switching")
    assert ode.time_dependent and [v.name for v in ode.parameters] == ["t_switch"]
    assert ode.events.relations == ["s > 0", "time < t_switch", "x > 2"]
    for t, x, u, t_switch in [(0.5, 1.0, 2.0, 1.0), (1.5, 1.0, 0.0, 1.0), (0.5, 3.0, 4.0, 1.0),
                              (1.5, 1.0, 2.0, 2.0)]:
        xdot, y = ode.rhs(t, [x], [u], [t_switch], _held(ode, t, [x], [u], [t_switch]))
        expected_xdot = (1.0 if t < t_switch else -1.0) + (-x if x > 2 else 0.0)
        assert float(xdot) == expected_xdot
        assert float(y) == (x if u - x > 0 else -x)


def test_parameter_kinds():
    # settable: top-level Real parameters with a literal binding or only a start value;
    # substituted: constant, final and Integer parameters; a start value given by a
    # parameter expression is evaluated at the defaults (2*x0 = 1).
    ode = load_explicit_ode(OK, "ParameterKinds")
    assert [(v.name, v.start) for v in ode.parameters] == [("a", 3.0), ("s", 7.0), ("x0", 0.5)]
    assert ode.states[0].start == 1.0
    for a, s in [(3.0, 7.0), (1.0, 0.0)]:
        xdot, _ = ode.rhs(0.0, [1.0], [], [a, s, 0.5])
        assert float(xdot) == -(a + 5 + 2 + 4 + s)


def test_elementary_functions():
    # asin/acos/atan/atan2 are renamed to CasADi's arcsin/arccos/arctan/__arctan2__
    ode = load_explicit_ode(OK, "Elementary")
    ref = {"sin": np.sin, "cos": np.cos, "tan": np.tan, "asin": np.arcsin, "acos": np.arccos,
           "atan": np.arctan, "sinh": np.sinh, "cosh": np.cosh, "tanh": np.tanh, "exp": np.exp,
           "log": np.log, "log10": np.log10, "sqrt": np.sqrt, "abs": np.abs, "sign": np.sign,
           "floor": np.floor, "ceil": np.ceil, "atan2": np.arctan2, "min": np.minimum,
           "max": np.maximum}
    assert [v.name for v in ode.outputs] == [f"y_{f}" for f in ref]
    # sign, min and max trigger events (modes), abs does not (Modelica 3.5 section 3.7.1)
    assert ode.events.relations == ["sign(u)", "sign(u)", "min(u, c)", "max(u, c)"]
    for u, c in [(0.5, 0.3), (-0.7, 0.2), (0.2, -1.5)]:
        _, y = ode.rhs(0.0, [], [u], [c], _held(ode, 0.0, [], [u], [c]))
        with np.errstate(invalid="ignore"):   # log/sqrt of u < 0: NaN on both sides
            expected = [fn(u, c) if f in ("atan2", "min", "max") else fn(u) for f, fn in ref.items()]
        np.testing.assert_allclose(np.array(y).ravel(), expected, rtol=1e-15, atol=1e-15)


def test_division_workaround_is_scoped():
    from pymoca.backends.casadi import generator

    load_explicit_ode(OK, "Modifiers.Top")
    assert generator.OP_MAP["/"] == "__div__"       # pymoca's table restored
    assert not hasattr(ca.MX, "__div__")             # CasADi not patched


BAD_CASES = {
    "Unparsable": r"Unparsable\.mo:3:1: syntax error \(loading model Unparsable\): missing ';' at 'equation'",
    "HighIndex": r"HighIndex\.mo: model HighIndex: structurally singular DAE: 'w1 = w2' involves no "
                 r"unknown.*index > 1",
    "NonlinearLoop": r"NonlinearLoop\.mo: model NonlinearLoop: nonlinear algebraic equation in z: "
                     r"'z \+ z\^3 = x'",
    "NonlinearSystem": r"NonlinearSystem\.mo: model NonlinearSystem: nonlinear algebraic loop in "
                       r"(b, a|a, b): 'a \+ b = x'; 'a\*b = 1'",
    "FunctionCall.M": r"FunctionCall\.mo: model FunctionCall\.M: unsupported construct: call of "
                      r"function 'FunctionCall\.twice'",
    "WhenEquation": r"WhenEquation\.mo: model WhenEquation: unsupported construct: reinit\(\) in "
                    r"'when x < 0\.5' \(the FMUs do not change continuous states at events\)",
    "WhenBody": r"WhenBody\.mo: model WhenBody: unsupported construct: 'a \+ b' in 'when x < 0\.5' \(only "
                r"'v = expression' equations",
    "Sample": r"Sample\.mo: model Sample: unsupported construct: 'sample\(0, x\)' whose start or interval "
              r"depends on the time, the states or the inputs",
    "PreOfContinuous": r"PreOfContinuous\.mo: model PreOfContinuous: unsupported construct: pre\(x\) of a "
                       r"continuous variable",
    "EventsInitial": r"EventsInitial\.mo: model EventsInitial: unsupported construct: initial equations "
                     r"\('der\(x\) = 0' \.\.\.\) in a model with events",
    "MinOfArray": r"MinOfArray\.mo: model MinOfArray: unsupported construct: min\(\) of 1 argument\(s\)",
    "ArrayLiteral": r"ArrayLiteral\.mo: model ArrayLiteral: unsupported construct: array variable 'a'",
    "Algorithm": r"Algorithm\.mo: model Algorithm: unsupported construct: algorithm section",
    "Underdetermined": r"Underdetermined\.mo: model Underdetermined: underdetermined: 1 equations "
                       r"for 2 unknowns; no equation determines z",
    "UnknownType": r"UnknownType\.mo: model UnknownType: pymoca cannot flatten the model: .*Foo\.Bar",
    "NoSuchModel": r"modelica_bad: model NoSuchModel: no package directory NoSuchModel/",
}


@pytest.mark.parametrize("model", list(BAD_CASES))
def test_bad_models_give_one_line_errors(model):
    with pytest.raises(ModelicaBuildError) as info:
        load_explicit_ode(BAD, model)
    message = str(info.value)
    assert "\n" not in message
    assert re.search(BAD_CASES[model], message), message
    assert isinstance(info.value, ValueError)


def test_a_syntax_error_elsewhere_in_the_package_is_reported(tmp_path):
    lib = tmp_path / "WMR"
    import shutil

    shutil.copytree(MODELICA / "WMR", lib)
    (lib / "Components" / "Resistor.mo").write_text((lib / "Components" / "Resistor.mo").read_text().replace(
        "end Resistor;", "end Resistor"))
    with pytest.raises(ModelicaBuildError, match=r"Resistor\.mo:\d+:\d+: syntax error "
                                                 r"\(loading model WMR\.Plants\.Kinematic\)"):
        load_explicit_ode(tmp_path, "WMR.Plants.Kinematic")
