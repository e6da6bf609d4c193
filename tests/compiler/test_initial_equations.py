"""``initial equation`` sections (orchestrate.compiler.frontend): the states they determine start
where the equations put them (checked against the closed form here and against rumoca, another
compiler, in tests/studies/test_compiler_compare.py), the parameters the initial state follows are
not settable, and what the front end cannot take is refused naming the file, the model and the
construct."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from orchestrate.compiler.frontend import ModelicaBuildError, load_explicit_ode

USER = Path(__file__).resolve().parents[1] / "studies" / "data"


def test_an_initial_equation_sets_the_state():
    ode = load_explicit_ode(USER, "UserLib.Released")
    assert [(v.name, v.start) for v in ode.states] == [("h", 2.0)]       # h = h0, not the default 0
    # h0 only sets the initial state, which the FMU does not re-solve: it is fixed, a stays settable
    assert [v.name for v in ode.parameters] == ["a"]
    xdot, _ = ode.rhs(0.0, [2.0], [0.1], [0.5])
    assert float(xdot) == pytest.approx(0.1 - 0.5 * 2.0, abs=1e-15)


def test_a_steady_state_initialization_solves_the_nonlinear_equilibrium():
    """der(s) = der(v) = 0: v = 0 and m g = c s + c3 s^3 (the real root, by numpy)."""
    ode = load_explicit_ode(USER, "UserLib.Settled")
    start = {v.name: v.start for v in ode.states}
    roots = np.roots([1.5, 0.0, 3.0, -2.0 * 9.81])
    s = float(roots[np.abs(roots.imag) < 1e-12].real[0])
    assert start["s"] == pytest.approx(s, rel=1e-13) and start["v"] == 0.0
    assert ode.parameters == []
    xdot, _ = ode.rhs(0.0, [start["s"], 0.0], [0.0], [])
    assert np.max(np.abs(np.array(xdot))) < 1e-12


def _model(tmp_path, body: str) -> Path:
    (tmp_path / "Bad").mkdir()
    path = tmp_path / "Bad" / "package.mo"
    path.write_text(f"package Bad\n  model M\n{body}\n  end M;\nend Bad;\n")
    return path


@pytest.mark.parametrize("body, construct", [
    ("    input Real u(start = 1);\n    output Real x;\n  initial equation\n    der(x) = 0;\n  equation\n"
     "    der(x) = u - 2*x;",
     "initial equation 'der(x) = 0' depends on the input 'u'"),
    ("    output Real x;\n  initial equation\n    x = 1;\n    x = 2;\n  equation\n    der(x) = -x;",
     "2 initial equation(s) ('x = 1' ...) for 1 state(s) they mention (x)"),
    ("    output Real x;\n  initial equation\n    x*x = -1;\n  equation\n    der(x) = -x;",
     "are singular for x"),
    ("    output Real x;\n  initial equation\n    0 = x^3 - 2*x + 2;\n  equation\n    der(x) = -x;",
     "do not converge (Newton, 50 steps)"),   # Newton from 0 cycles 0, 1, 0, ...
    ("    output Real x(start = 1, fixed = true);\n  initial equation\n    x = 2;\n  equation\n    der(x) = -x;",
     "state 'x' has a fixed start value (fixed = true) and appears in the initial equations"),
    ("    parameter Real p(fixed = false);\n    output Real x(start = 1);\n  initial equation\n    p = 2*x;\n"
     "  equation\n    der(x) = -p*x;",
     "unsupported construct: parameter 'p' with fixed=false (a parameter computed by the initial equations)"),
    ("    Modelica.Blocks.Sources.Sine s;\n    output Real x;\n  equation\n    der(x) = -x;",
     "unsupported construct: use of Modelica.Blocks.Sources.Sine (the Modelica Standard Library is not available"),
    ("    import Modelica.Units.SI;\n    output SI.Length x;\n  equation\n    der(x) = -x;",
     "unsupported construct: import of Modelica.Units.SI (the Modelica Standard Library"),
    ("    discrete Real s;\n    output Real x;\n  equation\n    der(x) = -x;",
     "underdetermined: 1 equations for 2 unknowns; no equation determines s"),   # a discrete variable without equation
    ("    output Real x;\n  initial equation\n    x = noEvent(1.0);\n  equation\n    der(x) = -x;",
     "noEvent() outside the model's equations (in an initial equation, a binding or a start value) in initial "
     "equation 'x = noEvent(1)'"),
])
def test_refused_constructs_name_file_model_and_construct(tmp_path, body, construct):
    path = _model(tmp_path, body)
    with pytest.raises(ModelicaBuildError) as info:
        load_explicit_ode(tmp_path, "Bad.M")
    msg = str(info.value)
    assert msg.startswith(f"{path}: model Bad.M: ") and construct in msg and "\n" not in msg


def test_a_state_the_initial_equations_do_not_name_enters_them_at_its_start_value(tmp_path):
    """``der(x) = 0`` with ``der(x) = y - x``: the residual is ``y - x``, and y (named in no initial
    equation) enters it at its start value 2, so x starts at 2 (closed form, Modelica 3.5 section 8.6:
    y keeps ``fixed = true`` semantics). Taking y as 0 there would start x at 0. Then y = 2 e^-t and
    x = (2 + 2 t) e^-t; the right-hand side at the start state is checked to 1e-15 (exact arithmetic
    on small integers)."""
    (tmp_path / "Init").mkdir()
    (tmp_path / "Init" / "package.mo").write_text(
        "package Init\n  model Lag\n    output Real x;\n    Real y(start = 2);\n  initial equation\n"
        "    der(x) = 0;\n  equation\n    der(x) = y - x;\n    der(y) = -y;\n  end Lag;\nend Init;\n")
    ode = load_explicit_ode(tmp_path, "Init.Lag")
    start = {v.name: v.start for v in ode.states}
    assert start == {"x": 2.0, "y": 2.0}
    xdot, _ = ode.rhs(0.0, [start[v.name] for v in ode.states], [], [])
    assert np.max(np.abs(np.asarray(xdot, dtype=float).ravel()
                         - [0.0 if v.name == "x" else -2.0 for v in ode.states])) < 1e-15
