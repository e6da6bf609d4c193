"""Reference files: FMI cross-check CSV and Dymola/OpenModelica MAT v4 round trips.

Independent implementations check the writers and readers: fmpy.util.read_csv reads
our CSV, scipy.io.loadmat reads our MAT files, and scipy.io.savemat (format 4) writes
Dymola-layout files that our reader must decode.
"""

from __future__ import annotations

import struct

import numpy as np
import pytest
import scipy.io
from fmpy.util import read_csv

from orchestrate.results.reference_io import (ReferenceFormatError, read_cross_check_csv, read_dymola_mat, read_mat4,
                                      read_reference, write_cross_check_csv, write_dymola_mat)
from orchestrate.results.result import SimulationResult

T = np.linspace(0.0, 2.0, 21)
SIGNALS = {"chassis.x": np.cos(T), "body.phi": np.sin(3 * T) * 1e-7 + 1e3, "u[1]": T ** 2, "a,b": -T}


# -- cross-check CSV ----------------------------------------------------------------------------

def test_csv_round_trip_is_exact(tmp_path):
    p = write_cross_check_csv(tmp_path / "ref.csv", T, SIGNALS)
    assert p.read_text().splitlines()[0] == '"time","chassis.x","body.phi","u[1]","a,b"'
    ref = read_cross_check_csv(p)
    np.testing.assert_array_equal(ref.time, T)  # repr() floats round-trip exactly
    assert ref.names == tuple(SIGNALS)
    for name, values in SIGNALS.items():
        np.testing.assert_array_equal(ref.signals[name], values)


def test_fmpy_reads_our_csv(tmp_path):
    """fmpy's cross-check reader (independent; it cannot take commas in names) agrees."""
    signals = {k: v for k, v in SIGNALS.items() if "," not in k}
    p = write_cross_check_csv(tmp_path / "ref.csv", T, signals)
    traj = read_csv(p)
    assert traj.dtype.names == ("time", *signals)
    for name, values in signals.items():
        np.testing.assert_array_equal(traj[name], values)


def test_rules_example_with_event_is_read(tmp_path):
    """The example of FMI-CROSS-CHECK-RULES Appendix B: a repeated time point marks an event."""
    p = tmp_path / "example.csv"
    p.write_text('"time","input[1]","input[2]"\n0.0,1,-1.5\n0.5,1,-2.1\n0.5,2,-2.1\n1.0,2,-2.1\n')
    ref = read_reference(p)
    np.testing.assert_array_equal(ref.time, [0, 0.5, 0.5, 1.0])
    np.testing.assert_array_equal(ref.signals["input[1]"], [1, 1, 2, 2])
    np.testing.assert_array_equal(ref.signals["input[2]"], [-1.5, -2.1, -2.1, -2.1])


def test_project_result_csv_is_readable(tmp_path):
    res = SimulationResult(("time", "x", "theta"), np.column_stack([T, np.cos(T), T / 3]))
    ref = read_cross_check_csv(res.to_csv(tmp_path / "result.csv"))
    np.testing.assert_array_equal(ref.signals["theta"], T / 3)


@pytest.mark.parametrize("text, cause", [
    ('"t","x"\n0,1\n', "first column is 't', must be 'time'"),
    ('"time","x"\n0,1\n1,2,3\n', "line 3 has 3 values for 2 columns"),
    ('"time","x"\n0,1\n1,true\n', "line 3: 'true' is not a number"),
    ('"time","x"\n0,1\n1,2\n0.5,3\n', "time decreases at line 4"),
    ('"time","x","x"\n0,1,1\n', "x appear twice"),
    ('"time","x",\n0,1,\n', "empty column name"),
    ('"time","x"\n', "no data lines"),
    ("", "empty file"),
])
def test_bad_csv_is_one_line_error(tmp_path, text, cause):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(ReferenceFormatError) as info:
        read_cross_check_csv(p)
    assert cause in str(info.value) and "\n" not in str(info.value) and str(p) in str(info.value)


def test_csv_writer_refuses_non_finite(tmp_path):
    with pytest.raises(ReferenceFormatError, match="non-finite"):
        write_cross_check_csv(tmp_path / "nan.csv", [0, 1], {"x": [0, np.nan]})


