"""The controller FMU WMR.Control.DixonController (issue 25) against the project's sampled law.

The FMU is built by the project's compiler from the Modelica text (modelica/WMR/Control/
DixonController.mo), a second implementation of the law written from the paper's equations; the
references are the project's sampled law as the master runs it -- ``signals(t_k, pose_k, phi_k)``
then ``advance(t_k, T, pose_k, phi_k)`` -- as the compiled C kernel
(:class:`~orchestrate.controllers.dixon.compiled.CompiledDixonRegulator`) and as the Python class.
The FMUs are driven by fmpy (step by step through its FMI 2 / FMI 3 classes, and by
``simulate_fmu`` with an input file), an importer the project did not write.

Tolerance 1e-12 relative to ``1 + |signal|``: the two implementations evaluate the same closed
forms in a different order with different elementary functions (``delta_d`` by ``sqrt`` against
``exp`` of a log-space sum; ``ln(1 + q)/q`` by a series against libm's ``log1p``; ``expm1`` as
``2 sinh(x/2) exp(x/2)``), each a few ulps, and the phase sums one such rounding per sample, so
the phase differs by a few ulps of ``|phi|`` times the number of samples, and the commands by that
times ``dv/dphi``. Measured: at most 1.4e-14 on the random poses below (|phi| up to 37 rad) and
7e-15 along the closed loop. (Random poses of 5 m drive |phi| to thousands of rad, where the same
few ulps are 1e-9 of the commands.) Any error in the law, its ordering or its timing is of the
order of the signal.
"""

from __future__ import annotations

import math
import shutil

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

from orchestrate.controllers.dixon.compiled import CompiledDixonRegulator
from orchestrate.controllers.dixon.gains import DixonGains
from orchestrate.controllers.dixon.regulator import DixonRegulator

pytestmark = pytest.mark.slow

SIGNALS = ("v", "omega", "w", "z1", "z2", "zd1", "zd2", "delta_d", "V")
VARIANTS = ("ME3", "ME2", "CS3", "CS2")
TOL = 1e-12
CASES = {   # (gains, setpoint, sample period)
    "defaults": (DixonGains(), (0.0, 0.0, 0.0), 0.01),
    "tuned": (DixonGains(k=0.45, alpha0=1.3, alpha1=0.21, delta_min=0.02, phase0=0.7), (0.5, -0.3, 0.25), 0.02),
    "no-floor": (DixonGains(k=0.3, alpha0=2.0, alpha1=0.125, delta_min=0.0, phase0=-1.0), (1.0, 2.0, 0.5), 0.005),
    "large-floor": (DixonGains(k=0.8, alpha0=0.2, alpha1=0.3, delta_min=0.5, phase0=2.0), (-1.0, 0.5, -0.5), 0.02),
}


@pytest.fixture(scope="module")
def fmus(built_fmus):
    return built_fmus["DixonController"]


def _parameters(gains: DixonGains, setpoint, period: float) -> dict[str, float]:
    return {"k": gains.k, "alpha0": gains.alpha0, "alpha1": gains.alpha1, "delta_min": gains.delta_min,
            "phase0": gains.phase0, "x_d": setpoint[0], "y_d": setpoint[1], "theta_d": setpoint[2],
            "sample_period": period}


class _Stepper:
    """A Co-Simulation controller FMU driven by fmpy: ``step(t, pose, T)`` sets the pose at ``t``,
    takes ``doStep(t, T)`` and returns the outputs then (the sample taken at ``t``)."""

    def __init__(self, path, variant: str, params: dict[str, float], tmp):
        md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.dir = extract(str(path), unzipdir=str(tmp / variant))
        cls = FMU3Slave if variant == "CS3" else FMU2Slave
        self.fmu = cls(guid=md.guid, unzipDirectory=self.dir, modelIdentifier=md.coSimulation.modelIdentifier,
                       instanceName="ctrl")
        self.v3 = variant == "CS3"
        self.fmu.instantiate()
        if self.v3:
            self.fmu.enterInitializationMode(startTime=0.0)
            self._set(params)
        else:
            self.fmu.setupExperiment(startTime=0.0)
            self._set(params)
            self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self.out = [self.vr[n] for n in SIGNALS]

    def _set(self, values: dict[str, float]) -> None:
        refs, vals = [self.vr[n] for n in values], [float(v) for v in values.values()]
        (self.fmu.setFloat64 if self.v3 else self.fmu.setReal)(refs, vals)

    def step(self, t: float, pose, h: float) -> np.ndarray:
        self._set({"x": pose[0], "y": pose[1], "theta": pose[2]})
        self.fmu.doStep(t, h)
        return np.array((self.fmu.getFloat64 if self.v3 else self.fmu.getReal)(self.out))

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


