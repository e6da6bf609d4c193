"""Shared numpydoc fragments: one definition of a parameter that several functions document.

Where functions take the same parameters with the same meaning (the four radius functions of (17)
take ``t`` and ``gains``; the Model Exchange adapter's methods take ``t, x, u, out``), the entries
are written once, in a mapping of the module, and :func:`fill_doc` puts them into each docstring
when the module is imported -- the manner of SciPy's ``doccer`` and MNE's ``fill_doc``, so that
``help()``, Sphinx and numpydoc's parser see the whole text. A placeholder is a line of its own::

    Parameters
    ----------
    %(t)s

and is replaced by the fragment, indented as the placeholder is. An unknown name, a placeholder
left in the text, or an object without a docstring is refused when the module is imported, so a
misspelt fragment cannot ship as a hole in the documentation. Under ``python -OO`` a written
docstring is stripped: there is nothing to fill and the decorator leaves that object as it is, as
SciPy's does; a text assigned at run time (a function a helper makes) survives -OO and is filled.
"""

from __future__ import annotations

import re
import sys
import textwrap
from collections.abc import Callable, Mapping
from typing import TypeVar

from orchestrate.errors import WmrCosimError

__all__ = ["fill_doc", "DocstringError"]

T = TypeVar("T")

_LINE = re.compile(r"(?P<indent>[ \t]*)%\((?P<name>\w+)\)s[ \t]*")


class DocstringError(WmrCosimError):
    """A docstring template names a fragment that is not given, or keeps a placeholder."""


def fill_text(doc: str, fragments: Mapping[str, str]) -> str:
    """Replace each placeholder line ``%(name)s`` of ``doc`` by its fragment.

    Parameters
    ----------
    doc : str
        The docstring template.
    fragments : Mapping[str, str]
        Name -> numpydoc text (dedented here, then indented as the placeholder is).

    Returns
    -------
    str
        The filled docstring.

    Raises
    ------
    DocstringError
        A placeholder names no fragment, or ``%(`` is left anywhere else in the text.
    """
    out: list[str] = []
    for line in doc.split("\n"):
        match = _LINE.fullmatch(line)
        if match is None:
            if "%(" in line:
                raise DocstringError(f"docstring placeholder not on a line of its own: {line.strip()!r}")
            out.append(line)
            continue
        name, indent = match["name"], match["indent"]
        if name not in fragments:
            raise DocstringError(f"docstring placeholder %({name})s names no fragment")
        body = textwrap.dedent(fragments[name]).strip("\n")
        if not body.strip():
            raise DocstringError(f"docstring fragment {name!r} is empty")
        out.extend(indent + part if part.strip() else "" for part in body.split("\n"))
    return "\n".join(out)


def fill_doc(fragments: Mapping[str, str]) -> Callable[[T], T]:
    """Decorator: fill the placeholders of a function's or class's docstring from ``fragments``.

    Parameters
    ----------
    fragments : Mapping[str, str]
        Name -> numpydoc text of one or more entries (e.g. ``"t : array_like\\n    Time [s]."``).

    Returns
    -------
    Callable
        The decorator; it returns the object it is given, its ``__doc__`` filled.

    Raises
    ------
    DocstringError
        (when the decorator is applied) the object has no docstring, or :func:`fill_text` refuses it.
    """

    def decorate(obj: T) -> T:
        doc = getattr(obj, "__doc__", None)
        if doc is None and sys.flags.optimize >= 2:  # -OO stripped the written docstring: nothing to fill
            return obj                                # (a text assigned at run time survives and is filled)
        if not doc:
            raise DocstringError(f"{getattr(obj, '__qualname__', obj)!r} has no docstring to fill")
        obj.__doc__ = fill_text(doc, fragments)
        return obj

    return decorate