# -- MAT v4, Dymola layout ------------------------------------------------------------------------

@pytest.mark.parametrize("layout", ["binTrans", "binNormal"])
def test_mat_round_trip_with_negated_alias_and_constants(tmp_path, layout):
    p = write_dymola_mat(tmp_path / "res.mat", T, {"chassis.x": np.cos(T), "u[1]": T ** 2},
                         constants={"L": 0.25}, aliases={"minus_x": ("chassis.x", -1), "same_u": ("u[1]", 1)},
                         descriptions={"chassis.x": "x position [m]"}, layout=layout)
    ref = read_reference(p)
    np.testing.assert_array_equal(ref.time, T)
    np.testing.assert_array_equal(ref.signals["chassis.x"], np.cos(T))
    np.testing.assert_array_equal(ref.signals["minus_x"], -np.cos(T))
    np.testing.assert_array_equal(ref.signals["same_u"], T ** 2)
    np.testing.assert_array_equal(ref.signals["L"], np.full(T.shape, 0.25))
    assert ref.descriptions["chassis.x"] == "x position [m]"
    assert "time" not in ref.signals


def test_scipy_reads_our_mat_in_dymola_layout(tmp_path):
    """Layout check with scipy's independent MAT v4 reader: binTrans stores one name per column,
    dataInfo as 4 x n, data_2 as (1 + signals) x time points, negated alias as a negative row."""
    p = write_dymola_mat(tmp_path / "res.mat", T, {"x": np.cos(T)}, constants={"L": 0.25},
                         aliases={"minus_x": ("x", -1)})
    m = scipy.io.loadmat(p, chars_as_strings=False)
    aclass = ["".join(r).rstrip() for r in m["Aclass"]]
    assert aclass == ["Atrajectory", "1.1", "", "binTrans"]
    names = ["".join(c).rstrip() for c in m["name"].T]
    assert names == ["time", "L", "x", "minus_x"]
    np.testing.assert_array_equal(m["dataInfo"][:2], [[0, 1, 2, 2], [1, 2, 2, -2]])
    np.testing.assert_array_equal(m["data_2"], np.vstack([T, np.cos(T)]))
    np.testing.assert_array_equal(m["data_1"], [[T[0], T[-1]], [0.25, 0.25]])
    for key, value in read_mat4(p).items():  # our container reader agrees matrix by matrix
        theirs = m[key]
        if theirs.dtype.kind == "U":
            theirs = np.vectorize(ord)(theirs)
        np.testing.assert_array_equal(value, theirs)


def _chars(rows: list[str], by_columns: bool) -> np.ndarray:
    """A character matrix, one string per row or per column. (Contiguous: scipy's v4 writer
    scrambles a transposed *view* of a character array.)"""
    width = max(1, *map(len, rows))
    m = np.array([list(r.ljust(width)) for r in rows])
    return np.ascontiguousarray(m.T if by_columns else m)


def test_reads_dymola_layout_written_by_scipy(tmp_path):
    """An independent writer (scipy.io.savemat, MAT v4) in the binTrans layout of dsres.mat."""
    t = np.linspace(0, 1, 6)
    p = tmp_path / "dsres.mat"
    scipy.io.savemat(p, {
        "Aclass": _chars(["Atrajectory", "1.1", " ", "binTrans"], by_columns=False),
        "name": _chars(["Time", "robot.theta", "der(robot.theta)", "k", "neg_theta"], by_columns=True),
        "description": _chars(["Time in [s]", "heading [rad]", " ", "gain", " "], by_columns=True),
        "dataInfo": np.array([[0, 2, 2, 1, 2], [1, 2, 3, 2, -2], [0, 0, 0, 0, 0], [-1, -1, -1, 0, -1]], dtype=np.int32),
        "data_1": np.array([[0.0, 1.0], [3.0, 3.0]]),
        "data_2": np.vstack([t, t ** 2, 2 * t]),
    }, format="4")
    ref = read_dymola_mat(p)
    assert set(ref.signals) == {"robot.theta", "der(robot.theta)", "k", "neg_theta"}
    np.testing.assert_array_equal(ref.signals["robot.theta"], t ** 2)
    np.testing.assert_array_equal(ref.signals["neg_theta"], -t ** 2)
    np.testing.assert_array_equal(ref.signals["k"], np.full(6, 3.0))
    assert ref.descriptions["robot.theta"] == "heading [rad]"


