"""Records of ``wmr-cosim run`` against reference records, within tubes that a change of rounding stays in.

The references (``data/reference/<id>.csv``, taken by ``reference_records.py``) are every 20th row and
the last of the records that ``test_records_pinned.py`` pinned by SHA-256 up to this change: they were
taken from the tree whose records still had those hashes. Each run is compared at the same rows: its
time column exactly, every other column within ``rel`` of that column's range in the reference.

Why those tubes. A refactor that reorders floating-point operations (e.g. one scaling of (14)-(16)
instead of two) perturbs every step by about one unit in the last place. Measured here: perturbing
the start pose by one ulp (``--initial`` with x = -1 moved to the next double either side) moves these
records by at most 1.2e-13 of a signal's range on the adaptive cases (``bsc``; 6.3e-14 ``cont``,
1.5e-15 ``cs2`` and ``eng``) and 8e-15 on the fixed-step ones (``bs``; <= 4.2e-16 ``aicardi``,
``tee``, ``mm``), so a perturbation at each of the <= 3000 steps stays below ~4e-10 of the range, and
below ~1e-11 at each of the 1000 fixed steps. ``FIXED`` = 1e-9 is a hundred times the latter. A column
whose range is rounding residue (``cs``'s ``alpha``: zero but for 3.7e-12, which one ulp of the start moves
by 4.4e-16, 1.2e-4 of that range) is compared as a constant, within ``rel`` of max(|value|, 1): a tube of
its own range would be 1e-21 absolute, bit-identity, failing on any change of rounding. The cases on
an error-controlled integrator (DOPRI5 in the CS FMUs at 1e-9, DOP853 at 1e-10 in continuous mode) may
also flip a step-size decision, which moves the record by about the error the solver accepts (its
tolerance times the state's scale): ``ADAPTIVE`` = 1e-7 is a hundred times the tolerance. A change of
the law, the hold or the step moves these records by 1e-4 to 1 of the range (the mutations of
DEVELOPERS.md: an advance over h/2, a dropped factor), far outside either tube.

Bit-identity is itself the feature of the C loop against the Python loop and of the compiled kernel
against the Python law: those cases keep their hashes in ``test_records_pinned.py``.
"""

from __future__ import annotations

import io

import numpy as np
import pytest

from reference_records import CASES, DATA, kept_lines, run_case

#: Half-width of the tube as a fraction of each signal's range in the reference (module docstring).
FIXED = 1e-9
ADAPTIVE = 1e-7
#: The cases whose plant or mode controls its error (a step-size decision may flip).
ADAPTIVE_CASES = {"cs2", "cont", "eng", "bsc"}


def read(text_lines: list[str]) -> tuple[list[str], np.ndarray]:
    names = text_lines[0].split(",")
    return names, np.loadtxt(io.StringIO("\n".join(text_lines[1:])), delimiter=",", ndmin=2)


def outside_tube(names: list[str], got: np.ndarray, ref: np.ndarray, rel: float) -> list[str]:
    """The columns of ``got`` outside the tube around ``ref`` (time must match exactly), with the
    worst deviation as a fraction of the reference's range."""
    if got.shape != ref.shape:
        return [f"shape {got.shape} != reference {ref.shape}"]
    if ref.ndim != 2 or len(ref) == 0:
        return ["no rows"]                                      # nothing compared is no pass
    if ref.shape[1] != len(names):
        return [f"{ref.shape[1]} columns, {len(names)} names"]  # a column without a name would go unchecked
    bad = [] if np.array_equal(got[:, 0], ref[:, 0]) else ["time"]
    span = np.ptp(ref, axis=0)
    size = np.maximum(np.abs(ref).max(axis=0), 1.0)
    # a column whose whole range is below 1e-9 of its size (cs's alpha: 3.6e-12, the law's rounding
    # residue) is compared as a constant, relative to its size: its range would ask for 1e-21 absolute,
    # bit-identity, not a tube; every other column keeps its range
    scale = np.where(span > 1e-9 * size, span, size)
    dev = np.abs(got - ref).max(axis=0) / scale
    bad += [f"{names[j]} ({dev[j]:.2e} of its range)" for j in range(1, len(names))
            if not dev[j] <= rel]                              # NaN fails too
    return bad


@pytest.mark.parametrize("case_id", list(CASES))
def test_record_is_inside_the_tube_around_its_reference(built_fmus, tmp_path, case_id):
    code, text = run_case(case_id, tmp_path / "out")
    assert code == CASES[case_id][1]
    names, got = read(kept_lines(text))
    ref_names, ref = read((DATA / f"{case_id}.csv").read_text().splitlines())
    assert names == ref_names
    assert outside_tube(names, got, ref, ADAPTIVE if case_id in ADAPTIVE_CASES else FIXED) == []


def test_the_tube_check_fails_on_what_it_must():
    names = ["time", "x", "v"]
    ref = np.array([[0.0, 1.0, 0.0], [0.2, 0.5, 2.0], [0.4, 0.0, 1.0]])
    assert outside_tube(names, ref.copy(), ref, 1e-9) == []
    shifted = ref.copy(); shifted[1, 1] += 2e-9                 # 2e-9 of x's range 1
    assert outside_tube(names, shifted, ref, 1e-9) == ["x (2.00e-09 of its range)"]
    assert outside_tube(names, shifted, ref, 1e-8) == []
    nan = ref.copy(); nan[2, 2] = np.nan
    assert outside_tube(names, nan, ref, 1.0) == ["v (nan of its range)"]
    late = ref.copy(); late[2, 0] = 0.41
    assert outside_tube(names, late, ref, 1.0) == ["time"]
    assert outside_tube(names, ref[:2], ref, 1.0) == ["shape (2, 3) != reference (3, 3)"]
    assert outside_tube(names, ref[:1], ref[:1], 1e-9) == []   # one row: a constant column's scale is its size
    one = ref[:1].copy(); one[0, 1] += 2e-9                     # one row: scale max(|x|, 1) = 1
    assert outside_tube(names, one, ref[:1], 1e-9) == ["x (2.00e-09 of its range)"]
    assert outside_tube(names, ref[:0], ref[:0], 1.0) == ["no rows"]
    assert outside_tube(names, ref[:, :2], ref, 1.0) == ["shape (3, 2) != reference (3, 3)"]   # a column missing
    assert outside_tube(names[:2], ref, ref, 1.0) == ["3 columns, 2 names"]
    residue = np.column_stack([ref, [0.0, 3e-12, 1e-12]]); names4 = names + ["alpha"]
    moved = residue.copy(); moved[1, 3] += 4e-16                # rounding residue moved by a few ulps: in
    assert outside_tube(names4, moved, residue, 1e-9) == []
    moved[1, 3] += 2e-9                                         # by 2e-9 of its size 1: out
    assert outside_tube(names4, moved, residue, 1e-9) == ["alpha (2.00e-09 of its range)"]
    inf = ref.copy(); inf[0, 1] = np.inf
    assert outside_tube(names, inf, ref, 1.0) == ["x (inf of its range)"]
    nan_ref = ref.copy(); nan_ref[0, 2] = np.nan                # a NaN in the reference fails too
    assert outside_tube(names, nan_ref.copy(), nan_ref, 1.0) == ["v (nan of its range)"]
