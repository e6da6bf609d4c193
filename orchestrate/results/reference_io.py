"""Read and write reference results: FMI cross-check CSV and Dymola/OpenModelica MAT v4.

    ref = read_reference("Kinematic_ref.csv")      # or "WMR.Plants.Kinematic_res.mat"
    ref.time, ref.signals["x"]                       # numpy arrays, one value per time point

**Cross-check CSV** (FMI-CROSS-CHECK-RULES, Appendix B): comma separated, first line
the variable names in double quotes, first column the (non-decreasing) time, then one
line of unquoted C floating-point literals per time point; no units, no comments, no
trailing separator. Repeated time points mark events.

**MAT v4 "Atrajectory 1.1"** (what Dymola's ``dsres.mat`` and OpenModelica's
``*_res.mat`` hold): matrices ``Aclass`` (4 text rows: ``Atrajectory``, ``1.1``, ``""``,
``binTrans`` | ``binNormal``), ``name`` and ``description`` (text, one name per column
for ``binTrans``, per row for ``binNormal``), ``dataInfo`` (int, per variable
``[block, ±row, interpolation, extrapolation]``), ``data_1`` (block 1: values at start
and stop time of the variables constant in time) and ``data_2`` (block 2: the
trajectories). Row 1 of each block is its time; block 0 in ``dataInfo`` marks the time
variable itself; a negative row means the variable is the *negated* alias of that row.
Version ``1.0`` files (``names`` + ``data``) are read too. Block-1 constants are
returned interpolated onto the block-2 time grid (they are constant there).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import numpy as np

from orchestrate.errors import WmrCosimError, first_line
from orchestrate.textfile import read_text_file

__all__ = [
    "OPTION_KEYS",
    "read_options_file",
    "ReferenceFormatError",
    "ReferenceData",
    "read_reference",
    "read_cross_check_csv",
    "write_cross_check_csv",
    "read_dymola_mat",
    "write_dymola_mat",
    "read_mat4",
    "write_mat4",
]


class ReferenceFormatError(WmrCosimError, ValueError):
    """A reference file is missing or does not follow its format (one-line cause)."""


@dataclass
class ReferenceData:
    """A reference trajectory: ``time`` (s) and one array per signal, same length."""

    time: np.ndarray
    signals: dict[str, np.ndarray]
    descriptions: dict[str, str] = field(default_factory=dict)
    source: str = ""

    def __post_init__(self) -> None:
        self.time = np.asarray(self.time, dtype=float)
        for name, values in self.signals.items():
            values = np.asarray(values, dtype=float)
            if values.shape != self.time.shape:
                raise ReferenceFormatError(
                    f"{self.source or 'reference'}: signal '{name}' has {values.size} values for {self.time.size} time points")
            self.signals[name] = values

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.signals)


def read_reference(path: str | Path) -> ReferenceData:
    """Read a cross-check ``.csv`` or a Dymola/OpenModelica ``.mat`` file (by suffix)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".csv":
        return read_cross_check_csv(path)
    if suffix == ".mat":
        return read_dymola_mat(path)
    raise ReferenceFormatError(f"{path}: unknown reference format '{path.suffix}' (need .csv or .mat)")


# -- cross-check CSV ------------------------------------------------------------------------