def _close(actual: np.ndarray, expected: np.ndarray) -> float:
    """The largest deviation relative to ``1 + |expected|``; ``inf`` for a NaN, a shape that differs or
    no values (the callers keep ``max(worst, _close(...))``, and Python's ``max`` drops a NaN)."""
    actual, expected = np.asarray(actual, dtype=float), np.asarray(expected, dtype=float)
    if actual.shape != expected.shape or actual.size == 0:
        return math.inf
    dev = float(np.max(np.abs(actual - expected) / (1.0 + np.abs(expected))))
    return dev if math.isfinite(dev) else math.inf


def test_the_deviation_is_infinite_on_what_must_fail():
    ref = np.array([1.0, -2.0, 0.5])
    assert _close(ref, ref) == 0.0 and _close(ref + 3e-12, ref) == pytest.approx(1.5e-12)
    assert _close(np.array([1.0, np.nan, 0.5]), ref) == math.inf
    assert _close(ref, np.array([1.0, -2.0, np.nan])) == math.inf
    assert _close(np.array([1.0, np.inf, 0.5]), ref) == math.inf
    assert _close(ref[:2], ref) == math.inf                      # lengths differ (no broadcasting)
    assert _close(ref[:1], ref) == math.inf                      # one value against three
    assert _close(np.zeros(0), np.zeros(0)) == math.inf          # nothing compared
    assert max(0.0, _close(np.array([np.nan, 0.0, 0.0]), ref)) > TOL   # what the loops keep


@pytest.mark.parametrize("variant", ["CS3", "CS2"])
@pytest.mark.parametrize("case", sorted(CASES))
def test_random_poses_equal_the_c_kernel(fmus, variant, case, tmp_path):
    """A new random pose at each sample (normal, scale 0.1, 0.5 or 1 m and rad about the setpoint): the FMU's outputs after
    ``doStep(t_k, T)`` equal the kernel's ``signals(t_k, pose_k, phi_k)``, the kernel's phase then
    advanced with pose_k held, for 300 samples."""
    gains, setpoint, period = CASES[case]
    rng = np.random.default_rng(sorted(CASES).index(case))
    ctrl = CompiledDixonRegulator(gains, setpoint=setpoint, sample_time=period)
    fmu = _Stepper(fmus[variant], variant, _parameters(gains, setpoint, period), tmp_path)
    xc, worst = ctrl.initial_state(), 0.0
    try:
        for i in range(300):
            t = i * period
            pose = rng.normal(size=3) * rng.choice([0.1, 0.5, 1.0]) + np.array(setpoint)
            ref = ctrl.signals(t, pose, xc).copy()
            worst = max(worst, _close(fmu.step(t, pose, period), ref))
            xc = ctrl.advance(t, period, pose, xc)
    finally:
        fmu.close()
    assert worst <= TOL, f"largest deviation {worst:.3g}"


def _unicycle(pose: np.ndarray, v: float, omega: float, h: float) -> np.ndarray:
    """The ideal unicycle over ``h`` with ``v, omega`` held: the exact arc."""
    x, y, th = pose
    if abs(omega * h) < 1e-9:
        return np.array([x + v * h * math.cos(th + 0.5 * omega * h), y + v * h * math.sin(th + 0.5 * omega * h),
                         th + omega * h])
    th1 = th + omega * h
    return np.array([x + v / omega * (math.sin(th1) - math.sin(th)), y - v / omega * (math.cos(th1) - math.cos(th)),
                     th1])


