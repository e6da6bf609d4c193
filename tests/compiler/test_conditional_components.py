"""A conditional component's condition must be a Boolean parameter expression (Modelica 3.5 §4.4.5).

``remove_disabled_components`` evaluates each condition; one that is a parameter expression of
another type (here an Integer) is refused in one line naming the condition, the component and its
line, and so is a disabled component that an equation still uses (tests/compiler/test_build_robust.py
covers the connected and non-parameter cases, and the enabled and disabled builds).
"""

from __future__ import annotations

import re

import pytest

from orchestrate.compiler.frontend import ModelicaBuildError, load_explicit_ode

SOURCE = """package Cn
  model Sub
    Real z(start = 1, fixed = true);
  equation
    der(z) = -z;
  end Sub;
  model M
    parameter Integer n = 1;
    Sub s if n;
    Real x(start = 1, fixed = true);
  equation
    der(x) = -x;
  end M;
end Cn;
"""


def test_a_condition_that_is_no_boolean_is_refused_in_one_line(tmp_path):
    (tmp_path / "Cn.mo").write_text(SOURCE)
    with pytest.raises(ModelicaBuildError) as info:
        load_explicit_ode(tmp_path, "Cn.M")
    message = str(info.value)
    assert "\n" not in message
    assert re.search(r"Cn\.mo: model Cn\.M: the condition 'n' of the conditional component 's' \(line 9\) "
                     r"is not a Boolean \(1\)", message), message