def read_cross_check_csv(path: str | Path) -> ReferenceData:
    """Read a CSV file in the FMI cross-check format (see the module docstring).

    Names may be quoted (as the rules require) or not (as ``result.csv`` of this
    project writes them); a UTF-8 byte-order mark is ignored.
    """
    path = Path(path)
    try:
        with open(path, newline="", encoding="utf-8-sig") as f:
            rows = list(csv.reader(f))
    except FileNotFoundError:
        raise ReferenceFormatError(f"reference file not found: {path}") from None
    except (UnicodeDecodeError, csv.Error) as exc:
        raise ReferenceFormatError(f"{path}: not a text CSV file: {exc}") from None
    if not rows or not rows[0]:
        raise ReferenceFormatError(f"{path}: empty file (need a header line of quoted names)")
    header = [h.strip() for h in rows[0]]
    if header[0].lower() != "time":
        raise ReferenceFormatError(f"{path}: first column is '{header[0]}', must be 'time'")
    if any(not h for h in header):
        raise ReferenceFormatError(f"{path}: line 1 has an empty column name (trailing separator?)")
    dupes = sorted({h for h in header if header.count(h) > 1})
    if dupes:
        raise ReferenceFormatError(f"{path}: column name(s) {', '.join(dupes)} appear twice")
    data = np.empty((len(rows) - 1, len(header)))
    n = 0
    for lineno, row in enumerate(rows[1:], start=2):
        if not row:  # a blank line (e.g. at the end)
            continue
        if len(row) != len(header):
            raise ReferenceFormatError(f"{path}: line {lineno} has {len(row)} values for {len(header)} columns")
        try:
            data[n] = [float(cell) for cell in row]
        except ValueError:
            bad = next(c for c in row if not _is_float(c))
            raise ReferenceFormatError(f"{path}: line {lineno}: '{bad}' is not a number") from None
        n += 1
    data = data[:n]
    if n == 0:
        raise ReferenceFormatError(f"{path}: no data lines")
    t = data[:, 0]
    if not np.all(np.isfinite(t)):
        raise ReferenceFormatError(f"{path}: the time column has a non-finite value")
    back = np.flatnonzero(np.diff(t) < 0)
    if back.size:
        raise ReferenceFormatError(f"{path}: time decreases at line {back[0] + 3} ({t[back[0]]!r} -> {t[back[0] + 1]!r})")
    return ReferenceData(t.copy(), {h: data[:, j].copy() for j, h in enumerate(header[1:], start=1)}, source=str(path))


#: The keys of an FMI Cross-Check options file (``<Model>_ref.opt``).
OPTION_KEYS = ("StartTime", "StopTime", "StepSize", "RelTol")


def read_options_file(path: str | Path) -> dict[str, float]:
    """The options of an FMI Cross-Check options file (``<Model>_ref.opt``): lines ``Name,value``.

    Parameters
    ----------
    path : str or Path
        The file (at most 64 KiB).

    Returns
    -------
    dict
        ``StartTime``, ``StopTime``, ``StepSize`` (the output interval; 0: the default) and ``RelTol`` [s, s,
        s, 1], each a finite number; other ``Name,value`` lines are kept too.

    Raises
    ------
    ReferenceFormatError
        One line: a missing key, a value that is not a finite number, StopTime not after StartTime, StepSize
        negative or longer than the span, RelTol not in (0, 1).
    """
    path = Path(path)
    text = read_text_file(path, "options file", ReferenceFormatError, 1 << 16)
    opts: dict[str, float] = {}
    for k, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        parts = [p.strip() for p in line.split(",")]
        if len(parts) != 2 or not parts[0]:
            raise ReferenceFormatError(f"{path}, line {k}: expected 'Name,value', got {line.strip()[:60]!r}")
        try:
            value = float(parts[1])
        except ValueError:
            value = math.nan
        if not math.isfinite(value) or "_" in parts[1]:
            raise ReferenceFormatError(f"{path}, line {k}: {parts[0]} = {parts[1][:40]!r} is not a finite number")
        opts[parts[0]] = value
    missing = [key for key in OPTION_KEYS if key not in opts]
    if missing:
        raise ReferenceFormatError(f"{path}: no {missing[0]} (an options file has {', '.join(OPTION_KEYS)})")
    start, stop, step, rtol = (opts[key] for key in OPTION_KEYS)
    if not stop > start:
        raise ReferenceFormatError(f"{path}: StopTime {stop:g} is not after StartTime {start:g}")
    if not 0 <= step <= stop - start:
        raise ReferenceFormatError(f"{path}: StepSize {step:g} must be in [0, StopTime - StartTime]")
    if not 0 < rtol < 1:
        raise ReferenceFormatError(f"{path}: RelTol {rtol:g} must be in (0, 1)")
    return opts


def _is_float(text: str) -> bool:
    try:
        float(text)
        return True
    except ValueError:
        return False


