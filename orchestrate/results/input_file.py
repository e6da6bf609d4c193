"""The input file of ``wmr-cosim simulate`` (fmpy's format): a CSV ``time,NAME,...`` with one row per
time, read into the table :func:`~orchestrate.cosim.open_loop.simulate_fmu` takes."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from orchestrate.errors import UsageError

__all__ = ["cell_number", "read_input_file"]


def cell_number(text: str, where: str) -> float:
    """The number in one cell (``true``/``false`` as 1/0); :class:`UsageError` ``<where>: ... is not a number``."""
    low = text.strip().lower()
    if low in ("true", "false"):
        return float(low == "true")
    try:
        return float(text)
    except ValueError:
        raise UsageError(f"{where}: '{text}' is not a number") from None


def read_input_file(path: Path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """fmpy's input CSV (header ``time,NAME,...``) as ``name -> (times, values)``: a column of numbers
    (or ``true``/``false``) as floats, any other column as its texts (an array's elements separated by
    spaces, or a String column that :func:`~orchestrate.cosim.open_loop.simulate_fmu` refuses naming it)."""
    try:
        with open(path, newline="") as f:
            rows = [r for r in csv.reader(f) if r and not r[0].lstrip().startswith("#")]
    except FileNotFoundError:
        raise UsageError(f"input file not found: {path}") from None
    if not rows or rows[0][0].strip() != "time" or len(rows[0]) < 2:
        raise UsageError(f"{path}: the first line must be 'time,NAME,...' (fmpy's input format)")
    header = [h.strip() for h in rows[0]]
    data = []
    for k, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise UsageError(f"{path}, line {k}: {len(row)} values for {len(header)} columns")
        data.append(row)
    if not data:
        raise UsageError(f"{path}: no rows after the header")
    times = np.array([cell_number(r[0], f"{path}, line {k}") for k, r in enumerate(data, start=2)])
    if np.any(np.diff(times) < 0):
        raise UsageError(f"{path}: the times must not decrease")
    out = {}
    for j, name in enumerate(header[1:], start=1):
        cells = [r[j] for r in data]
        try:
            out[name] = (times, np.array([cell_number(c, "") for c in cells]))
        except UsageError:
            out[name] = (times, np.array([c.strip() for c in cells], dtype=object))
    return out
