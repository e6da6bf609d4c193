"""The front end's reading of the constructs the Modelica Standard Library's manner uses:
``import SI = Lib.Units``, ``RealInput``/``RealOutput`` (short class definitions with a prefix,
Modelica 3.6 §4.5.1, whose prefix pymoca's parser drops), a record of parameters extended by two
classes, Boolean parameters.

The reference is the same model written without them (``input Real``, parameters in full, no alias),
which the front end took before: the two must give the same interface and the same right-hand side,
value for value.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from orchestrate.compiler.frontend import ModelicaBuildError, load_explicit_ode

_WITH = '''
package L "connectors, an import alias, a record and a Boolean parameter"
  package Units
    type Length = Real(final quantity="Length", final unit="m") "Length";
  end Units;
  connector RealInput = input Real "'input Real' as connector";
  connector RealOutput = output Real "'output Real' as connector";
  record Gains "gains"
    parameter Real k(unit="1/s") = 0.3 "gain k";
    parameter Real c = 2 "offset c";
  end Gains;
  block B "a block with connectors"
    import SI = L.Units;
    extends Gains;
    parameter Boolean on = true "the offset on";
    RealInput u(unit="m") "input u";
    RealOutput y(unit="m/s") "output y";
    SI.Length z(start=1) "state z";
  equation
    der(z) = -k*z + u;
    y = if on then k*u + z + c else k*u + z;
  end B;
  model M "the block in a model with no inputs"
    import SI = L.Units;
    extends Gains(k=0.5);
    B b(k=k, c=c) "block";
    output SI.Length q "q";
  equation
    b.u = sin(time);
    q = b.y;
  end M;
end L;
'''

_WITHOUT = '''
package L "the same, written with input/output Real and the parameters in full"
  block B "a block with connectors"
    parameter Real k(unit="1/s") = 0.3 "gain k";
    parameter Real c = 2 "offset c";
    input Real u(unit="m") "input u";
    output Real y(unit="m/s") "output y";
    Real z(quantity="Length", unit="m", start=1) "state z";
  equation
    der(z) = -k*z + u;
    y = k*u + z + c;
  end B;
  model M "the block in a model with no inputs"
    parameter Real k(unit="1/s") = 0.5 "gain k";
    parameter Real c = 2 "offset c";
    B b(k=k, c=c) "block";
    output Real q(quantity="Length", unit="m") "q";
  equation
    b.u = sin(time);
    q = b.y;
  end M;
end L;
'''


def _load(tmp_path: Path, source: str, model: str, tag: str):
    root = tmp_path / tag
    root.mkdir(exist_ok=True)
    (root / "L.mo").write_text(source)
    return load_explicit_ode(root, model)


def _interface(ode) -> list[tuple]:
    return [(group, v.name, v.unit, v.description, v.start) for group in ("states", "inputs", "outputs", "parameters")
            for v in getattr(ode, group)]


@pytest.mark.parametrize("model", ["L.B", "L.M"])
def test_connectors_alias_record_and_boolean_give_the_plain_model(tmp_path, model):
    """The model with the constructs and the one without: the same interface and the same right-hand
    side at 50 random points (to rounding: the expressions are the same, 1e-14 allows for a different
    order of the sum)."""
    new, old = _load(tmp_path, _WITH, model, "with"), _load(tmp_path, _WITHOUT, model, "without")
    assert _interface(new) == _interface(old)
    rng = np.random.default_rng(24)
    for _ in range(50):
        t, x, u = rng.uniform(0, 10), rng.normal(size=len(old.states)), rng.normal(size=len(old.inputs))
        p = rng.uniform(0.1, 2.0, size=len(old.parameters))
        for a, b in zip(new.rhs(t, x, u, p), old.rhs(t, x, u, p)):
            np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-14, atol=1e-14)


@pytest.mark.parametrize("short, component, message", [
    ("connector P = parameter Real;", "P u = 1;", r"the prefix 'parameter' of a short class definition"),
    ("connector P = input Real(unit=\"m\");", "P u;", r"a modification on the prefixed short class"),
    ("connector P = input Real;", "output P u;", r"'u' is declared output but its class L\.P is input"),
    ("connector Q = input Real; connector P = input Q;", "P u;", r"a prefixed short class of a class"),
])
def test_prefixed_short_classes_the_front_end_cannot_take_are_refused(tmp_path, short, component, message):
    src = f"package L\n  {short}\n  model M\n    {component}\n    output Real y;\n  equation\n    y = 2;\n  end M;\nend L;\n"
    with pytest.raises(ModelicaBuildError, match=message):
        _load(tmp_path, src, "L.M", "bad")
