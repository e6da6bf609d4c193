"""CompiledDixonRegulator (C kernel) against the Python DixonRegulator: same numbers, same errors."""

from __future__ import annotations

import ctypes
import math
import pickle

import numpy as np
import pytest

from orchestrate import native_build
from orchestrate.controllers.dixon import compiled as dc
from orchestrate.controllers.dixon.regulator import DixonRegulator, MeasurementError, SetpointError
from orchestrate.controllers.dixon.compiled import CompiledDixonRegulator, KernelBuildError
from orchestrate.controllers.dixon.gains import DixonGains, GainError

BACKENDS = ["extension", "ctypes"] if native_build.python_include() is not None else ["ctypes"]
GAINS = [DixonGains(), DixonGains(delta_min=0.0), DixonGains(k=1.3, alpha0=0.4, alpha1=0.3, delta_min=0.05, phase0=2.0),
         DixonGains(k=0.7, alpha0=1.0, alpha1=0.3, delta_min=0.0, phase0=-1.0)]
SETPOINT = (0.7, -1.2, 0.4)
TOL = dict(rtol=1e-12, atol=1e-12)


def _close(a, b):
    np.testing.assert_allclose(np.asarray(b, float), np.asarray(a, float), **TOL)


def _cases(rng, n):
    """(t, pose, phase, h): t up to 120 s, near and far poses, theta~ = +-pi, h = 0 and long steps."""
    for i in range(n):
        t = float(rng.choice([0.0, rng.uniform(0, 1), rng.uniform(0, 120), 120.0]))
        scale = rng.choice([1e-6, 0.3, 2.0, 50.0, 1e3])
        pose = np.array(SETPOINT) + rng.normal(size=3) * scale
        if i % 7 == 0:
            pose[2] = SETPOINT[2] + rng.choice([math.pi, -math.pi])
        if i % 11 == 0:
            pose[:2] = SETPOINT[:2]            # w = 0 when theta~ = 0 ... or z1 z2 = 0
            pose[2] = SETPOINT[2]
        phase = np.array([rng.uniform(-50, 50)])
        h = float(rng.choice([0.0, 1e-3, rng.uniform(0, 0.2), 5.0]))
        yield t, pose, phase, h


#: Random points of :func:`test_identical_to_python_on_random_points`, one list per gain set.
N_RANDOM = 3000


def _random_calls(reg, cases) -> list[np.ndarray]:
    """The call sequence the random-points test makes on ``reg``, as a list of output arrays (copies).

    The master's order: signals, then advance at the same (t, pose); then a cache miss. The same
    sequence on the Python and on the compiled regulator, so element ``i`` of the two lists pairs up.
    """
    got: list[np.ndarray] = []
    for t, pose, phase, h in cases:
        out = np.empty(9)
        assert reg.signals(t, pose, phase, out=out) is out
        got.append(out)
        got.append(np.array(reg.advance(t, h, pose, phase), float))
        got.append(np.array(reg.derivative(t, pose, phase), float))
        t2 = t + 0.37
        got.append(np.array(reg.advance(t2, h, pose, phase), float))
        got.append(np.array(reg.advance(t2, 2 * h, pose, phase), float))
        got.append(np.array(reg.derivative(t2 + 1, pose, phase), float))
    return got


@pytest.fixture(scope="module")
def random_points():
    """``(cases, get)``: the :data:`N_RANDOM` points of :func:`_cases` (seed 1) drawn once, and ``get(i)``
    the Python regulator's answers on them for ``GAINS[i]``, computed once and compared with each backend.
    Both are deterministic (the same seed, the same call order, a fresh regulator): drawing the points
    (``rng.choice``) and the Python side were 60 % and 20 % of the test's time, repeated per backend."""
    cases = list(_cases(np.random.default_rng(1), N_RANDOM))
    cache: dict[int, list[np.ndarray]] = {}

    def get(i: int) -> list[np.ndarray]:
        if i not in cache:
            cache[i] = _random_calls(DixonRegulator(GAINS[i], SETPOINT), cases)
        return cache[i]

    return cases, get


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("gains", GAINS, ids=lambda g: f"k{g.k}-dmin{g.delta_min}")
def test_identical_to_python_on_random_points(gains, backend, random_points):
    cases, python_answers = random_points
    py_calls = python_answers(GAINS.index(gains))
    cc_calls = _random_calls(CompiledDixonRegulator(gains, SETPOINT, backend=backend), cases)
    assert len(cc_calls) == len(py_calls) == 6 * N_RANDOM
    # each pair of the same shape ((9,) rows, (1,) phases), every element within TOL, in one assert_allclose
    shapes = [(a.shape, b.shape) for a, b in zip(py_calls, cc_calls) if a.shape != b.shape]
    assert not shapes, shapes[:3]
    np.testing.assert_allclose(np.concatenate(cc_calls), np.concatenate(py_calls), **TOL)


