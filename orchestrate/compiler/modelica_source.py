"""The Modelica files of a library, read with their checks before any parser sees them.

:func:`library_files` lists the ``.mo`` files of the top-level package (or class) of a model;
:func:`read_source` reads one of them. Refused in one line (:class:`ModelicaBuildError`, naming the
file and, where there is one, the line):

* a file that is not a regular file (a FIFO, a device such as ``/dev/zero``), larger than
  :data:`MAX_SOURCE_BYTES`, or not UTF-8 text (:func:`orchestrate.textfile.read_text_file`);
* a ``.mo`` file of a package folder that is a symbolic link to a file outside the folder (the
  build record names every source relative to the library, and the library is what was named);
* brackets ``( [ {`` nested deeper than :data:`MAX_NESTING` levels: pymoca's parser and
  flattening recurse about a dozen Python frames per level, so depth, not length, is what they
  cannot take; the check is one pass over the text (comments and strings skipped).

:func:`unescape_string` turns the escape sequences of a Modelica string literal (Modelica 3.5,
section 2.4.6: ``\\' \\" \\? \\\\ \\a \\b \\f \\n \\r \\t \\v``) into the characters they stand
for; pymoca keeps descriptions as written.
"""

from __future__ import annotations

import re
from pathlib import Path

from orchestrate.errors import WmrCosimError
from orchestrate.textfile import read_text_file

__all__ = ["ModelicaBuildError", "MAX_NESTING", "MAX_SOURCE_BYTES", "library_files", "read_source",
           "longest_statement", "unescape_string"]

#: Deepest nesting of brackets accepted in a Modelica file (levels).
MAX_NESTING = 1000
#: Largest Modelica file accepted (bytes): a few thousand equations are well below a megabyte.
MAX_SOURCE_BYTES = 32 << 20


class ModelicaBuildError(WmrCosimError, ValueError):
    """A Modelica model cannot be turned into an explicit ODE (one-line message)."""


def library_files(modelica_dir: Path, model_name: str) -> list[Path]:
    """The ``.mo`` files of the top-level package (or class) of ``model_name``.

    Parameters
    ----------
    modelica_dir : Path
        The folder holding the package folder ``<Top>/`` or the file ``<Top>.mo``.
    model_name : str
        A Modelica class name (``WMR.Plants.Kinematic``); its first component is the package.

    Returns
    -------
    list of Path
        Every ``.mo`` file under ``modelica_dir/<Top>/`` (package files first, then by depth and
        name), or the single file ``modelica_dir/<Top>.mo``.

    Raises
    ------
    ModelicaBuildError
        No such package, or a file of the package folder links outside it.
    """
    modelica_dir = Path(modelica_dir)
    top = model_name.split(".")[0]
    directory, single = modelica_dir / top, modelica_dir / f"{top}.mo"
    if directory.is_dir():
        files = sorted(directory.rglob("*.mo"),
                       key=lambda p: (len(p.parts), p.name != "package.mo", p.name))
        root = directory.resolve()
        for path in files:
            target = path.resolve()
            if not target.is_relative_to(root):
                raise ModelicaBuildError(f"{path}: a symbolic link to {target}, outside the library {directory} "
                                         f"(copy the file into the library)")
    elif single.is_file():
        files = [single]
    else:
        raise ModelicaBuildError(
            f"{modelica_dir}: model {model_name}: no package directory {top}/ or file {top}.mo")
    return files


_TOKEN = re.compile(r'//[^\n]*|/\*.*?\*/|"(?:\\.|[^"\\])*"|\'(?:\\.|[^\'\\])*\'|[(\[{]|[)\]}]|\n', re.DOTALL)


def read_source(path: Path) -> str:
    """The text of the Modelica file ``path``, its bracket nesting checked.

    Parameters
    ----------
    path : Path
        A ``.mo`` file.

    Returns
    -------
    str
        Its text.

    Raises
    ------
    ModelicaBuildError
        Not a regular UTF-8 file of at most :data:`MAX_SOURCE_BYTES`, or brackets nested deeper
        than :data:`MAX_NESTING` (the message names the line and column where they do).
    """
    text = read_text_file(path, "Modelica file", ModelicaBuildError, max_bytes=MAX_SOURCE_BYTES)
    depth, line, line_start = 0, 1, 0
    for match in _TOKEN.finditer(text):
        token = match.group()
        if token in "([{":
            depth += 1
            if depth > MAX_NESTING:
                raise ModelicaBuildError(f"{path}:{line}:{match.start() - line_start + 1}: brackets nested deeper "
                                         f"than {MAX_NESTING} levels (split the expression with intermediate "
                                         f"variables)")
        elif token in ")]}":
            depth = max(depth - 1, 0)
        elif token == "\n":
            line, line_start = line + 1, match.end()
        elif "\n" in token:   # a comment or a string over several lines
            line += token.count("\n")
            line_start = match.start() + token.rindex("\n") + 1
    return text


_STATEMENT = re.compile(r'//[^\n]*|/\*.*?\*/|"(?:\\.|[^"\\])*"|\'(?:\\.|[^\'\\])*\'|;', re.DOTALL)


def longest_statement(files: list[Path]) -> tuple[Path, int]:
    """Where the longest statement (text between two ``;``, comments and strings skipped) starts.

    Parameters
    ----------
    files : list of Path
        Modelica files (read again: this is for an error message).

    Returns
    -------
    (Path, int)
        The file and the line (1-based); the first file and line 1 when none can be read.
    """
    best = (-1, files[0] if files else Path("."), 1)
    for path in files:
        try:
            text = path.read_text(encoding="utf-8", errors="replace")
        except OSError:
            continue
        start = 0
        for match in _STATEMENT.finditer(text):
            if match.group() != ";":
                continue
            if match.start() - start > best[0]:
                head = start + len(text[start:match.start()]) - len(text[start:match.start()].lstrip())
                best = (match.start() - start, path, text.count("\n", 0, head) + 1)
            start = match.end()
    return best[1], best[2]


_ESCAPES = {"'": "'", '"': '"', "?": "?", "\\": "\\", "a": "\a", "b": "\b", "f": "\f", "n": "\n",
            "r": "\r", "t": "\t", "v": "\v"}
_ESCAPE = re.compile(r"\\(.)", re.DOTALL)


def unescape_string(text: str) -> str:
    """``text`` (the inside of a Modelica string literal) with its escape sequences replaced.

    Parameters
    ----------
    text : str
        The characters between the quotes, as written.

    Returns
    -------
    str
        ``\\n`` a newline, ``\\"`` a quote, ...; a backslash before any other character is kept
        with it (the Modelica grammar has no other escapes, and pymoca has parsed the string).
    """
    if "\\" not in text:
        return text
    return _ESCAPE.sub(lambda m: _ESCAPES.get(m.group(1), m.group()), text)