def _write_mat4_raw(path, matrices, order: str, float_code: int) -> None:
    """A second MAT v4 writer for byte orders and precisions ours does not write (M=1: big-endian)."""
    m_digit = 1000 if order == ">" else 0
    with open(path, "wb") as f:
        for name, (matrix, kind) in matrices.items():
            matrix = np.atleast_2d(matrix)
            if kind == "text":
                p_digit, t_digit, dtype = 5, 1, "u1"
            elif kind == "int":
                p_digit, t_digit, dtype = 2, 0, "i4"
            else:
                p_digit, t_digit, dtype = float_code, 0, "f8" if float_code == 0 else "f4"
            f.write(struct.pack(order + "5i", m_digit + 10 * p_digit + t_digit, matrix.shape[0], matrix.shape[1], 0, len(name) + 1))
            f.write(name.encode() + b"\0")
            f.write(np.asarray(matrix.T, dtype=order + dtype).tobytes())


@pytest.mark.parametrize("order, float_code", [(">", 0), ("<", 1), (">", 1)])
def test_big_endian_and_float32_files(tmp_path, order, float_code):
    """Dymola stores data_2 as float32 unless told otherwise; some writers are big-endian."""
    t = np.linspace(0, 1, 5)
    text = lambda rows, cols: np.vectorize(ord)(_chars(rows, cols))  # noqa: E731
    p = tmp_path / "raw.mat"
    _write_mat4_raw(p, {
        "Aclass": (text(["Atrajectory", "1.1", " ", "binNormal"], False), "text"),
        "name": (text(["time", "x", "y"], False), "text"),
        "description": (text(["", "", ""], False), "text"),
        "dataInfo": (np.array([[0, 1, 0, -1], [2, 2, 0, -1], [2, -3, 0, -1]]), "int"),
        "data_1": (np.array([[0.0], [1.0]]), "float"),
        "data_2": (np.column_stack([t, 0.5 * t, 0.25 + t]), "float"),  # binNormal: time points x variables
    }, order, float_code)
    ref = read_dymola_mat(p)
    np.testing.assert_allclose(ref.signals["x"], 0.5 * t, rtol=0, atol=0 if float_code == 0 else 1e-7)
    np.testing.assert_allclose(ref.signals["y"], -(0.25 + t), rtol=0, atol=0 if float_code == 0 else 1e-7)


@pytest.mark.parametrize("make, cause", [
    (lambda p: scipy.io.savemat(p, {"x": np.eye(2)}), "MAT v5/v7"),
    (lambda p: scipy.io.savemat(p, {"x": np.eye(2)}, format="4"), "no 'Aclass' matrix"),
    (lambda p: p.write_bytes(b"\x00" * 7), "truncated"),
    (lambda p: p.write_bytes(b"\xff" * 40), "not a MAT v4 file"),
])
def test_bad_mat_files(tmp_path, make, cause):
    p = tmp_path / "bad.mat"
    make(p)
    with pytest.raises(ReferenceFormatError) as info:
        read_reference(p)
    assert cause in str(info.value) and "\n" not in str(info.value)


def test_out_of_range_row_is_reported(tmp_path):
    p = write_dymola_mat(tmp_path / "res.mat", T, {"x": T})
    mats = read_mat4(p)
    info = mats["dataInfo"].copy()
    info[1, 1] = 7  # x now points to row 7 of data_2, which has 2 rows
    from orchestrate.results.reference_io import write_mat4

    write_mat4(p, mats | {"dataInfo": info})
    with pytest.raises(ReferenceFormatError, match="'x' refers to row 7 of data_2, which has 2"):
        read_dymola_mat(p)


def test_unknown_suffix(tmp_path):
    with pytest.raises(ReferenceFormatError, match="need .csv or .mat"):
        read_reference(tmp_path / "ref.txt")
