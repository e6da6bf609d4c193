"""The input file of ``wmr-cosim simulate`` (fmpy's format), read strictly and in bounded memory.

    table = read_input_file(Path("in.csv"))       # name -> (times, values), for simulate_fmu(input=...)

The format: UTF-8 text (a byte-order mark is taken), a header ``time,NAME,...`` and one row per time,
every row as many cells as the header; lines starting with ``#`` and empty lines are skipped. A cell
is a number (``1``, ``-2.5``, ``1e-3``), ``true``/``false``, or -- for a column that is not all
numbers -- text (an array's elements separated by spaces, fmpy's form; a String column, which
:func:`~orchestrate.cosim.open_loop.simulate_fmu` refuses naming it).

Refused, each in one line naming the file and the line: a file that is not a regular file (a FIFO,
``/dev/zero``: opened without blocking and checked before anything is read) or larger than
:data:`MAX_INPUT_BYTES`; text that is not UTF-8; a header without ``time`` first, with an empty or a
repeated column name; a row with another number of cells; a time that is not a finite number or is
before the time of the row above (a time given twice is a step of the input: the second row holds
from then on); a number that is not finite (``nan``, ``inf``, ``1e400``) or written with digit
separators (``1_000``, which Python's ``float`` reads as 1000 and no CSV writer produces).

Memory: numbers are stored as they are read, 8 bytes a cell (``array('d')``), never as rows of
text; a column that turns out to hold text is read in a second pass over the file, that column only.
"""

from __future__ import annotations

import codecs
import csv
import io
import itertools
import math
import os
from array import array
from pathlib import Path
from typing import Iterator

import numpy as np

from orchestrate.checks import number_text
from orchestrate.errors import UsageError
from orchestrate.textfile import open_regular_file

__all__ = ["InputFileError", "MAX_INPUT_BYTES", "cell_number", "read_input_file"]

#: Largest input file read [bytes]: 256 MiB (millions of rows; its numbers take at most 4x that in memory).
MAX_INPUT_BYTES = 256 << 20

#: Rows converted at a time (and how often the reader checks that a file growing while it is read
#: stays within the bound).
_BLOCK_ROWS = 4096


class InputFileError(UsageError):
    """An input file that is not fmpy's input format, or not a file to read (one line, file and line)."""


def cell_number(text: str, where: str) -> float:
    """The number in one cell or word (``true``/``false`` as 1/0), read strictly (no ``_`` separators,
    finite); :class:`InputFileError` ``<where>: '<text>' is not a number`` otherwise."""
    return number_text(text, where, booleans=True, error=InputFileError)


def _open(path: Path) -> int:
    """A file descriptor of the regular file ``path`` (:func:`~orchestrate.textfile.open_regular_file`:
    opened without blocking, checked by ``fstat``, at most :data:`MAX_INPUT_BYTES`)."""
    return open_regular_file(path, "input file", InputFileError, MAX_INPUT_BYTES, missing=f"input file not found: {path}")


def _blocks(fd: int, path: Path, size: int | None = None) -> Iterator[tuple[list[int], list[list[str]]]]:
    """The rows that are not empty or comments, from the start of ``fd``, in blocks of up to ``size``
    rows read: their line numbers and their cells (the header is the first row of the first block)."""
    size = size or _BLOCK_ROWS          # read at the call: a test shrinks it to put rows across blocks
    os.lseek(fd, 0, os.SEEK_SET)
    raw = io.FileIO(fd, "rb", closefd=False)
    text = io.TextIOWrapper(io.BufferedReader(raw, 1 << 16), encoding="utf-8-sig", newline="")
    reader = csv.reader(text, strict=True)
    try:
        while True:
            lines, block, read = [], [], 0
            for row in itertools.islice(reader, size):
                read += 1
                first = row[0] if row else ""
                if first[:1] in ("#", " ", "\t", "") and ((len(row) <= 1 and not first.strip())
                                                          or first.lstrip().startswith("#")):
                    continue            # an empty line or a comment
                lines.append(reader.line_num)
                block.append(row)
            if os.lseek(fd, 0, os.SEEK_CUR) > MAX_INPUT_BYTES:
                raise InputFileError(f"input file {path} is larger than {MAX_INPUT_BYTES} bytes (it grew while read)")
            if block:
                yield lines, block
            if read < size:
                return
    except UnicodeDecodeError as exc:
        raise InputFileError(f"{path}, line {_bad_utf8_line(fd)}: not UTF-8 text ({exc.reason})") from None
    except csv.Error as exc:
        raise InputFileError(f"{path}, line {reader.line_num}: {exc}") from None
    finally:
        text.detach()


def _bad_utf8_line(fd: int) -> int:
    """The line of the first byte of ``fd`` that is not UTF-8 (the text layer decodes ahead of the rows)."""
    os.lseek(fd, 0, os.SEEK_SET)
    decoder = codecs.getincrementaldecoder("utf-8")()
    lines, block = 1, b""
    while block := os.read(fd, 1 << 20):
        try:
            decoder.decode(block)
        except UnicodeDecodeError as exc:
            start = max(exc.start - len(decoder.getstate()[0]), 0)   # the bytes held from the block before
            return lines + block.count(b"\n", 0, start)
        lines += block.count(b"\n")
    return lines


