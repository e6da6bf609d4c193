"""Stiff test models (issue 22) against independent references: Van der Pol with mu = 1000, Robertson's
kinetics and a diode bridge rectifier with four switching diodes.

Each model exists three times, written independently:

* as Modelica (``tests/data/StiffModels``), built by the project's compiler into ME2/ME3 FMUs
  (``wmr-cosim build --library``);
* as a hand-written C Model Exchange FMU for FMI 2 and FMI 3 (``tests/plant/fmus_c``, compiled with gcc
  against fmpy's headers: no code of the project), with ``DefaultExperiment``, the nominal value of
  Robertson's ``y2`` and event indicators for the diodes;
* as numpy equations solved by SciPy's Radau at rtol 1e-10 (``tests/stiff_reference.py``, checked on
  its own first: published solutions, a closed form, a conservation law, BDF as a second integrator).

(a) fmpy's ``simulate_fmu`` (SUNDIALS CVode, BDF with root finding) at rtol 1e-10 on every FMU, and
(b) the project's ``simulate_fmu(solver="cvode")`` and ``wmr-cosim simulate --solver cvode`` at rtol 1e-8,
must lie in the reference's tube (``stiff_reference.TUBE``, scaled by the tolerance). RK4 at an FMU's
default output interval is unstable on all three (the fast eigenvalues are -3e3 to -1e10 1/s); it
must then end with one line that names the open-loop cause and the remedy, not a controller's gains.

fmpy caps CVode at 500 internal steps per output interval (``CVodeSetMaxNumSteps``, not an argument of
``simulate_fmu``); a relaxation jump of Van der Pol at rtol 1e-10 takes about 1500 steps within 10 ms,
so at any output interval above 2 ms fmpy stops with "mxstep steps taken before reaching tout". The
tests lift that cap (a step budget, not an accuracy setting) instead of recording 10^6 rows.
"""

from __future__ import annotations

import dataclasses
import inspect
import math
import warnings
from pathlib import Path

import fmpy
import fmpy.sundials
import numpy as np
import pytest

from c_fmus import stiff_c_fmus  # noqa: F401  (fixture)
from orchestrate.cli import main
from shared_builds import shared_build
from stiff_reference import MODELS, NOMINAL_FACTOR, TUBE, DiodeBridge, Robertson, outliers, solve, tube, tube_outliers
from stiff_reference import stiff_references  # noqa: F401  (fixture)

LIBRARY = Path(__file__).resolve().parents[1] / "data" / "StiffModels"
#: Model -> the C file's stem.
C_NAMES = {"VanDerPol": "van_der_pol", "Robertson": "robertson", "DiodeBridge": "diode_bridge"}
#: The FMUs of each model: hand-written C for FMI 2 and 3, the project's build for FMI 2 and 3.
KINDS = ("C2", "C3", "ME2", "ME3")
#: (model, stop time [s], output interval [s]) compared: Van der Pol through two jumps (807, 1614 s),
#: Robertson on three decades of time (the rise of y2 to its peak at 4.6 ms, the decay of y1, the long
#: tail), the bridge over five periods (40 diode switches).
SPANS = [("VanDerPol", 2000.0, 1.0), ("Robertson", 1e-2, 1e-5), ("Robertson", 10.0, 1e-2),
         ("Robertson", 1e5, 100.0), ("DiodeBridge", 0.1, 1e-4)]
SPAN_IDS = [f"{m}-{stop:g}s" for m, stop, _ in SPANS]
#: Wall-clock limit of an fmpy run [s] (each takes 0.1 to 1 s): a model whose events toggle without end
#: at one instant then stops early (and fails the stop-time check) instead of hanging the test run.
FMPY_TIMEOUT = 120.0
#: The signals compared (outputs of every variant, Real).
SIGNALS = {name: model.names for name, (model, _) in MODELS.items()}