def write_cross_check_csv(path: str | Path, time: np.ndarray, signals: Mapping[str, np.ndarray]) -> Path:
    """Write ``time`` and ``signals`` as a cross-check CSV (quoted names, shortest round-trip floats).

    Refuses non-finite values (the rules allow only C floating-point literals) and
    decreasing time. The rules also cap a submitted file at 1 MB; that is not enforced.
    """
    path = Path(path)
    time = np.asarray(time, dtype=float).ravel()
    cols = [time] + [np.asarray(v, dtype=float).ravel() for v in signals.values()]
    names = ["time", *signals]
    for name, col in zip(names, cols):
        if col.shape != time.shape:
            raise ReferenceFormatError(f"{path}: signal '{name}' has {col.size} values for {time.size} time points")
        if not np.all(np.isfinite(col)):
            raise ReferenceFormatError(f"{path}: signal '{name}' has a non-finite value (not allowed in a cross-check CSV)")
    if np.any(np.diff(time) < 0):
        raise ReferenceFormatError(f"{path}: time must not decrease")
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        f.write(",".join('"' + n.replace('"', '""') + '"' for n in names) + "\n")
        for row in np.column_stack(cols):
            f.write(",".join(repr(float(v)) for v in row) + "\n")
    return path


# -- MAT v4 container ---------------------------------------------------------------------

# The level-4 matrices are read and written by scipy.io (loadmat / savemat(format="4")); this
# module keeps the result layout (Aclass, name, description, dataInfo, data_1, data_2) on top.


def read_mat4(path: str | Path) -> dict[str, np.ndarray]:
    """All matrices of a MATLAB level-4 MAT file, each as a 2-D array (rows x cols), by ``scipy.io.loadmat``.

    Text matrices come back as ``uint8`` character codes, float matrices as float64, integer ones as
    int64. Little- and big-endian files and all level-4 element types are read; complex and sparse
    matrices are refused. Every failure is one :class:`ReferenceFormatError` line.
    """
    import scipy.io
    import scipy.sparse

    path = Path(path)
    try:
        with open(path, "rb") as f:
            head = f.read(20)
    except FileNotFoundError:
        raise ReferenceFormatError(f"reference file not found: {path}") from None
    if head[:6] == b"MATLAB":
        raise ReferenceFormatError(f"{path}: a MAT v5/v7 file; only MAT v4 is read here")
    if len(head) < 20:
        raise ReferenceFormatError(f"{path}: truncated MAT v4 file (partial header at byte 0)")
    try:
        version = scipy.io.matlab.matfile_version(str(path))[0]
        mats = scipy.io.loadmat(path, appendmat=False, chars_as_strings=False, squeeze_me=False)
    except Exception as exc:  # noqa: BLE001 -- scipy raises ValueError, TypeError, EOFError, ... on a bad file
        raise ReferenceFormatError(f"{path}: not a MAT v4 file or truncated ({first_line(exc)})") from None
    if version != 0:
        raise ReferenceFormatError(f"{path}: not a MAT v4 file (MAT version {version})")
    out: dict[str, np.ndarray] = {}
    for name, m in mats.items():
        if name.startswith("__"):
            continue
        if scipy.sparse.issparse(m):
            raise ReferenceFormatError(f"{path}: sparse matrices are not supported")
        m = np.atleast_2d(m)
        if m.dtype.kind == "c":
            raise ReferenceFormatError(f"{path}: complex matrices are not supported")
        if m.dtype.kind == "U":
            out[name] = np.ascontiguousarray(m).view(np.uint32).reshape(m.shape).astype(np.uint8)
        else:
            out[name] = m.astype(np.float64 if m.dtype.kind == "f" else np.int64)
    return out


