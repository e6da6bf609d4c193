"""The public API documents exactly the parameters it takes (numpydoc sections), in python-control's manner.

python-control's ``docstrings_test.py`` walks the package, reads each function's signature with
``inspect`` and its docstring with numpydoc's parser, and fails on an argument the docstring does
not describe. The same here, with this scope (explicit, so that a name added by another change is
checked the moment it is exported):

* the names in ``orchestrate.__all__`` and in the ``__all__`` of every sub-package that has one
  (``SCOPED_PACKAGES``; a test fails when a package gains or loses an ``__all__``, so the list stays
  the truth);
* for each such function: a ``Parameters`` section naming every parameter of its signature and
  nothing else (``*args``/``**kwargs`` under those names), and a ``Returns`` (or ``Yields``) section
  unless it is annotated ``-> None``;
* for each such class: its constructor's parameters, documented in the class docstring (or
  ``__init__``'s) -- ``Parameters``, or ``Attributes`` for a dataclass, whose fields are its
  parameters; exceptions and classes that keep ``object``'s constructor take none; and each public
  method the class defines or inherits from a project class (a mixin's too; not one found first
  outside the project, ``object``'s or numpy's), by the function rule.

Constants (``SOLVERS``, ...) have no parameters and are left out. The parser is numpydoc's
(``numpydoc.docscrape``), a maintained implementation of the format, not a regex of ours.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import pkgutil
import warnings

import pytest
from numpydoc.docscrape import NumpyDocString

import orchestrate

#: The packages whose ``__all__`` is the public API checked here.
SCOPED_PACKAGES = ("orchestrate", "orchestrate.cli", "orchestrate.compiler.frontend", "orchestrate.controllers", "orchestrate.cosim.integrators",
                   "orchestrate.studies.toolchains", "orchestrate.testing")


def packages_with_all() -> list[str]:
    found = ["orchestrate"]
    for info in pkgutil.walk_packages(orchestrate.__path__, "orchestrate."):
        if info.ispkg and hasattr(importlib.import_module(info.name), "__all__"):
            found.append(info.name)
    return found


def public_objects() -> dict[str, object]:
    """``"package.name"`` -> object, each object once (first package that exports it)."""
    out: dict[str, object] = {}
    seen: set[int] = set()
    for pkg in SCOPED_PACKAGES:
        module = importlib.import_module(pkg)
        for name in module.__all__:
            obj = getattr(module, name)
            if (inspect.isclass(obj) or inspect.isfunction(obj)) and id(obj) not in seen:
                seen.add(id(obj))
                out[f"{pkg}.{name}"] = obj
    return out


def _sections(doc: str | None) -> NumpyDocString:
    with warnings.catch_warnings():
        warnings.simplefilter("error")      # numpydoc warns on a section it cannot read: that is a failure here
        return NumpyDocString(doc or "")


def _documented(ds: NumpyDocString, *sections: str) -> list[str]:
    names: list[str] = []
    for section in sections:
        for param in ds[section]:
            names += [n.strip() for n in param.name.split(",") if n.strip()]
    return names


def _signature_names(func, drop_first: bool) -> list[str]:
    params = list(inspect.signature(func).parameters.values())
    if drop_first and params:
        params = params[1:]
    out = []
    for p in params:
        out.append({p.VAR_POSITIONAL: f"*{p.name}", p.VAR_KEYWORD: f"**{p.name}"}.get(p.kind, p.name))
    return out


def function_problems(func, *, method: bool = False) -> list[str]:
    """What the docstring of ``func`` lacks or has too much of (empty: it documents exactly its parameters)."""
    try:
        ds = _sections(inspect.getdoc(func))
    except Warning as w:
        return [f"numpydoc cannot read the docstring: {w}"]
    want = _signature_names(func, drop_first=method)
    have = _documented(ds, "Parameters", "Other Parameters")
    problems = []
    if [n.lstrip("*") for n in want] and not have:
        problems.append(f"no Parameters section (parameters {want})")
    else:
        missing = [n for n in want if n not in have and n.lstrip("*") not in have]
        extra = [n for n in have if n not in want and f"*{n}" not in want and f"**{n}" not in want]
        if missing:
            problems.append(f"undocumented parameters {missing}")
        if extra:
            problems.append(f"documented but not parameters {extra}")
        if len(have) != len(set(have)):
            problems.append(f"a parameter documented twice {have}")
    ret = inspect.signature(func).return_annotation
    if ret not in (None, "None") and not (ds["Returns"] or ds["Yields"]):
        problems.append("no Returns section")
    return problems


def _own_init(cls):
    """The constructor ``cls`` runs when the project wrote it (or a dataclass generated it), else None
    (``object``'s, an exception's, ``typing.Protocol``'s placeholder)."""
    for klass in cls.__mro__:
        if "__init__" in vars(klass):
            init = vars(klass)["__init__"]
            return init if getattr(init, "__module__", "").startswith("orchestrate") else None
    return None


def project_members(cls) -> dict[str, object]:
    """The members of ``cls`` the project wrote: its own and those it inherits from project classes
    (the nearest definition of each name, as attribute lookup finds it; not ``object``'s, numpy's, ...)."""
    members: dict[str, object] = {}
    for klass in cls.__mro__:
        if klass.__module__.startswith("orchestrate"):
            for name, member in vars(klass).items():
                members.setdefault(name, member)
        else:
            for name in vars(klass):
                members.setdefault(name, None)  # a name found first outside the project is not the project's
    return {n: m for n, m in members.items() if m is not None}


def class_problems(cls) -> list[str]:
    problems = []
    init = _own_init(cls)
    if init is not None and not issubclass(cls, BaseException):
        want = _signature_names(init, drop_first=True)
        try:
            ds = _sections(inspect.getdoc(cls))
            init_ds = _sections(init.__doc__) if "__init__" in vars(cls) and init.__doc__ else NumpyDocString("")
        except Warning as w:
            return [f"numpydoc cannot read the docstring: {w}"]
        sections = ("Parameters", "Other Parameters") + (("Attributes",) if dataclasses.is_dataclass(cls) else ())
        have = _documented(ds, *sections) or _documented(init_ds, "Parameters", "Other Parameters")
        missing = [n for n in want if n not in have and n.lstrip("*") not in have]
        extra = [n for n in have if n not in want and f"*{n}" not in want and f"**{n}" not in want]
        if dataclasses.is_dataclass(cls):
            extra = []      # a dataclass may document derived attributes beside its fields
        if missing:
            problems.append(f"constructor parameters undocumented {missing}")
        if extra:
            problems.append(f"documented but not constructor parameters {extra}")
    for name, member in project_members(cls).items():
        if name.startswith("_"):
            continue
        func = member.__func__ if isinstance(member, (staticmethod, classmethod)) else member
        if isinstance(member, property) or not inspect.isfunction(func):
            continue
        for p in function_problems(func, method=not isinstance(member, staticmethod)):
            problems.append(f"{name}: {p}")
    return problems


def test_the_scope_is_every_package_with_an_all():
    assert sorted(packages_with_all()) == sorted(SCOPED_PACKAGES), (
        "a package gained or lost __all__: update SCOPED_PACKAGES (its names are then checked)")


def test_the_scope_is_not_empty():
    objs = public_objects()
    assert len(objs) >= 40
    assert "orchestrate.simulate" in objs and "orchestrate.testing.assert_in_tube" in objs


#: Names whose docstrings are not complete yet, and why: each is an expected failure that must fail
#: (strict), so this list shrinks as they are fixed and cannot hide a name that passes.
PENDING: dict[str, str] = {
}


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.xfail(reason=PENDING[n], strict=True))
                                  if n in PENDING else n for n in sorted(public_objects())])
