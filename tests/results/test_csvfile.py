"""The result.csv writer: byte for byte what ``csv.writer`` + ``repr(float(v))`` writes (the format the
pinned records hash), values read back bit for bit, a file cut short read up to its last complete row,
and the Ryu tables of the C formatter recomputed here from exact integer arithmetic."""

from __future__ import annotations

import csv
import io
import re
from pathlib import Path

import numpy as np
import pytest

from orchestrate.results.csvfile import header_text, native_formatter, read_csv, rows_bytes, rows_text

TABLES = Path(__file__).resolve().parents[2] / "orchestrate" / "results" / "c" / "ryu_tables.h"


def reference_bytes(rows: np.ndarray) -> bytes:
    """The writer before issue 15: one ``repr`` per value through ``csv.writer``."""
    f = io.StringIO()
    w = csv.writer(f)
    for row in rows:
        w.writerow([repr(float(v)) for v in row])
    return f.getvalue().encode()


def _hard_values(rng) -> np.ndarray:
    """Every binade, powers of ten and their neighbours, subnormals, the format's switch points."""
    v = [0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 2.225073858507201e-308, 1.7976931348623157e308,
         1e16, 1e15, 9999999999999998.0, 1e-4, 1e-5, 0.3, 2 / 3, 1 / 3, 123456789012345678.0, 2.0 ** 53, 2.0 ** 54 + 2,
         9007199254740993.0, 0.1 + 0.2, 1.5e-323, np.nan, np.inf, -np.inf]
    v += list(10.0 ** np.arange(-323, 309)) + list(2.0 ** np.arange(-1074, 1024))
    v += list(rng.standard_normal(200_000) * 10.0 ** rng.integers(-300, 300, 200_000))
    v += list(np.arange(20_000) * 1e-3) + list(np.arange(20_000) * 0.01)   # the time column
    v = np.array(v)
    with np.errstate(over="ignore"):
        v = np.concatenate([v, np.nextafter(v, np.inf), np.nextafter(v, -np.inf)])
    return v[: len(v) // 13 * 13].reshape(-1, 13)


def _end_of_row(text: bytes, n: int) -> int:
    """The offset just past the ``n``-th CRLF of ``text`` (all of it if it has fewer rows)."""
    end = 0
    for _ in range(n):
        at = text.find(b"\r\n", end)
        if at < 0:
            return len(text)
        end = at + 2
    return end


@pytest.mark.parametrize("kind", ["random bit patterns", "hard values"])
def test_writer_bytes_are_csv_writer_with_repr(kind):
    rng = np.random.default_rng(15)
    rows = (rng.integers(0, 2 ** 64, size=(200_000, 10), dtype=np.uint64).view(np.float64)
            if kind == "random bit patterns" else _hard_values(rng))
    ref = reference_bytes(rows)
    assert native_formatter() is not None, "gcc is part of the set-up: the C formatter must build"
    assert rows_bytes(rows) == ref
    # the fallback without gcc: Python's own repr of the nested list, the reference's repr, so no value can
    # come out differently -- what it can get wrong is the layout (separators, line ends), the same for every
    # row. All of the hard values (every binade, subnormals, nan, inf); of the random bit patterns the first
    # 10 000 rows: a repr per value of all 200 000 (4 CPU-s) only repeated the reference's own repr.
    fallback_rows = len(rows) if kind == "hard values" else 10_000
    assert rows_text(rows[:fallback_rows]).encode() == ref[:_end_of_row(ref, fallback_rows)]


def test_values_read_back_bit_for_bit(tmp_path):
    rng = np.random.default_rng(7)
    rows = np.concatenate([rng.standard_normal((5000, 13)) * 10.0 ** rng.integers(-20, 20, (5000, 13)),
                           _hard_values(rng)[:5000]])
    rows = rows[np.all(np.isfinite(rows), axis=1)]
    path = tmp_path / "r.csv"
    path.write_bytes(header_text([f"c{i}" for i in range(13)]).encode() + rows_bytes(rows))
    names, back = read_csv(path)
    assert names == tuple(f"c{i}" for i in range(13))
    assert np.array_equal(back.view(np.uint64), rows.view(np.uint64))


def test_a_file_cut_short_reads_up_to_its_last_complete_row(tmp_path):
    rows = np.arange(60.0).reshape(6, 10) / 7
    full = header_text([f"c{i}" for i in range(10)]).encode() + rows_bytes(rows)
    path = tmp_path / "r.csv"
    for cut in range(len(full) - 40, len(full) + 1):
        path.write_bytes(full[:cut])
        _, back = read_csv(path)
        complete = full[:cut].count(b"\n") - 1
        assert np.array_equal(back, rows[:complete]), cut


def test_ryu_tables_are_the_exact_powers_of_five():
    text = TABLES.read_text()
    inv_text, pos_text = text.split("RYU_POW5_SPLIT[RYU_POW5_TABLE_SIZE]")
    parse = lambda t: [int(lo) + (int(hi) << 64) for lo, hi in re.findall(r"\{(\d+)u, (\d+)u\}", t)]  # noqa: E731
    inv, pos = parse(inv_text), parse(pos_text)
    assert len(inv) == 342 and len(pos) == 326
    for q, v in enumerate(inv):
        p = 5 ** q
        assert v == (1 << (p.bit_length() - 1 + 125)) // p + 1, q
    for i, v in enumerate(pos):
        p = 5 ** i
        s = p.bit_length() - 125
        assert v == (p >> s if s >= 0 else p << -s), i