def write_mat4(path: str | Path, matrices: Mapping[str, object]) -> Path:
    """Write a little-endian MATLAB level-4 MAT file (``scipy.io.savemat(format="4")``).

    A ``list[str]`` becomes a text matrix with one string per row, padded with blanks,
    and a ``uint8`` array a text matrix of those character codes; other integer arrays
    are written as int32, anything else as float64 (2-D, column-major as MATLAB stores it).
    """
    import scipy.io

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    out: dict[str, np.ndarray] = {}
    for name, value in matrices.items():
        if isinstance(value, list):
            value = _text_matrix(value)
        if isinstance(value, np.ndarray) and value.dtype == np.uint8:
            matrix = np.ascontiguousarray(np.atleast_2d(value), dtype=np.uint32).view("U1")   # C order: scipy encodes the buffer
        elif isinstance(value, np.ndarray) and value.dtype.kind in "iub":
            matrix = np.ascontiguousarray(value, dtype="<i4")
        else:
            matrix = np.asarray(value, dtype="<f8")
        matrix = np.atleast_2d(matrix)
        if matrix.ndim != 2:
            raise ReferenceFormatError(f"matrix '{name}' must be 2-D, got shape {matrix.shape}")
        out[name] = matrix
    with open(path, "wb") as f:
        scipy.io.savemat(f, out, format="4")
    return path


def _text_matrix(rows: list[str]) -> np.ndarray:
    width = max([len(r) for r in rows] + [1])
    return np.array([[ord(c) for c in r.ljust(width)] for r in rows], dtype=np.uint8).reshape(len(rows), width)


def _strings(chars: np.ndarray, by_columns: bool) -> list[str]:
    """Decode a text matrix: one string per column (``binTrans``) or per row (``binNormal``)."""
    m = chars.T if by_columns else chars
    return ["".join(map(chr, row)).rstrip(" \x00") for row in m]


# -- Dymola / OpenModelica result layout -----------------------------------------------------

def read_dymola_mat(path: str | Path) -> ReferenceData:
    """Read a Dymola/OpenModelica MAT v4 result file (layout in the module docstring)."""
    path = Path(path)
    mats = read_mat4(path)
    if "Aclass" not in mats:
        raise ReferenceFormatError(f"{path}: no 'Aclass' matrix; not a Dymola/OpenModelica result file")
    aclass = _strings(mats["Aclass"], by_columns=False) + ["", "", "", ""]
    if aclass[0] != "Atrajectory":
        raise ReferenceFormatError(f"{path}: Aclass is '{aclass[0]}', not 'Atrajectory'")
    if aclass[1] == "1.0":
        return _read_v10(path, mats)
    if aclass[1] != "1.1":
        raise ReferenceFormatError(f"{path}: result file version '{aclass[1]}' is not supported (need 1.0 or 1.1)")
    layout = aclass[3] or "binNormal"
    if layout not in ("binTrans", "binNormal"):
        raise ReferenceFormatError(f"{path}: unknown storage layout '{layout}' (need binTrans or binNormal)")
    trans = layout == "binTrans"
    for key in ("name", "dataInfo"):
        if key not in mats:
            raise ReferenceFormatError(f"{path}: missing matrix '{key}'")
    names = _strings(mats["name"], by_columns=trans)
    descr = _strings(mats["description"], by_columns=trans) if "description" in mats else []
    if len(descr) != len(names):  # absent or malformed descriptions are not worth refusing the file
        descr = [""] * len(names)
    info = mats["dataInfo"].astype(np.int64)
    info = info.T if trans else info  # -> one row per variable
    if info.shape[0] != len(names) or info.shape[1] < 2:
        raise ReferenceFormatError(f"{path}: dataInfo is {mats['dataInfo'].shape} for {len(names)} names")
    blocks: dict[int, np.ndarray] = {}
    for key, m in mats.items():
        if key.startswith("data_") and key[5:].isdigit():
            blocks[int(key[5:])] = (m if trans else m.T).astype(float)  # -> rows = variables
    if not blocks:
        raise ReferenceFormatError(f"{path}: no data_1/data_2 matrices")
    main = 2 if 2 in blocks else min(blocks)
    time = blocks[main][0].copy()
    signals: dict[str, np.ndarray] = {}
    descriptions: dict[str, str] = {}
    for name, desc, (block, row) in zip(names, descr, info[:, :2]):
        if block == 0:  # the abscissa (time) itself
            continue
        if block not in blocks:
            raise ReferenceFormatError(f"{path}: variable '{name}' refers to missing matrix data_{block}")
        data = blocks[block]
        k = abs(int(row)) - 1
        if not 0 <= k < data.shape[0]:
            raise ReferenceFormatError(f"{path}: variable '{name}' refers to row {abs(row)} of data_{block}, which has {data.shape[0]}")
        values = data[k] if row > 0 else -data[k]
        if block != main:
            values = _onto(time, data[0], values)
        signals[name] = values
        descriptions[name] = desc
    return ReferenceData(time, signals, descriptions, str(path))