def test_each_public_name_documents_exactly_its_parameters(name):
    obj = public_objects()[name]
    problems = class_problems(obj) if inspect.isclass(obj) else function_problems(obj)
    assert not problems, f"{name}: " + "; ".join(problems)


def test_the_check_finds_what_is_wrong():
    """The check itself, on functions written to fail it (and one that passes)."""
    def good(a: int, *rest: int, b: float = 1.0, **kw: str) -> int:
        """Sum.

        Parameters
        ----------
        a, b : numbers.
        *rest : more.
        **kw : ignored.

        Returns
        -------
        int
        """
        return a

    def missing(a: int, b: int) -> int:
        """Sum.

        Parameters
        ----------
        a : a number.

        Returns
        -------
        int
        """
        return a

    def extra(a: int) -> None:
        """Nothing.

        Parameters
        ----------
        a : a number.
        c : not a parameter.
        """

    def no_returns(a: int) -> int:
        """Sum.

        Parameters
        ----------
        a : a number.
        """
        return a

    def no_section(a: int) -> None:
        """Takes ``a`` but says so only in prose."""

    assert function_problems(good) == []
    assert function_problems(missing) == ["undocumented parameters ['b']"]
    assert function_problems(extra) == ["documented but not parameters ['c']"]
    assert function_problems(no_returns) == ["no Returns section"]
    assert function_problems(no_section) == ["no Parameters section (parameters ['a'])"]
