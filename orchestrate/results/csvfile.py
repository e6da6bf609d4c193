"""The ``result.csv`` text format: a header of column names, then one row per communication point,
every value written as Python's ``repr`` of the float (the shortest text that reads back bit for bit),
comma-separated, CRLF line ends (what :mod:`csv`'s default dialect writes).

    f.write(header_text(names)); f.write(rows_text(chunk))    # the writer, a chunk at a time
    names, data = read_csv(path)                               # up to the last complete row

:func:`rows_bytes` formats a whole chunk in C (``c/shortest_csv.c``: Ryu's shortest round-trip
digits laid out as CPython's ``repr``, compiled with gcc at first use, ~20-40x faster than a
``repr`` per value); without gcc it falls back to :func:`rows_text` (``repr`` of the nested list,
one C call per chunk). Both give the bytes of ``csv.writer(...).writerow([repr(float(v)) ...])``
(tested byte for byte, and for bit-exact round trip).
"""

from __future__ import annotations

import csv
import functools
import io
from pathlib import Path

import numpy as np

from orchestrate.native_build import NativeBuildError, library_path, load_extension, python_extension_flags, read_c_source

__all__ = ["header_text", "rows_text", "rows_bytes", "native_formatter", "read_csv"]

_WHAT = "the CSV number formatter"


def header_text(names) -> str:
    """The header line (with its CRLF) as :mod:`csv` writes it."""
    buf = io.StringIO()
    csv.writer(buf).writerow(list(names))
    return buf.getvalue()


def rows_text(rows: np.ndarray) -> str:
    """The CSV lines of ``rows`` (a 2-D float array), each value as ``repr(float(v))``, CRLF after each."""
    if len(rows) == 0:
        return ""
    text = repr(np.asarray(rows, dtype=float).tolist())     # '[[a, b], [c, d]]', floats by repr, in C
    return text[2:-2].replace("], [", "\r\n").replace(", ", ",") + "\r\n"


@functools.lru_cache(maxsize=1)
def native_formatter():
    """The C module with ``format_rows(array) -> bytes`` (compiled at first use), or None without gcc."""
    try:
        extra, tag = python_extension_flags()
        files = {n: read_c_source(__package__, n) for n in ("shortest_csv.c", "ryu_tables.h")}
        return load_extension("_wmr_shortest_csv", library_path(files, "shortest_csv", extra=extra, tag=tag, what=_WHAT),
                              what=_WHAT)
    except NativeBuildError:
        return None


def rows_bytes(rows: np.ndarray) -> bytes:
    """:func:`rows_text` encoded, formatted in C when it can be built (the same bytes)."""
    mod = native_formatter()
    if mod is None:
        return rows_text(rows).encode()
    return mod.format_rows(np.ascontiguousarray(rows, dtype=float))


def read_csv(path: str | Path) -> tuple[tuple[str, ...], np.ndarray]:
    """Column names and rows of a ``result.csv``, up to its last complete row.

    A file cut short (a run killed while writing) ends in a partial line: it is left out, so what is
    returned is exactly the rows written in full.
    """
    raw = Path(path).read_bytes()
    head, _, body = raw.partition(b"\n")
    names = tuple(next(csv.reader([head.decode()])))
    body = body[:body.rfind(b"\n") + 1]
    if not body.strip():
        return names, np.zeros((0, len(names)))
    data = np.loadtxt(io.BytesIO(body), delimiter=",", ndmin=2)
    return names, data.reshape(-1, len(names))