# -- fixtures ------------------------------------------------------------------------------------
@pytest.fixture(scope="session")
def stiff_built_fmus(tmp_path_factory) -> dict[str, Path]:
    """``{"VanDerPol_ME2": path, ...}``: the library built once per test run by ``wmr-cosim build``."""
    def build(out: Path) -> dict[str, Path]:
        argv = ["build", "--library", str(LIBRARY), "--out", str(out)]
        for name in MODELS:
            argv += ["--model", f"StiffModels.{name}"]
        assert main(argv) == 0
        return {f"{name}_{v}": out / f"{name}_{v}.fmu" for name in MODELS for v in ("ME2", "ME3", "CS2", "CS3")}

    return shared_build(tmp_path_factory, "stiff_built", build)


def stiff_fmu(request, name: str, kind: str) -> Path:
    """The FMU of model ``name`` of kind ``C2``/``C3`` (hand-written) or ``ME2``/``ME3`` (the project's build)."""
    if kind.startswith("C"):
        return request.getfixturevalue("stiff_c_fmus")[C_NAMES[name] + ("3" if kind == "C3" else "")]
    return request.getfixturevalue("stiff_built_fmus")[f"{name}_{kind}"]


@pytest.fixture
def cvode_without_step_cap(monkeypatch):
    """fmpy's CVode with a budget of 10^6 internal steps per output interval instead of 500 (see the
    module docstring). Checked first, so that an fmpy whose solver takes other arguments fails here
    rather than silently running with the cap."""
    init = fmpy.sundials.CVodeSolver.__init__
    params = inspect.signature(init).parameters
    assert params["maxNumSteps"].default == 500 and list(params)[-1] == "maxNumSteps"
    monkeypatch.setattr(init, "__defaults__", init.__defaults__[:-1] + (1_000_000,))


def nominals(path: Path) -> dict[str, float]:
    """The nominal value each variable of the FMU declares (1 when it declares none)."""
    md = fmpy.read_model_description(str(path))
    return {v.name: float(v.nominal) if v.nominal is not None else 1.0 for v in md.modelVariables}


