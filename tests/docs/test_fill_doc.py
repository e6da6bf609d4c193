"""``orchestrate.docstrings.fill_doc``: shared numpydoc fragments put into docstrings at import.

The reference is numpydoc's own parser (``numpydoc.docscrape``, not ours): a filled docstring must
parse to the same Parameters as the same text written out by hand, and every docstring of the
package must be left with no placeholder (a misspelt or unfilled one would ship as a hole).
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re

import pytest
from numpydoc.docscrape import NumpyDocString

import orchestrate
from orchestrate.docstrings import DocstringError, fill_doc, fill_text
from orchestrate.errors import WmrCosimError

PLACEHOLDER = re.compile(r"%\(\w+\)s")

FRAGMENTS = {"t": """
    t : array_like
        Time [s] (any shape).
""", "gains": "gains : DixonGains\n    ``alpha0`` is used.\n"}


def test_a_filled_docstring_parses_as_the_text_written_out():
    @fill_doc(FRAGMENTS)
    def f(t, gains):
        """Summary.

        Parameters
        ----------
        %(t)s
        %(gains)s

        Returns
        -------
        float
            A number.
        """

    def g(t, gains):
        """Summary.

        Parameters
        ----------
        t : array_like
            Time [s] (any shape).
        gains : DixonGains
            ``alpha0`` is used.

        Returns
        -------
        float
            A number.
        """

    assert inspect.getdoc(f) == inspect.getdoc(g)
    params = NumpyDocString(inspect.getdoc(f))["Parameters"]
    assert [(p.name, p.type, p.desc) for p in params] == [
        ("t", "array_like", ["Time [s] (any shape)."]), ("gains", "DixonGains", ["``alpha0`` is used."])]


@pytest.mark.parametrize("doc, cause", [
    ("x\n    %(nope)s\n", "names no fragment"),
    ("x %(t)s inline\n", "not on a line of its own"),
    ("x\n    %(empty)s\n", "is empty"),
])
def test_a_bad_template_is_refused(doc, cause):
    with pytest.raises(DocstringError, match=cause) as info:
        fill_text(doc, {**FRAGMENTS, "empty": "  \n"})
    assert isinstance(info.value, WmrCosimError)


def test_an_object_without_docstring_is_refused():
    def bare():
        pass

    with pytest.raises(DocstringError, match="no docstring"):
        fill_doc(FRAGMENTS)(bare)


def test_no_docstring_of_the_package_keeps_a_placeholder():
    """Every module imported; every function, class and method docstring checked (none may keep ``%(``)."""
    left: list[str] = []
    checked = 0
    for info in pkgutil.walk_packages(orchestrate.__path__, "orchestrate."):
        if info.name.endswith("__main__") or info.name == "orchestrate.docstrings":
            continue  # __main__ runs the CLI when imported; docstrings.py documents the syntax itself
        module = importlib.import_module(info.name)
        for name, obj in vars(module).items():
            if getattr(obj, "__module__", None) != info.name:
                continue
            members = [obj] + ([m for m in vars(obj).values() if callable(m) or isinstance(m, property)]
                               if inspect.isclass(obj) else [])
            for member in members:
                doc = getattr(member, "__doc__", None) or ""
                checked += 1
                if PLACEHOLDER.search(doc):
                    left.append(f"{info.name}.{name}")
    assert checked > 500, checked
    assert left == []



def test_the_package_imports_under_python_OO():
    """-OO strips docstrings; the decorator must leave those objects alone there, not refuse them, and
    still fill a text assigned at run time (which -OO keeps): no placeholder may survive in it."""
    import subprocess
    import sys

    # Not ``assert`` in the child: -OO strips assert statements too. The functions a helper makes
    # (radius._radius_function, laws._baseline_law) get their text by assignment, which -OO keeps;
    # a decorated ``def`` is what -OO empties.
    code = ("import orchestrate.controllers.dixon.radius; import orchestrate.plant.model_exchange as me; "
            "import orchestrate.controllers.laws; import orchestrate.textfile as tf; "
            "import orchestrate.controllers.dixon.radius as r; import orchestrate.controllers.laws as l; "
            "docs = (me.ModelExchange.derivatives.__doc__, tf.atomic_write_file.__doc__); "
            "kept = [f.__doc__ for f in (l.aicardi, l.canudas_sordalen, l.mcloskey_murray, l.teel, l.samson, "
            "r.delta_d, r.log_delta_d_sq, r.delta_d_rate_ratio, r.delta_d_rate_ratio_derivative)]; "
            "unfilled = [d for d in kept if not d or '%(' in d]; "
            "raise SystemExit('a docstring survived -OO' if docs != (None, None) else "
            "f'{len(unfilled)} assigned docstrings unfilled' if unfilled else 0)")
    done = subprocess.run([sys.executable, "-OO", "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
