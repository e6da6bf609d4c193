"""The ``result.csv`` text format: a header of column names, then one row per communication point,
every value written as Python's ``repr`` of the float (the shortest text that reads back bit for bit),
comma-separated, CRLF line ends (what :mod:`csv`'s default dialect writes).

    f.write(header_text(names)); f.write(rows_text(chunk))    # the writer, a chunk at a time
    names, data = read_csv(path)                               # up to the last complete row

:func:`rows_text` formats a whole chunk in one C call (``repr`` of the nested list) instead of one
Python call per value; the bytes are those of ``csv.writer(...).writerow([repr(float(v)) ...])``
(tested byte for byte, and for bit-exact round trip).
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

__all__ = ["header_text", "rows_text", "read_csv"]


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