@pytest.mark.parametrize("backend", BACKENDS)
def test_bit_identical_on_a_sampled_sequence(backend):
    """The cached increment of signals() is the one advance() would compute: same bits as Python."""
    g = DixonGains()
    py, cc = DixonRegulator(g, SETPOINT), CompiledDixonRegulator(g, SETPOINT, sample_time=0.01, backend=backend)
    xp, xq = py.initial_state(), cc.initial_state()
    pose = np.array([-1.0, -1.0, 1.5])
    for i in range(500):
        t = i * 0.01
        a, b = py.signals(t, pose, xp, np.empty(9)), cc.signals(t, pose, xq, np.empty(9))
        assert np.array_equal(a, b)
        xp, xq = py.advance(t, 0.01, pose, xp), cc.advance(t, 0.01, pose, xq)
        assert xp[0] == xq[0] and xq.shape == (1,) and xq.dtype == float
        pose = pose + 0.01 * np.array([a[0] * math.cos(pose[2]), a[0] * math.sin(pose[2]), a[1]])


@pytest.mark.parametrize("backend", BACKENDS)
def test_input_kinds(backend):
    """Lists, tuples, int and strided arrays work as for the Python class."""
    py, cc = DixonRegulator(setpoint=SETPOINT), CompiledDixonRegulator(setpoint=SETPOINT, backend=backend)
    pose = [1, 2.5, -0.5]
    a = py.signals(3.0, pose, [0.2])
    _close(a, cc.signals(3.0, pose, [0.2]))
    _close(a, cc.signals(3, tuple(pose), np.array([0.2])))
    out = np.zeros(18)[::2]
    cc.signals(3.0, np.repeat(np.array(pose, float), 2)[::2], np.array([0.2, 9.0])[:1], out=out)
    _close(a, out)
    _close(py.advance(3.0, 0.1, pose, [0.2]), cc.advance(3.0, 0.1, pose, [0.2]))
    _close(py.derivative(3.0, pose, [0.2]), cc.derivative(3.0, pose, [0.2]))
    if backend == "extension":
        lst = [0.0] * 9
        cc.signals(3.0, pose, [0.2], out=lst)
        _close(a, lst)


@pytest.mark.parametrize("backend", BACKENDS)
def test_special_steps(backend):
    cc = CompiledDixonRegulator(setpoint=SETPOINT, backend=backend)
    pose = np.array([0.0, 0.0, 1.0])
    assert cc.advance(1.0, 0.0, pose, np.array([0.3]))[0] == 0.3           # h = 0
    assert cc.advance(1.0, 0.1, np.array(SETPOINT), np.array([-0.0]))[0] == 0.0  # w = 0: phase unchanged
    assert math.copysign(1, cc.advance(1.0, 0.1, np.array(SETPOINT), np.array([-0.0]))[0]) == -1
    with pytest.raises(ValueError, match="h >= 0"):
        cc.advance(1.0, -1e-3, pose, np.array([0.3]))
    with pytest.raises(ValueError, match="h >= 0"):
        cc.advance(1.0, math.nan, pose, np.array([0.3]))


@pytest.mark.parametrize("backend", BACKENDS)
def test_errors_match_python(backend):
    py = DixonRegulator(setpoint=SETPOINT)
    cc = CompiledDixonRegulator(setpoint=SETPOINT, backend=backend)
    bad = np.array([0.0, math.nan, 1.0])
    for call in (lambda c: c.signals(2.0, bad, np.zeros(1), np.empty(9)),
                 lambda c: c.advance(2.0, 0.1, bad, np.zeros(1)),
                 lambda c: c.derivative(2.0, bad, np.zeros(1))):
        with pytest.raises(MeasurementError) as e_py:
            call(py)
        with pytest.raises(MeasurementError) as e_cc:
            call(cc)
        assert str(e_cc.value) == str(e_py.value)
    # delta_min = 0: the law is singular in floating point at very large t, with the same exceptions
    g0 = DixonGains(delta_min=0.0)
    py, cc = DixonRegulator(g0, SETPOINT), CompiledDixonRegulator(g0, SETPOINT, sample_time=1e-3, backend=backend)
    pose = np.array([1.0, 1.0, 1.0])
    for t in (3000.0, 1e4):
        for name, call in (("signals", lambda c: c.signals(t, pose, np.zeros(1), np.empty(9))),
                           ("derivative", lambda c: c.derivative(t, pose, np.zeros(1))),
                           ("advance", lambda c: c.advance(t, 1e-3, pose, np.zeros(1)))):
            try:
                expected = call(py)
            except ArithmeticError as exc:
                with pytest.raises(type(exc)):
                    call(cc)
            else:
                _close(expected, call(cc))