@pytest.mark.parametrize("variant", ["CS3", "CS2"])
def test_closed_loop_equals_the_c_kernel(fmus, variant, tmp_path):
    """The sampled closed loop on the ideal unicycle (exact arcs, commands held over each sample),
    driven by the kernel from (1.5, -1, 2) to the setpoint for 20 s (2000 samples): at each
    sample the FMU, fed the same pose, gives the kernel's commands and signals; the loop does
    converge (V falls by more than 1e3), so the comparison covers the whole transient."""
    gains, setpoint, period = DixonGains(phase0=0.4), (0.2, 0.1, 0.3), 0.01
    ctrl = CompiledDixonRegulator(gains, setpoint=setpoint, sample_time=period)
    fmu = _Stepper(fmus[variant], variant, _parameters(gains, setpoint, period), tmp_path)
    pose, xc, worst, V = np.array([1.5, -1.0, 2.0]), ctrl.initial_state(), 0.0, []
    try:
        for i in range(2000):
            t = i * period
            ref = ctrl.signals(t, pose, xc).copy()
            worst = max(worst, _close(fmu.step(t, pose, period), ref))
            V.append(ref[8])
            xc = ctrl.advance(t, period, pose, xc)
            pose = _unicycle(pose, ref[0], ref[1], period)
    finally:
        fmu.close()
    assert worst <= TOL, f"largest deviation {worst:.3g}"
    assert V[-1] < 1e-3 * V[0]


@pytest.mark.parametrize("variant", VARIANTS)
def test_controller_fmus_validate(fmus, variant):
    """fmpy's validation passes on every variant; the FMU shows the inputs, parameters and outputs
    with the names and units of WMR.Control.DixonRegulator (plus sample_period)."""
    assert validate_fmu(str(fmus[variant])) == []
    md = read_model_description(str(fmus[variant]))
    by = {v.name: v for v in md.modelVariables}
    assert [v.name for v in md.modelVariables if v.causality == "input"] == ["x", "y", "theta"]
    assert [v.name for v in md.modelVariables if v.causality == "output"] == list(SIGNALS)
    assert {v.name for v in md.modelVariables if v.causality == "parameter"} == set(_parameters(DixonGains(), (0, 0, 0), 0.01))
    assert (by["v"].unit, by["omega"].unit, by["x"].unit, by["theta"].unit, by["sample_period"].unit) == (
        "m/s", "rad/s", "m", "rad", "s")
    assert float(by["sample_period"].start) == 0.01


def _input_file(stop: float, rng) -> np.ndarray:
    """A pose table with 41 rows (fmpy interpolates the inputs linearly between them)."""
    t = np.linspace(0.0, stop, 41)
    x = 1.0 + 0.5 * np.cos(3 * t) + 0.1 * rng.normal(size=t.size)
    y = -0.5 + np.sin(2 * t)
    th = 0.5 + t - 0.3 * t * t
    return np.array(list(zip(t, x, y, th)), dtype=[("time", float), ("x", float), ("y", float), ("theta", float)])


@pytest.mark.parametrize("variant", VARIANTS)
def test_simulate_fmu_with_an_input_file_equals_the_python_law(fmus, variant):
    """fmpy's ``simulate_fmu`` with a pose table as its input file, the parameters as start values:
    the outputs equal the Python law run here at the sample instants on the linearly interpolated
    poses. ME: fmpy stops at each nextEventTime, the last row at t shows the sample t_k <= t;
    CS (communication step = the sample period): the row at t_{k+1} shows the sample taken at t_k
    by the doStep from there."""
    gains, setpoint, period, stop = CASES["tuned"][0], CASES["tuned"][1], 0.02, 1.0
    table = _input_file(stop, np.random.default_rng(7))
    res = simulate_fmu(str(fmus[variant]), stop_time=stop, output_interval=period, input=table,
                       start_values=_parameters(gains, setpoint, period), output=list(SIGNALS))
    law = DixonRegulator(gains, setpoint=setpoint)
    n = int(round(stop / period)) + 1
    tk = period * np.arange(n)
    poses = np.column_stack([np.interp(tk, table["time"], table[c]) for c in ("x", "y", "theta")])
    phi, expected = law.initial_state(), []
    for t, pose in zip(tk, poses):
        expected.append(law.signals(t, pose, phi).copy())
        phi = law.advance(t, period, pose, phi)
    expected = np.array(expected)
    t = res["time"]
    last = np.concatenate([t[1:] != t[:-1], [True]])
    rows = np.column_stack([res[s] for s in SIGNALS])[last]
    times = t[last]
    if variant.startswith("ME"):
        np.testing.assert_allclose(times, tk, rtol=0, atol=1e-12)
        want = expected
    else:   # the row at t_k shows the sample at t_{k-1}; the first row, before any doStep, the start values
        np.testing.assert_allclose(times, tk, rtol=0, atol=1e-12)
        rows, want = rows[1:], expected[:-1]
    assert _close(rows, want) <= TOL
