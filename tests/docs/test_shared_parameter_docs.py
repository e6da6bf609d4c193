"""Docstrings outside ``test_docstrings``' scope that share their parameters' text document exactly their parameters.

``test_docstrings`` checks the public API's own functions and the methods a class itself defines.
The methods :class:`~orchestrate.plant.adapter.Plant` inherits from its project bases
(``ModelExchange``, ``VariableAccess``: their ``t, x, u, out`` and ``name`` are ``fill_doc``
fragments) and the core modules' functions (``textfile``'s writers share ``fill_doc`` fragments;
``checks`` documents some entries ``As for`` another function) are held to the same rule here, with the
same checker (``function_problems``, numpydoc's parser), for every one written with a numpydoc
``Parameters`` section: a fragment dropped from a template, or a name dropped from an ``As for``
entry, is a parameter left undocumented.
"""

from __future__ import annotations

import inspect

import pytest
from test_docstrings import function_problems

from orchestrate import checks, textfile
from orchestrate.plant.adapter import Plant


def _numpydoc(func) -> bool:
    return "\nParameters\n----------\n" in (inspect.getdoc(func) or "")


def _cases() -> dict[str, tuple[object, bool]]:
    """``name -> (function, is a method)``."""
    out: dict[str, tuple[object, bool]] = {}
    for klass in Plant.__mro__[1:]:
        if klass.__module__.startswith("orchestrate."):
            for name, member in vars(klass).items():
                if not name.startswith("_") and inspect.isfunction(member) and _numpydoc(member):
                    out[f"{klass.__name__}.{name}"] = (member, True)
    for module in (checks, textfile):
        for name in module.__all__:
            func = getattr(module, name)
            if inspect.isfunction(func) and _numpydoc(func):
                out[f"{module.__name__}.{name}"] = (func, False)
    return out


CASES = _cases()


def test_the_scope_holds_what_shares_text():
    """The fragments' and cross-references' users are all here (a rename must not empty the scope)."""
    for name in ("ModelExchange.derivatives", "ModelExchange.outputs_at", "ModelExchange.handle_event",
                 "VariableAccess.find", "VariableAccess.start_value", "orchestrate.checks.check_int",
                 "orchestrate.checks.check_names", "orchestrate.textfile.atomic_write_file"):
        assert name in CASES


@pytest.mark.parametrize("name", sorted(CASES))
def test_documents_exactly_its_parameters(name):
    func, method = CASES[name]
    assert function_problems(func, method=method) == []
