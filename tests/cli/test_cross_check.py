"""A few pairs of the local FMI Cross-Check (issue 22; the whole tree is ``benchmarks/bench_cross_check.py``):
``wmr-cosim simulate FMU --fmi-type T --options-file OPT [--input-file IN]``, run as a user runs it
(a child process), reproduces every pair here that fmpy's ``simulate_fmu`` reproduces, and the
check itself (:func:`cross_check_tree.validate`) refuses results that must fail.

The FMUs were not written by the project's tool chain except MotorDriven (the project's own CS3 FMU):
hand-written C FMUs (FMI 3 aliases, arrays, a String at its start value, termination at an event,
a stiff diode bridge driven by the options file's RelTol) and a pythonfmu Co-Simulation FMU that
ends itself. The references are independent of both importers: the closed forms of the C files'
headers, SciPy Radau (rtol 1e-10) on the diode bridge written again in numpy, SciPy DOP853 (rtol
1e-10) on the plant written again from the physics. The band is the FMI Cross-Check's own
(``fmpy.util.validate_signal``: 10 % of the signal's range, 20 of 1000 samples in time), with no
outlier allowed, so the tolerance is the Cross-Check's, not one chosen here.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cross_check_tree import (Case, Options, cases, check, output_grid, read_reference, run_fmpy, run_wmr_cosim,
                              validate, write_tree)

#: The pairs run here (labels of :func:`cross_check_tree.cases`): one of each feature issue 22 lost.
PAIRS = ("string_io3 (FMI 3.0 ME)", "alias_inertia3 (FMI 3.0 ME)", "array_gain3 (FMI 3.0 ME)",
         "stair_stop3 (FMI 3.0 ME)", "diode_bridge (FMI 2.0 ME)", "Stopper2 (FMI 2.0 CS)", "MotorDriven (FMI 3.0 CS)")


@pytest.fixture(scope="module")
def tree(built_fmus, tmp_path_factory):
    """The pairs of :data:`PAIRS`, written in the Cross-Check's layout under a fresh folder. The diode
    bridge's Radau reference over its 0.1 s is the one tests/cosim/test_stiff_models.py compares with
    (``stiff_reference.shared_reference``: solved once per test run, 2.3 CPU-s)."""
    from conftest import FMU_DIR
    from stiff_reference import MODELS, shared_reference, solve

    def solution(name: str, stop: float):
        return shared_reference(tmp_path_factory, name) if stop == MODELS[name][1] else solve(MODELS[name][0], stop)

    selected = [c for c in cases(FMU_DIR, stiff_solution=solution) if c.label in PAIRS]
    assert sorted(c.label for c in selected) == sorted(PAIRS)
    base = tmp_path_factory.mktemp("cross_check")
    return write_tree(base / "fmus", selected, base / "scratch"), base


def test_wmr_cosim_reproduces_every_pair_fmpy_reproduces(tree):
    pairs, base = tree
    verdicts, ends = {}, {}
    for pair in pairs:
        # the tree's layout: FMI_<v>/<type>/<platform>/<tool>/<version>/<Model>/ with the four files
        assert pair.opt.is_file() and pair.ref.is_file() and pair.folder.parts[-6].startswith("FMI_")
        wmr = run_wmr_cosim(pair, base / "results")
        verdicts[pair.label] = check(pair, run_fmpy(pair)), check(pair, wmr)
        if wmr.columns is not None and pair.ref_kind != "scipy":
            ends[pair.label] = _end_mismatch(wmr.columns, read_reference(pair))
    # fmpy reproducing each pair is what makes it a pair that counts (and shows the reference is
    # one an established importer meets); wmr-cosim must then reproduce it too
    assert all(fmpy.passed for fmpy, _ in verdicts.values()), {k: v[0].why for k, v in verdicts.items() if not v[0].passed}
    lost = {label: wmr.why for label, (fmpy, wmr) in verdicts.items() if fmpy.passed and not wmr.passed}
    assert not lost, lost
    # the band (20 samples wide in time, 10 % of the range) hides a last row that repeats the row
    # before it (the stair's counter 9 at t = 9 s, where the FMU ended the run with 10): the last
    # row against the reference's, each signal within 1e-3 of its range (CVode and the CS FMUs'
    # error control at RelTol 1e-6 leave about 1e-5 there; one count of the counter is 1/9).
    # Not on MotorDriven: its reference ramps the voltages linearly inside each output interval,
    # where both importers hold them (fmpy's simulateME applies a continuous input once per
    # interval), so its pose ends 2e-3..4e-3 of its range off the reference in both
    assert not any(ends.values()), ends


def _end_mismatch(result, reference) -> list[str]:
    """The signals whose last value is off the reference's by more than 1e-3 of its range (or the
    time, by more than 1e-9 of the span)."""
    t_ref = reference["time"]
    if abs(result["time"][-1] - t_ref[-1]) > 1e-9 * (t_ref[-1] - t_ref[0]):
        return [f"time {result['time'][-1]} != {t_ref[-1]}"]
    return [name for name, y in reference.items() if name != "time"
            and abs(float(result[name][-1]) - float(y[-1])) > 1e-3 * max(float(np.ptp(y)), 1e-300)]


def _reference():
    """A reference of a decaying oscillation over 0..2 s (201 rows) and a counter (int64)."""
    t = np.linspace(0.0, 2.0, 201)
    return {"time": t, "y": np.exp(-t) * np.cos(2 * math.pi * t), "n": np.floor(2 * t).astype(np.int64)}


def _copy(cols):
    return {k: np.array(v, copy=True) for k, v in cols.items()}


def test_validate_accepts_the_reference_and_a_result_on_another_grid():
    ref = _reference()
    assert validate(_copy(ref), ref).passed
    t = np.linspace(0.0, 2.0, 77)                                    # another grid, same signal
    assert validate({"time": t, "y": np.exp(-t) * np.cos(2 * math.pi * t), "n": np.floor(2 * t).astype(np.int64)},
                    ref).passed


@pytest.mark.parametrize("spoil, why", [
    (lambda r: r["y"].__setitem__(57, np.nan), "y: not finite"),
    (lambda r: r["time"].__setitem__(3, np.inf), "time is not finite"),
    (lambda r: [r.__setitem__(k, v[:0]) for k, v in list(r.items())], "0 rows"),
    (lambda r: [r.__setitem__(k, v[:1]) for k, v in list(r.items())], "1 row"),
    (lambda r: [r.__setitem__(k, v[:190]) for k, v in list(r.items())], "before the reference's"),
    # one value off by 15 % of y's range (the band is 10 %): an outlier
    (lambda r: r["y"].__setitem__(120, r["y"][120] + 0.15 * np.ptp(r["y"])), "y: 1 outlier"),
    (lambda r: r.__setitem__("y", -r["y"]), "outlier"),                # a flipped sign
    (lambda r: r.__setitem__("n", r["n"] + 1), "n: "),                  # a counter one ahead
    (lambda r: r.pop("n"), "no column 'n'"),
])
def test_validate_refuses_data_that_must_fail(spoil, why):
    ref = _reference()
    result = _copy(ref)
    spoil(result)
    verdict = validate(result, ref)
    assert not verdict.passed and why in verdict.why, verdict


@pytest.mark.parametrize("bad", [
    {"y": np.zeros(3)},                                                  # no time
    {"time": np.linspace(0, 2, 201), "y": np.zeros(200), "n": np.zeros(201)},   # lengths that differ
])
def test_validate_refuses_a_malformed_result(bad):
    with pytest.raises(ValueError):
        validate(bad, _reference())


def test_validate_refuses_a_reference_of_one_row():
    ref = {k: v[:1] for k, v in _reference().items()}
    with pytest.raises(ValueError, match="fewer than two rows"):
        validate(_reference(), ref)


def test_the_tree_refuses_a_reference_that_fails_its_own_band(tmp_path):
    """A peak one output interval wide in a 1001-row reference is narrower than validate_signal's
    1000-sample resampling, so no importer could be judged on it (Van der Pol's x2 at its fold):
    write_tree refuses to write such a reference instead of counting every importer as failing."""
    from c_fmus import build_c_fmu

    fmu = build_c_fmu("bouncing_ball", tmp_path)
    options = Options(0.0, 3.0, 3e-3, 1e-6)

    def spiky(f, o, table):
        t = output_grid(o)
        h = np.zeros(t.size)
        h[t.size // 2 + 1] = 1.0
        return t, {"h": h}

    case = Case("spike", "2.0", "ModelExchange", "test", lambda scratch: fmu, options, None, spiky, "analytic")
    with pytest.raises(ValueError, match="fails its own band"):
        write_tree(tmp_path / "tree", [case], tmp_path / "scratch")