def memoized(reference):
    """``reference`` (a :class:`stiff_reference.Reference`: all of a model's signals at an array of times)
    answering each array of times it has seen from a cache: ``tube_outliers`` evaluates the reference at
    the points and at their time windows once per signal, each time for every signal, so a model with n
    signals was evaluated n times over at the same times (dense output of the Radau pieces, the larger part
    of this module's time). The values are the reference's own (the same arrays), read-only."""
    cache: dict[bytes, dict[str, np.ndarray]] = {}

    def get(t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        key = t.tobytes()
        if key not in cache:
            values = reference(t)
            for v in values.values():
                v.setflags(write=False)
            cache[key] = values
        return cache[key]

    return get


def assert_in_tube(label: str, t, values, reference, name: str, rtol: float, nominal: dict[str, float]) -> None:
    """Every signal of model ``name`` in ``values`` (``values[signal]`` at times ``t``) lies in the
    reference's tube for ``rtol`` (``stiff_reference.TUBE``, with ``NOMINAL_FACTOR * rtol * nominal``)."""
    dt, dy = tube(name, rtol)
    t = np.asarray(t, dtype=float)
    reference = memoized(reference)
    for signal in SIGNALS[name]:
        y = np.asarray(values[signal], dtype=float)
        bad = tube_outliers(t, y, reference, signal, dt, dy, NOMINAL_FACTOR * rtol * nominal.get(signal, 1.0))
        if bad.size:
            r = reference(t[bad[:3]])[signal]
            pytest.fail(f"{label}: {signal} leaves the tube (dt = {dt:g} s, dy = {dy:g} of its range) at "
                        f"{bad.size} of {t.size} points; first at t = {t[bad[0]]:.9g}: {y[bad[0]]!r} "
                        f"against {r[0]!r}")


# -- the references on their own -----------------------------------------------------------------
# Checked before anything is compared with them: against published solutions (Van der Pol, Robertson), a
# closed form (the bridge's capacitor discharging into its load), a conservation law (Robertson), and
# Radau against BDF; and the tube function fed data that must fail.
def test_van_der_pol_matches_the_published_solution(stiff_references):
    """E. Hairer's VDPOL (Test Set for IVP Solvers, Mazzia & Magherini; Hairer & Wanner, *Solving ODEs
    II*, IV.10): ``y1' = y2``, ``y2' = ((1 - y1^2) y2 - y1)/eps`` with eps = 1e-6, y(0) = (2, 0); its
    reference solution at t = 2 is y = (1.706167732170483, -0.8928097010247975). With ``t = mu s``,
    ``y2 = mu x2`` and ``eps = 1/mu^2`` that is our model at mu = 1000, t = 2000 s. The published values
    carry 16 digits; at rtol 1e-10 through two relaxation jumps, 1e-9 is the bound (measured 1.4e-13)."""
    v = stiff_references("VanDerPol")(2000.0)
    assert v["x1"][0] == pytest.approx(1.706167732170483, rel=1e-9)
    assert 1000.0 * v["x2"][0] == pytest.approx(-0.8928097010247975, rel=1e-9)


def test_robertson_matches_the_published_solution_and_conserves_mass():
    """ROBER of the Test Set for IVP Solvers (Mazzia & Magherini), reference at t = 1e11:
    y = (0.2083340149701255e-07, 0.8333360770334713e-13, 0.9999999791665050). rtol 1e-10 over 22
    decades of time: 1e-8 relative is the bound (measured 7e-10). And y1 + y2 + y3 = 1: both
    integrators keep a linear invariant exactly up to rounding, so 1e-12 fails only a wrong term
    (a sign or a rate constant in one equation and not the other)."""
    ref = solve(Robertson(), 1e11)
    v = ref(1e11)
    assert v["y1"][0] == pytest.approx(0.2083340149701255e-07, rel=1e-8)
    assert v["y2"][0] == pytest.approx(0.8333360770334713e-13, rel=1e-8)
    assert v["y3"][0] == pytest.approx(0.9999999791665050, rel=1e-12)
    t = np.logspace(-8, 11, 400)
    y = ref(t)
    assert np.max(np.abs(y["y1"] + y["y2"] + y["y3"] - 1.0)) < 1e-12


def test_diode_bridge_discharges_into_its_load_between_the_pulses(stiff_references):
    """Closed form: while every diode blocks, ``C v_load' = -v_load/R_L + i1 + i2`` with only the
    leakage ``|i1 + i2| <= G_off (|v_in - v_pos| + |v_pos|)`` feeding the rails, so over a blocking
    interval ``ln v_load`` falls by ``dt/(R_L C)`` to within the leakage integral. The bound is what
    the leakage allows; a wrong load or capacitor (or a diode left on) is off by orders more. Also:
    the diodes conduct in pairs, D1 with D4 on the positive half-waves and D2 with D3 on the negative
    ones (each switch-on at a source voltage of that sign), 8 switches a period after the first one."""
    m: DiodeBridge = MODELS["DiodeBridge"][0]
    ref = stiff_references("DiodeBridge")
    assert len(ref.events) == 40
    tau = m.R_L * m.C
    intervals = [(t0, t1) for t0, t1, _, modes in ref.pieces if not any(modes) and t1 - t0 > 1e-3]
    assert len(intervals) >= 8
    for t0, t1 in intervals:
        s = np.linspace(t0, t1, 200)
        v = ref(s)
        v_pos = v["v_neg"] + v["v_load"]
        leak = m.G_off * (np.abs(v["v_in"] - v_pos) + np.abs(v_pos))
        bound = np.trapezoid(leak / (m.C * v["v_load"]), s)
        drop = math.log(v["v_load"][0] / v["v_load"][-1])
        assert abs(drop - (t1 - t0) / tau) <= bound + 1e-9, (t0, t1, drop, (t1 - t0) / tau, bound)
    switch_on = [(t, k) for (t, k), (_, _, _, modes) in zip(ref.events, ref.pieces[1:]) if modes[k]]
    for t, k in switch_on:
        assert (m.source(t) > 0) == (k in (0, 3)), (t, k)


@pytest.mark.parametrize("name", list(MODELS))
def test_radau_and_bdf_agree_within_the_fmu_tube(stiff_references, name):
    """SciPy's BDF (variable order 1-5, a different family from Radau IIA) at the same rtol 1e-10 stays
    inside the tube the FMUs are held to (``TUBE``): so the tube is not tighter than the references'
    own disagreement. Van der Pol: BDF at atol 1e-10 (with Radau's atol it stops, 'required step size
    is less than spacing between numbers', near t = 1614 s). Measured: Van der Pol jump times 4e-5 s
    apart, Robertson 1.8e-10 of y1's range, the bridge's voltages 1.2e-8 V with the same 40 switches
    within 1e-7 s."""
    model, stop = MODELS[name]
    atol = (1e-10, 1e-10) if name == "VanDerPol" else None
    bdf = solve(model, stop, "BDF", atol=atol)
    grids = {"VanDerPol": [np.arange(0.0, 2000.0 + 0.5, 1.0)],
             "Robertson": [np.linspace(0, 1e-2, 1001), np.linspace(0, 10, 1001), np.linspace(0, 1e5, 1001)],
             "DiodeBridge": [np.linspace(0, 0.1, 1001)]}[name]
    dt, dy = TUBE[name]
    radau = memoized(stiff_references(name))
    for t in grids:
        values = bdf(t)
        for signal in model.names:
            bad = tube_outliers(t, values[signal], radau, signal, dt, dy)
            assert bad.size == 0, (signal, t[bad[:3]])
    if name == "DiodeBridge":
        a, b = stiff_references(name).events, bdf.events
        assert [k for _, k in a] == [k for _, k in b]
        assert np.max(np.abs(np.array([t for t, _ in a]) - np.array([t for t, _ in b]))) < 1e-7


def test_the_diode_bridges_switching_is_insensitive_to_the_hysteresis(stiff_references):
    """The bleeder R_g makes every switch transversal: with a hysteresis of 1e-12 V instead of 1e-9 V
    the solution moves by less than 1e-7 V (measured 6.8e-8 on v_neg, 6e-9 on v_in). Without R_g
    (R_g = 1e12 ohm: the rails float on the leakage) the same change moves v_neg by more than 1e-5 V:
    the ill-conditioning the bleeder removes, shown so that this test can fail."""
    t = np.linspace(0, 0.03, 301)          # a period and a half: 12 switches
    base = stiff_references("DiodeBridge")(t)
    fine = solve(dataclasses.replace(MODELS["DiodeBridge"][0], v_hyst=1e-12), 0.03)(t)
    assert max(np.max(np.abs(fine[s] - base[s])) for s in ("v_in", "v_load", "v_neg")) < 1e-7
    floating = dataclasses.replace(MODELS["DiodeBridge"][0], R_g=1e12)
    a = solve(floating, 0.03)(t)
    b = solve(dataclasses.replace(floating, v_hyst=1e-12), 0.03)(t)
    assert np.max(np.abs(a["v_neg"] - b["v_neg"])) > 1e-5


def test_the_tube_rejects_what_it_must():
    """``outliers`` on data that must fail: a value off by more than dy, a shift by more than dt,
    NaN; and refuses empty, mismatched or two-dimensional input."""
    ref = lambda s: np.sin(np.asarray(s))
    t = np.linspace(0, 6, 61)
    assert outliers(t, np.sin(t), ref, dt=0.0, dy=0.0).size == 0
    assert outliers(t, np.sin(t) + 2e-6, ref, dt=0.0, dy=1e-6).size == t.size
    shifted = np.sin(t - 1e-3)
    assert outliers(t, shifted, ref, dt=2e-3, dy=1e-9).size == 0          # a shift inside dt passes
    assert outliers(t, shifted, ref, dt=1e-4, dy=1e-9).size > 0           # one beyond dt does not
    y = np.sin(t)
    y[7] = np.nan
    assert list(outliers(t, y, ref, dt=0.1, dy=1.0)) == [7]
    assert outliers(t[:1], np.sin(t[:1]), ref, dt=0.1, dy=0.0).size == 0   # one row is fine
    for bad_t, bad_y in ((np.array([]), np.array([])), (t, y[:-1]), (t[None, :], y[None, :])):
        with pytest.raises(ValueError):
            outliers(bad_t, bad_y, ref, dt=0.0, dy=0.0)
    with pytest.raises(ValueError):
        outliers(t, y, ref, dt=-1.0, dy=0.0)
    with pytest.raises(ValueError):
        outliers(t, y, ref, dt=0.0, dy=float("nan"))


# -- the library builds ----------------------------------------------------------------------------
def test_the_library_builds_with_the_projects_compiler(stiff_built_fmus):
    """``wmr-cosim build --library tests/data/StiffModels`` builds the three models (no construct
    refused): Van der Pol and Robertson with 2 and 3 states and no event indicator, the bridge with
    three capacitor voltages as states and one event indicator per diode (its ``on = v > Vknee``)."""
    expected = {"VanDerPol": (2, 0), "Robertson": (3, 0), "DiodeBridge": (3, 4)}
    for name, (nx, nz) in expected.items():
        for v in ("ME2", "ME3"):
            md = fmpy.read_model_description(str(stiff_built_fmus[f"{name}_{v}"]))
            assert len(md.derivatives) == nx, (name, v)
            assert md.numberOfEventIndicators == nz, (name, v)
            outputs = {x.name for x in md.modelVariables if x.causality == "output"}
            assert set(SIGNALS[name]) <= outputs, (name, v, outputs)


def test_the_c_fmus_declare_their_experiment_and_nominals(stiff_c_fmus):
    """The hand-written FMUs carry what an importer needs: the default experiment with a tolerance,
    Robertson's y2 with nominal 1e-5 (what fmpy's CVode scales its absolute tolerance by), four event
    indicators on the bridge."""
    for key, (stop, step) in {"van_der_pol": (3000.0, 3.0), "robertson": (1e5, 100.0),
                              "diode_bridge": (0.1, 1e-4)}.items():
        for suffix in ("", "3"):
            md = fmpy.read_model_description(str(stiff_c_fmus[key + suffix]), validate=True)
            ex = md.defaultExperiment
            assert (float(ex.startTime), float(ex.stopTime), float(ex.stepSize), float(ex.tolerance)) == (
                0.0, stop, step, 1e-6)
            if key == "robertson":
                nominal = {v.name: v.nominal for v in md.modelVariables}
                assert float(nominal["y2"]) == 1e-5
            assert md.numberOfEventIndicators == (4 if key == "diode_bridge" else 0)


#: (start, stop, interval, tolerance) of each model's ``experiment`` annotation (tests/data/StiffModels),
#: what the C FMUs declare by hand (:func:`test_the_c_fmus_declare_their_experiment_and_nominals`).
EXPERIMENTS = {"VanDerPol": (0.0, 3000.0, 3.0, 1e-6), "Robertson": (0.0, 1e5, 100.0, 1e-6),
               "DiodeBridge": (0.0, 0.1, 1e-4, 1e-6)}


def test_the_projects_fmus_keep_the_nominal_and_the_experiment(stiff_built_fmus):
    """``Robertson.mo`` declares ``y2(nominal=1e-5)`` and every model an ``experiment`` annotation
    (start, stop, interval, tolerance), as the MSL does; each of the four FMUs built from it (ME2, ME3,
    CS2, CS3) carries them as the variable's ``nominal`` and the ``DefaultExperiment`` (what the C FMUs
    declare by hand), and validates in fmpy. The CS FMUs' ``stepSize`` is the interval too (their
    suggested communication step)."""
    from fmpy.validation import validate_fmu

    for name, expected in EXPERIMENTS.items():
        for kind in ("ME2", "ME3", "CS2", "CS3"):
            path = stiff_built_fmus[f"{name}_{kind}"]
            assert validate_fmu(str(path)) == [], (name, kind)
            md = fmpy.read_model_description(str(path), validate=True)
            ex = md.defaultExperiment
            assert (float(ex.startTime), float(ex.stopTime), float(ex.stepSize), float(ex.tolerance)) == expected
            declared = {v.name: float(v.nominal) for v in md.modelVariables if v.nominal is not None}
            assert declared == ({"y2": 1e-5} if name == "Robertson" else {}), (name, kind)


#: The span of Robertson where y2 rises to its peak (3.6e-5 at 4.6 ms) and the output interval.
ROBERTSON_RISE = (1e-2, 1e-5)
#: Largest deviation of y2 from the SciPy reference, as a fraction of its range, that the project's FMUs
#: may show under fmpy's CVode at rtol 1e-10 over :data:`ROBERTSON_RISE`. Measured: 5.0e-9 (ME2 and ME3,
#: with the nominal), the hand-written C FMUs (nominal 1e-5 by hand) 5e-9 as well; without the nominal
#: (CVode's absolute tolerance 1e-10 * 1 against a peak of 3.6e-5) the project's FMUs were 1.9e-5 off.
#: The bound, 5e-8, is ten times the measured error and 400 times below the error without the nominal.
Y2_BOUND = 5e-8


@pytest.mark.parametrize("kind", ["C2", "C3", "ME2", "ME3"])
def test_the_nominal_makes_fmpys_cvode_control_y2(request, stiff_references, kind):
    """The numerical benefit of carrying ``nominal``: fmpy's ``simulate_fmu`` (CVode, rtol 1e-10, the
    absolute tolerance ``rtol * nominal`` of each state from ``GetNominalsOfContinuousStates``) on
    Robertson's rise holds y2 within :data:`Y2_BOUND` of its range of the SciPy Radau reference (rtol
    1e-10, ``stiff_reference.py``: independent of the FMUs and of fmpy). The hand-written C FMUs are
    the second, independent witness: the project's FMUs must do as well as they do."""
    stop, interval = ROBERTSON_RISE
    path = stiff_fmu(request, "Robertson", kind)
    res = fmpy.simulate_fmu(str(path), stop_time=stop, output_interval=interval, relative_tolerance=1e-10,
                            timeout=FMPY_TIMEOUT)
    ref = stiff_references("Robertson")(res["time"])
    deviation = float(np.max(np.abs(res["y2"] - ref["y2"])) / np.ptp(ref["y2"]))
    assert deviation <= Y2_BOUND, f"{path.name}: y2 is {deviation:.2g} of its range off the reference"


# -- (a) fmpy's CVode at rtol 1e-10 ---------------------------------------------------------------
@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("name, stop, interval", SPANS, ids=SPAN_IDS)
def test_fmpy_cvode_matches_the_reference(request, stiff_references, cvode_without_step_cap, name, stop, interval,
                                          kind):
    """fmpy's ``simulate_fmu`` (CVode, rtol 1e-10) on each FMU: inside the tube (``TUBE``) of the
    SciPy reference. Measured (max deviation / range): Van der Pol 1.4e-8 at dt = 1e-4 s (2.2e-6 with
    no time window: the jump comes 1e-5 to 1e-4 s early), Robertson 2.1e-9 (C FMUs and, since they carry
    y2's nominal 1e-5, the project's; 2.6e-8 without it), the bridge 2.2e-8 (i_source)."""
    path = stiff_fmu(request, name, kind)
    res = fmpy.simulate_fmu(str(path), stop_time=stop, output_interval=interval, relative_tolerance=1e-10,
                            timeout=FMPY_TIMEOUT)
    assert res["time"][-1] == pytest.approx(stop)
    assert_in_tube(f"fmpy CVode on {path.name}", res["time"], res, stiff_references(name), name, 1e-10,
                   nominals(path))


def test_fmpy_runs_the_default_experiment_of_each_c_fmu(stiff_c_fmus):
    """The declared default experiment (tolerance 1e-6) runs in fmpy without arguments and without lifting
    the step cap, to the stop time: the FMUs are usable as they are."""
    for key, stop in {"van_der_pol": 3000.0, "robertson": 1e5, "diode_bridge": 0.1}.items():
        res = fmpy.simulate_fmu(str(stiff_c_fmus[key]), timeout=FMPY_TIMEOUT)
        assert res["time"][-1] == pytest.approx(stop)
        assert all(np.all(np.isfinite(res[n].astype(float))) for n in res.dtype.names)


# -- (b) the project's CVode at rtol 1e-8 ---------------------------------------------------------
@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("name, stop, interval", SPANS, ids=SPAN_IDS)
def test_project_cvode_matches_the_reference(request, stiff_references, name, stop, interval, kind):
    """``orchestrate.cosim.open_loop.simulate_fmu(solver="cvode", relative_tolerance=1e-8)``: inside the
    tube scaled to rtol 1e-8 (100 times the rtol-1e-10 tube; fmpy's CVode at rtol 1e-8 uses 1/30 to
    1/100 of it). The output intervals are those of (a); on Van der Pol fmpy's CVode with its default
    budget of 500 steps per output interval gets through a jump at rtol 1e-8 only with intervals of
    0.02 s or less (it stops at 0.1 s), so an integrator that takes fmpy's budget fails here."""
    from orchestrate.cosim.open_loop import simulate_fmu

    path = stiff_fmu(request, name, kind)
    res = simulate_fmu(path, stop_time=stop, output_interval=interval, solver="cvode", relative_tolerance=1e-8)
    assert res.status == "completed" and res.time[-1] == pytest.approx(stop)
    assert_in_tube(f"simulate_fmu(solver='cvode') on {path.name}", res.time, res, stiff_references(name), name, 1e-8,
                   nominals(path))


def test_project_cvode_error_shrinks_with_the_tolerance(stiff_c_fmus, stiff_references):
    """The tolerance reaches the integrator: on Robertson (C FMU, FMI 2) the largest deviation from the
    reference at rtol 1e-10 is at most a tenth of the one at rtol 1e-8 (fmpy's CVode: 2.1e-9 against
    1.0e-7 of y1's range), and the rtol-1e-10 run is inside the rtol-1e-10 tube."""
    from orchestrate.cosim.open_loop import simulate_fmu

    ref = stiff_references("Robertson")
    errors = {}
    for rtol in (1e-8, 1e-10):
        res = simulate_fmu(stiff_c_fmus["robertson"], stop_time=1e5, output_interval=100.0, solver="cvode",
                           relative_tolerance=rtol)
        errors[rtol] = float(np.max(np.abs(res["y1"] - ref(res.time)["y1"])))
        if rtol == 1e-10:
            assert_in_tube("simulate_fmu(solver='cvode', relative_tolerance=1e-10)", res.time, res, ref,
                           "Robertson", 1e-10, nominals(stiff_c_fmus["robertson"]))
    assert errors[1e-10] <= errors[1e-8] / 10, errors


@pytest.mark.parametrize("name, kind", [("VanDerPol", "C2"), ("Robertson", "C3"), ("DiodeBridge", "C2"),
                                        ("VanDerPol", "ME3"), ("Robertson", "ME2"), ("DiodeBridge", "ME3")])
def test_cli_simulate_with_cvode_matches_the_reference(request, stiff_references, tmp_path, capsys, name, kind):
    """``wmr-cosim simulate FMU --solver cvode --relative-tolerance 1e-8``: the CSV it writes lies in the
    same tube as (b)."""
    stop, interval = {"VanDerPol": (2000.0, 1.0), "Robertson": (1e5, 100.0), "DiodeBridge": (0.1, 1e-4)}[name]
    path = stiff_fmu(request, name, kind)
    csv = tmp_path / "result.csv"
    capsys.readouterr()                       # what building the FMUs printed is not the run's
    rc = main(["simulate", str(path), "--solver", "cvode", "--relative-tolerance", "1e-8", "--stop-time", str(stop),
               "--output-interval", str(interval), "--output-file", str(csv), "--out", str(tmp_path / "sim"),
               "--no-plots"])
    assert rc == 0, capsys.readouterr().err
    data = np.genfromtxt(csv, delimiter=",", names=True)
    assert data["time"][-1] == pytest.approx(stop)
    assert_in_tube(f"wmr-cosim simulate --solver cvode {path.name}", data["time"], data, stiff_references(name), name,
                   1e-8, nominals(path))


# -- RK4 at the default output interval -----------------------------------------------------------
#: What makes each model unstable for RK4 at its default interval h (RK4 is stable for |h lambda| < 2.78):
#: Van der Pol lambda ~ -3e3 1/s (h = 3 s declared, 2 ms for the project's FMUs: 1/500 of the default 1 s);
#: the bridge lambda ~ -1e9 1/s (R_s C_in), h = 1e-4 s (2 ms for the project's FMUs).
RK4_CASES = [("VanDerPol", "C2"), ("VanDerPol", "C3"), ("VanDerPol", "ME3"),
             ("DiodeBridge", "C2"), ("DiodeBridge", "C3"), ("DiodeBridge", "ME2")]


def _check_open_loop_failure(line: str) -> None:
    """One line naming an open-loop cause and the remedy (the CVode solver), not a controller's gains."""
    low = line.lower()
    assert "gain" not in low and "controller" not in low, line
    assert "cvode" in low, line


@pytest.mark.parametrize("name, kind", RK4_CASES)
def test_rk4_at_the_default_interval_runs_or_names_the_open_loop_cause(request, tmp_path, capsys, name, kind):
    """``wmr-cosim simulate FMU --solver rk4`` with the FMU's default experiment and output interval:
    either it runs (finite values to the stop time) or it ends with exit code 2 and one line that
    names the open-loop cause (a step too large for a stiff plant, try --solver cvode), never a
    controller's gains; no numpy warning reaches the user; the rows computed before the failure are
    kept in the CSV. (Today, with RK4 fixed: 'the closed loop diverged ... likely cause: the
    controller's gains are too large', numpy's RuntimeWarnings, and no CSV.)"""
    path = stiff_fmu(request, name, kind)
    csv = tmp_path / "result.csv"
    capsys.readouterr()                       # what building the FMUs printed is not the run's
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rc = main(["simulate", str(path), "--solver", "rk4", "--output-file", str(csv), "--out", str(tmp_path / "sim"),
                   "--no-plots"])
    assert not [w for w in caught if issubclass(w.category, RuntimeWarning)], [str(w.message) for w in caught]
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert rc in (0, 2), (rc, err)
    if rc == 2:
        assert len(err) == 1 and err[0].startswith("wmr-cosim: error: "), err
        _check_open_loop_failure(err[0])
    assert csv.is_file(), "no CSV: the rows computed before the failure are lost"
    data = np.genfromtxt(csv, delimiter=",", names=True, ndmin=1)
    assert data.size >= 1 and data["time"][0] == 0.0
    assert all(np.all(np.isfinite(data[n])) for n in ("time", *SIGNALS[name]))
    if rc == 0:
        ex = fmpy.read_model_description(str(path)).defaultExperiment
        assert data["time"][-1] == pytest.approx(float(ex.stopTime) if ex is not None and ex.stopTime else 1.0)


@pytest.mark.parametrize("name, kind", [("VanDerPol", "C3"), ("DiodeBridge", "ME3")])
def test_rk4_through_the_api_raises_a_project_error_naming_the_open_loop_cause(request, name, kind):
    """The same through ``simulate_fmu(solver="rk4")``: a failure is a ``WmrCosimError`` whose first line
    names the open-loop cause and the remedy; a result that is returned holds no NaN or infinity (and
    reaches the stop time if its status says it completed)."""
    from orchestrate.cosim.open_loop import simulate_fmu
    from orchestrate.errors import WmrCosimError

    path = stiff_fmu(request, name, kind)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            res = simulate_fmu(path, solver="rk4")
        except WmrCosimError as e:
            _check_open_loop_failure(str(e).splitlines()[0])
        else:
            assert all(np.all(np.isfinite(res[n])) for n in SIGNALS[name])
            if res.status == "completed":
                ex = fmpy.read_model_description(str(path)).defaultExperiment
                assert res.time[-1] == pytest.approx(float(ex.stopTime) if ex is not None and ex.stopTime else 1.0)
    assert not [w for w in caught if issubclass(w.category, RuntimeWarning)], [str(w.message) for w in caught]