def _header(path: Path, line: int, row: list[str]) -> list[str]:
    header = [h.strip() for h in row]
    if header[0] != "time" or len(header) < 2:
        raise InputFileError(f"{path}, line {line}: the first line must be 'time,NAME,...' (fmpy's input format), "
                             f"got '{','.join(header)[:60]}'")
    seen: dict[str, int] = {}
    for j, name in enumerate(header):
        if not name:
            raise InputFileError(f"{path}, line {line}: column {j + 1} has no name")
        if name in seen:
            raise InputFileError(f"{path}, line {line}: column '{name}' appears twice (columns {seen[name] + 1} "
                                 f"and {j + 1})")
        seen[name] = j
    return header


def read_input_file(path: Path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """fmpy's input CSV as ``name -> (times, values)`` (see the module docstring for what is refused).

    Parameters
    ----------
    path : Path
        The file.

    Returns
    -------
    dict
        Per column after ``time``: the times (one array shared by every column) and the values -- a
        float array for a column of numbers (``true``/``false`` as 1/0), else an object array of its
        texts (stripped).

    Raises
    ------
    InputFileError
        One line naming the file (and the line) and what is wrong.
    """
    path = Path(path)
    fd = _open(path)
    try:
        return _read(fd, path)
    finally:
        os.close(fd)


def _numbers(cells: tuple[str, ...], path: Path, lines: list[int], name: str,
             booleans: bool = True) -> np.ndarray | None:
    """The numbers of one column's cells (``true``/``false`` as 1/0), converted in C when they are all
    plain numbers; None when one is no number (a text column); :class:`InputFileError` (naming the line) for a
    number that is not finite or has a ``_``, or a NUL character."""
    try:
        values = np.fromiter(map(float, cells), dtype=float, count=len(cells))
    except ValueError:
        out = []
        for k, cell in enumerate(cells):
            try:
                out.append(float(cell))
            except ValueError:
                low = cell.strip().lower()
                if not booleans or low not in ("true", "false"):
                    if "\x00" in cell:
                        raise InputFileError(f"{path}, line {lines[k]}, {name}: a NUL character") from None
                    return None
                out.append(float(low == "true"))
        values = np.array(out, dtype=float)
    if "_" in "".join(cells) or not np.all(np.isfinite(values)):
        k = next(k for k, c in enumerate(cells) if "_" in c or not math.isfinite(values[k]))
        cell_number(cells[k], f"{path}, line {lines[k]}, {name}")     # raises, naming the cause
    return values


def _is_float(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def _read(fd: int, path: Path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    blocks = _blocks(fd, path)
    lines, block = next(blocks, ([], []))
    if not block:
        raise InputFileError(f"{path}: the file is empty; the first line must be 'time,NAME,...' (fmpy's input format)")
    header = _header(path, lines[0], block[0])
    ncol = len(header)
    times = array("d")
    columns = [array("d") for _ in header[1:]]
    text_columns: set[int] = set()
    last_t, last_line = -math.inf, 0
    first = (lines[1:], block[1:])
    for lines, block in itertools.chain([first] if block[1:] else [], blocks):
        short = next((k for k, r in enumerate(block) if len(r) != ncol), None)
        if short is not None:
            raise InputFileError(f"{path}, line {lines[short]}: {len(block[short])} values for {ncol} columns")
        cols = list(zip(*block))
        t = _numbers(cols[0], path, lines, "time", booleans=False)
        if t is None:          # a time that is no number: named in one line
            k = next(k for k, c in enumerate(cols[0]) if not _is_float(c))
            where = f"{path}, line {lines[k]}, time"
            number_text(cols[0][k], where, error=InputFileError)
            raise InputFileError(f"{where}: '{cols[0][k]}' is not a number")
        back = np.flatnonzero(np.diff(t, prepend=last_t) < 0)
        if back.size:
            k = int(back[0])
            before, where = (t[k - 1], lines[k - 1]) if k else (last_t, last_line)
            raise InputFileError(f"{path}, line {lines[k]}: time {t[k]:g} is before the time {before:g} of line "
                                 f"{where} (the times must not decrease)")
        last_t, last_line = float(t[-1]), lines[-1]
        times.frombytes(t.tobytes())
        for j in range(1, ncol):
            if j not in text_columns:
                values = _numbers(cols[j], path, lines, f"column '{header[j]}'")
                if values is None:
                    text_columns.add(j)      # an array's elements or a String: read as text below
                else:
                    columns[j - 1].frombytes(values.tobytes())
    if not times:
        raise InputFileError(f"{path}: no rows after the header")
    texts: dict[int, list[str]] = {j: [] for j in text_columns}
    if text_columns:
        for k, (_, block) in enumerate(_blocks(fd, path)):
            for j in text_columns:
                texts[j] += [row[j].strip() for row in (block[1:] if k == 0 else block)]
    t_arr = np.frombuffer(times, dtype=float)
    return {name: (t_arr, np.array(texts[j], dtype=object) if j in text_columns
                   else np.frombuffer(columns[j - 1], dtype=float))
            for j, name in enumerate(header[1:], start=1)}
