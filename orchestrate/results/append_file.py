"""A file of a run's staging folder written in whole rows, cut back to its last complete row when the
disk refuses more (``ENOSPC``, ``EFBIG``): what the result store streams ``result.csv`` and the raw
record into.

    f = AppendFile(path, rows_bytes)      # text rows; AppendFile(path, raw_bytes, 8 * ncol) for float64 rows
    f.append(f.encode(rows))              # ShortWrite(rows, error) after a short write, the file whole-rowed
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from orchestrate.errors import WmrCosimError

__all__ = ["AppendFile", "ShortWrite", "raw_bytes"]


class ShortWrite(WmrCosimError):
    """A write stopped after ``rows`` complete rows (``error`` is the OSError)."""

    def __init__(self, rows: int, error: OSError):
        super().__init__(rows, error)
        self.rows, self.error = rows, error


def raw_bytes(rows: np.ndarray) -> bytes:
    """The rows as native-endian float64 bytes, row after row (the raw record of ``result.mat``)."""
    return np.ascontiguousarray(rows, dtype=np.float64).tobytes()


class AppendFile:
    """A file of the staging folder written in whole rows: text lines (``row_bytes=None``) or raw
    float64 rows of ``row_bytes`` bytes. After a short write it ends with its last complete row."""

    def __init__(self, path: Path, encode, row_bytes: int | None = None):
        self.path, self.encode, self.row_bytes = path, encode, row_bytes
        self.fd: int | None = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        self.size = 0                       # bytes written, ending in a complete row
        self._last = (0, b"")               # (size before, data) of the last append

    def _end_of_rows(self, data: bytes, rows: int) -> int:
        """Bytes of ``data`` holding its first ``rows`` rows."""
        if self.row_bytes is not None:
            return rows * self.row_bytes
        at = 0
        for _ in range(rows):
            at = data.index(b"\n", at) + 1
        return at

    def append(self, data: bytes, header: bool = False) -> None:
        """Write ``data`` whole, or cut the file back to its last complete row and raise :class:`ShortWrite`."""
        view, done = memoryview(data), 0
        try:
            while done < len(data):
                done += os.write(self.fd, view[done:])
        except OSError as exc:
            rows = (0 if header else done // self.row_bytes if self.row_bytes is not None
                    else data.count(b"\n", 0, done))
            keep = 0 if header else self._end_of_rows(data, rows)
            os.ftruncate(self.fd, self.size + keep)
            self.size += keep
            raise ShortWrite(rows, exc) from exc
        self._last = (self.size, data)
        self.size += len(data)

    def cut_back(self, rows: int) -> None:
        """Keep only the first ``rows`` rows of the last append (another file could not take more)."""
        before, data = self._last
        self.size = before + self._end_of_rows(data, rows)
        os.ftruncate(self.fd, self.size)
        os.lseek(self.fd, self.size, os.SEEK_SET)

    def close(self) -> None:
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None