def test_validation_same_as_python():
    with pytest.raises(GainError):
        CompiledDixonRegulator(DixonGains(k=0.1, alpha1=0.2))
    with pytest.raises(TypeError):
        CompiledDixonRegulator({"k": 0.3})
    with pytest.raises(SetpointError):
        CompiledDixonRegulator(setpoint=(0.0, math.inf, 0.0))
    with pytest.raises(ValueError, match="sample_time"):
        CompiledDixonRegulator(sample_time=0.0)
    with pytest.raises(ValueError, match="backend"):
        CompiledDixonRegulator(backend="fortran")
    c = CompiledDixonRegulator(DixonGains(k=2.0), SETPOINT, sample_time=0.01)
    for name in ("measured_roles", "command_names", "signal_names", "n_states"):
        assert getattr(c, name) == getattr(DixonRegulator, name)
    assert c.gains == DixonGains(k=2.0) and c.setpoint == SETPOINT
    assert np.array_equal(c.initial_state(), DixonRegulator(DixonGains(k=2.0)).initial_state())
    assert isinstance(c, DixonRegulator)


@pytest.mark.parametrize("backend", BACKENDS)
def test_pickles(backend):
    c = CompiledDixonRegulator(DixonGains(k=0.7), SETPOINT, sample_time=0.01, backend=backend)
    d = pickle.loads(pickle.dumps(c))
    pose, xc = np.array([0.1, 0.2, 0.3]), np.array([0.5])
    assert np.array_equal(c.signals(1.0, pose, xc), d.signals(1.0, pose, xc))
    assert d.sample_time == 0.01 and d.backend == c.backend


@pytest.mark.parametrize("kind", BACKENDS)
def test_cache_dir_not_writable_falls_back_to_temp(tmp_path, monkeypatch, kind):
    blocker = tmp_path / "not-a-dir"
    blocker.write_text("")
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocker / "cache"))   # mkdir fails (a file is in the way)
    fresh_tmp = tmp_path / "tmp"
    fresh_tmp.mkdir()
    monkeypatch.setattr(native_build.tempfile, "tempdir", str(fresh_tmp))
    path = dc.kernel_path(kind)
    assert path.is_file() and fresh_tmp in path.parents
    assert dc.kernel_path(kind) == path                            # cached: no second build
    if kind == "ctypes":
        fn = ctypes.CDLL(str(path)).dixon_eval_buf
        fn.argtypes, fn.restype = [ctypes.c_void_p], ctypes.c_int
        buf = (ctypes.c_double * 31)()
        buf[:9] = [0.3, 0.125, math.log(4.0), -math.inf, 0.0, 0.0, 0.0, 0.25, math.log(0.25)]
        buf[9:15] = [0.0, 1.0, 1.0, 0.5, 0.0, 1e-3]
        assert fn(ctypes.addressof(buf)) == 0 and math.isfinite(buf[15])
    # and the folder of the first choice is used when it can be created
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    assert (tmp_path / "cache" / "wmr-cosim") in dc.kernel_path(kind).parents


def test_missing_gcc_is_a_one_line_error(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.setattr(native_build.shutil, "which", lambda name: None)
    with pytest.raises(KernelBuildError, match="gcc") as err:
        dc.kernel_path("ctypes")
    assert "\n" not in str(err.value)


# ------------------------------------------------------------------------------------------
# closed loop through the master
# ------------------------------------------------------------------------------------------
def _run(path, ctrl, kind, mode="sampled", step=1e-2, stop=6.0):
    from orchestrate.cosim.master import simulate
    from orchestrate.plant.adapter import open_plant

    plant = open_plant(path, interface_type=kind)
    return simulate(plant, ctrl, stop_time=stop, step=step, mode=mode, initial_pose=(-1.0, -1.0, 1.5))


@pytest.mark.parametrize("variant", ["CS3", "ME3", "CS2"])
@pytest.mark.parametrize("gains", [DixonGains(), DixonGains(delta_min=0.0, phase0=0.5)], ids=["floor", "no-floor"])
def test_closed_loop_identical(built_fmus, variant, gains):
    path = built_fmus["Kinematic"][variant]
    kind = "ME" if variant.startswith("ME") else "CS"
    ref = _run(path, DixonRegulator(gains, SETPOINT), kind)
    for ctrl in (CompiledDixonRegulator(gains, SETPOINT), CompiledDixonRegulator(gains, SETPOINT, sample_time=1e-2)):
        res = _run(path, ctrl, kind)
        assert res.names == ref.names and res.data.shape == ref.data.shape
        np.testing.assert_allclose(res.data, ref.data, rtol=1e-12, atol=1e-12)


def test_closed_loop_continuous_identical(built_fmus):
    path = built_fmus["Kinematic"]["ME3"]
    ref = _run(path, DixonRegulator(DixonGains(), SETPOINT), "ME", mode="continuous", step=0.05, stop=3.0)
    res = _run(path, CompiledDixonRegulator(DixonGains(), SETPOINT), "ME", mode="continuous", step=0.05, stop=3.0)
    np.testing.assert_allclose(res.data, ref.data, rtol=1e-12, atol=1e-12)
