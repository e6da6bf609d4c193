"""The strict reader of simulate's input CSV (issue 26): each file here must fail in one line naming
the file, the line and the cause, or must read to the numbers written in it (compared against the
numbers the test wrote, an independent source)."""

from __future__ import annotations

import os
import threading

import numpy as np
import pytest

from orchestrate.errors import WmrCosimError
from orchestrate.results import input_file as inp
from orchestrate.results.input_file import InputFileError, read_input_file


def _write(tmp_path, text, name="in.csv", mode="w"):
    p = tmp_path / name
    if mode == "wb":
        p.write_bytes(text)
    else:
        p.write_text(text)
    return p


@pytest.mark.parametrize("text, needle", [
    ("time,u\n0,1\nnan,2\n", "line 3, time: 'nan' is not a finite number"),
    ("time,u\n0,1\n2,2\n1,3\n", "line 4: time 1 is before the time 2 of line 3"),
    ("time,u,u\n0,1,2\n", "column 'u' appears twice (columns 2 and 3)"),
    ("time,u\n0,1_000\n", "line 2, column 'u': '1_000' is not a number (digit separators"),
    ("time,u\n0,1e400\n", "line 2, column 'u': '1e400' is not a finite number"),
    ("time,u\n0,inf\n", "'inf' is not a finite number"),
    ("time,u\n0,1\n1\n", "line 3: 1 values for 2 columns"),
    ("t,u\n0,1\n", "line 1: the first line must be 'time,NAME,...'"),
    ("time\n0\n", "the first line must be 'time,NAME,...'"),
    ("time,,u\n0,1,2\n", "column 2 has no name"),
    ("", "the file is empty"),
    ("time,u\n", "no rows after the header"),
    ("time,u\n0,1\n1_0,2\n", "line 3, time: '1_0' is not a number"),
    ("time,u\n0,1\nabc,2\n", "line 3, time: 'abc' is not a number"),
    ("time,u\n0,1\ntrue,2\n", "line 3, time: 'true' is not a number"),
])
def test_bad_input_files_fail_in_one_line_naming_the_cause(tmp_path, text, needle):
    p = _write(tmp_path, text)
    with pytest.raises(InputFileError) as e:
        read_input_file(p)
    msg = str(e.value)
    assert needle in msg and "\n" not in msg and str(p) in msg
    assert isinstance(e.value, WmrCosimError)


def test_non_utf8_names_the_line(tmp_path):
    p = _write(tmp_path, b"time,u\n0,1\n1,\xff\n", mode="wb")
    with pytest.raises(InputFileError, match=r"line 3: not UTF-8"):
        read_input_file(p)


def test_a_bom_header_is_taken_and_values_read_exactly(tmp_path):
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.0, 1.0, 9000))          # more rows than one block (4096)
    u = rng.normal(size=t.size)
    body = "".join(f"{float(a)!r},{float(b)!r},true\n" for a, b in zip(t, u))
    p = _write(tmp_path, ("\ufefftime,u,flag\n# a comment\n\n" + body).encode("utf-8"), mode="wb")
    table = read_input_file(p)
    assert set(table) == {"u", "flag"}
    np.testing.assert_array_equal(table["u"][0], t)      # repr round-trips floats exactly
    np.testing.assert_array_equal(table["u"][1], u)
    np.testing.assert_array_equal(table["flag"][1], np.ones(t.size))


def test_a_repeated_time_is_a_step_and_text_columns_are_kept(tmp_path):
    p = _write(tmp_path, "time,u,arr\n0,1,1 2\n1,2,3 4\n1,5,5 6\n")
    table = read_input_file(p)
    np.testing.assert_array_equal(table["u"][0], [0, 1, 1])
    np.testing.assert_array_equal(table["u"][1], [1, 2, 5])
    assert list(table["arr"][1]) == ["1 2", "3 4", "5 6"]


def test_a_decreasing_time_across_blocks_is_found(tmp_path, monkeypatch):
    # Blocks of 3 rows: [header, 0, 1], [2, 3, 4], [3.5]: the decrease is from the last row of one
    # block to the first of the next, and within a block ([2, 3, 2.5]).
    monkeypatch.setattr(inp, "_BLOCK_ROWS", 3)
    p = _write(tmp_path, "time,u\n0,0\n1,0\n2,0\n3,0\n4,0\n3.5,0\n")
    with pytest.raises(InputFileError, match=r"line 7: time 3.5 is before the time 4 of line 6"):
        read_input_file(p)
    p = _write(tmp_path, "time,u\n0,0\n1,0\n2,0\n3,0\n2.5,0\n")
    with pytest.raises(InputFileError, match=r"line 6: time 2.5 is before the time 3 of line 5"):
        read_input_file(p)


def test_a_fifo_is_refused_without_hanging(tmp_path):
    fifo = tmp_path / "in.fifo"
    os.mkfifo(fifo)
    result = {}

    def read():
        try:
            read_input_file(fifo)
        except InputFileError as exc:
            result["msg"] = str(exc)
    th = threading.Thread(target=read, daemon=True)
    th.start()
    th.join(5.0)          # a blocking open of a FIFO with no writer would never return
    assert not th.is_alive(), "reading a FIFO hung"
    assert result["msg"] == f"input file {fifo} is not a regular file (a FIFO)"


def test_dev_zero_and_a_folder_are_refused(tmp_path):
    with pytest.raises(InputFileError, match=r"is not a regular file \(a character device\)"):
        read_input_file("/dev/zero")
    with pytest.raises(InputFileError, match=r"is not a regular file \(a folder\)"):
        read_input_file(tmp_path)
    with pytest.raises(InputFileError, match="input file not found"):
        read_input_file(tmp_path / "nope.csv")


def test_a_file_over_the_size_cap_is_refused_before_reading(tmp_path, monkeypatch):
    p = _write(tmp_path, "time,u\n" + "0,1\n" * 100)
    monkeypatch.setattr(inp, "MAX_INPUT_BYTES", 64)
    with pytest.raises(InputFileError, match=r"is larger than 64 bytes \(407\)"):
        read_input_file(p)