def _onto(time: np.ndarray, t_block: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Values of another block on the main time grid (linear; held constant outside)."""
    if t_block.size == 1 or np.all(values == values[0]):
        return np.full(time.shape, values[0])
    return np.interp(time, t_block, values)


def _read_v10(path: Path, mats: dict[str, np.ndarray]) -> ReferenceData:
    key = "names" if "names" in mats else "name"
    if key not in mats or "data" not in mats:
        raise ReferenceFormatError(f"{path}: a version 1.0 result file needs matrices 'names' and 'data'")
    names = _strings(mats[key], by_columns=False)
    data = mats["data"].astype(float)
    if data.shape[1] != len(names):
        raise ReferenceFormatError(f"{path}: data has {data.shape[1]} columns for {len(names)} names")
    return ReferenceData(data[:, 0].copy(), {n: data[:, j].copy() for j, n in enumerate(names) if j > 0},
                         source=str(path))


def write_dymola_mat(path: str | Path, time: np.ndarray, signals: Mapping[str, np.ndarray], *,
                     constants: Mapping[str, float] | None = None,
                     aliases: Mapping[str, tuple[str, int]] | None = None,
                     descriptions: Mapping[str, str] | None = None,
                     layout: str = "binTrans", time_name: str = "time") -> Path:
    """Write a MAT v4 result file in the Dymola "Atrajectory 1.1" layout.

    ``signals`` go to ``data_2`` (row 1 = time), ``constants`` to ``data_1`` (values at
    start and stop time), ``aliases`` map a new name to ``(existing name, +1 | -1)`` and
    share that variable's row with the given sign in ``dataInfo``.
    """
    if layout not in ("binTrans", "binNormal"):
        raise ReferenceFormatError(f"layout must be binTrans or binNormal, got {layout!r}")
    time = np.asarray(time, dtype=float).ravel()
    if time.size == 0:
        raise ReferenceFormatError("time must have at least one point")
    constants = dict(constants or {})
    aliases = dict(aliases or {})
    descriptions = dict(descriptions or {})
    names = [time_name]
    info = [[0, 1, 0, -1]]
    where: dict[str, tuple[int, int]] = {}
    data_1 = [[time[0], time[-1]]]
    for name, value in constants.items():
        data_1.append([float(value), float(value)])
        where[name] = (1, len(data_1))
    data_2 = [time]
    for name, values in signals.items():
        values = np.asarray(values, dtype=float).ravel()
        if values.shape != time.shape:
            raise ReferenceFormatError(f"signal '{name}' has {values.size} values for {time.size} time points")
        data_2.append(values)
        where[name] = (2, len(data_2))
    for name, (block, row) in where.items():
        names.append(name)
        info.append([block, row, 0, -1 if block == 2 else 0])
    for name, (target, sign) in aliases.items():
        if target not in where:
            raise ReferenceFormatError(f"alias '{name}' refers to unknown variable '{target}'")
        if sign not in (1, -1):
            raise ReferenceFormatError(f"alias '{name}' sign must be +1 or -1, got {sign!r}")
        block, row = where[target]
        names.append(name)
        info.append([block, sign * row, 0, -1 if block == 2 else 0])
    descr = [descriptions.get(n, "Time in [s]" if n == time_name else "") for n in names]
    d1, d2, di = np.array(data_1), np.array(data_2), np.array(info, dtype=np.int32)
    trans = layout == "binTrans"
    name_m, descr_m = _text_matrix(names), _text_matrix(descr)
    mats = {
        "Aclass": ["Atrajectory", "1.1", "", layout],
        "name": name_m.T if trans else name_m,
        "description": descr_m.T if trans else descr_m,
        "dataInfo": di.T if trans else di,
        "data_1": d1 if trans else d1.T,
        "data_2": d2 if trans else d2.T,
    }
    return write_mat4(path, mats)
