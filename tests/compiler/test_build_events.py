"""Events in the Modelica -> FMU build (issue 17): relations, sign/min/max, noEvent/smooth, pre/edge/when.

Small models are written in the test (package ``Ev``) and built into all four FMUs (ME3, ME2, CS3,
CS2). References, each independent of the build:

* closed forms written here (piecewise-linear tank with a relay, the spring-mass with Coulomb
  friction as half-periods of harmonic motion about +-F/k, the saturated integrator),
* scipy ``solve_ivp`` with its own ``events=`` root finding on a numpy right-hand side written here,
* fmpy's ``simulate_fmu`` (CVode with the FMU's event indicators) for the ME FMUs against the CS
  FMUs (the project's error-controlled Dormand-Prince with its own root finding,
  ``c/wmr_dopri5_events.h``; fmpy passes them the tolerance, 1e-10),
* the project's adapter and ``wmr-cosim simulate`` (``orchestrate/plant/events.py``: bisection and
  event iteration of its own) on the same FMUs.

Tolerances (measured with ``HYSTERESIS = 1e-10`` in brackets): the relations switch within
``HYSTERESIS * (1 + |lhs| + |rhs|)`` (4e-10 for the tank) of their thresholds, so the tank's level
drifts by ~2 * 4e-10 per switch (7.2e-9 after the 12 switches); otherwise the piecewise-linear
tank is integrated exactly by the Runge-Kutta steps between events (located to 1e-12 of the step):
2e-8 for the CS FMUs; CVode at relative tolerance 1e-10 adds its own error: 5e-8 for the ME FMUs. Friction
(CS 9e-11, ME 2.7e-8), rate limit (CS 6.7e-12, ME 4.4e-9), breakaway (9e-10): bounds a decade
above. Event times: 1e-6 s (the brief's bound).
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu
from scipy.integrate import solve_ivp

from fmu_testing import VARIANTS, build_variants, restore_fmpy_logger, write_modelica_package
from orchestrate.cli import main
from orchestrate.compiler.frontend import ModelicaBuildError, load_explicit_ode

MODELS = {
    "Tank": '''
model Tank "A tank filled by a pump with a relay (hysteresis through pre), counting its fillings"
  parameter Real q_in = 3 "Pump inflow";
  parameter Real q_out = 1 "Outflow";
  parameter Real h_high = 1.5 "Level at which the pump stops";
  parameter Real h_low = 0.5 "Level at which the pump starts";
  Real h(start=1) "Level";
  output Boolean on(start=true) "Pump on";
  Integer n(start=0) "Number of times the level reached h_high";
  discrete Real t_full(start=-1) "Last time the level reached h_high";
  Boolean twice "Filled at least twice (a relation of a discrete value: exact, no indicator)";
  output Real level "Level";
equation
  der(h) = (if on then q_in else 0) - q_out;
  on = if pre(on) then h < h_high else h < h_low;
  when h > h_high then
    n = pre(n) + 1;
    t_full = time;
  end when;
  twice = n >= 2;
  level = h;
end Tank;
''',
    "TankWhen": '''
model TankWhen "The tank's relay written with when/elsewhen"
  parameter Real q_in = 3 "Pump inflow";
  parameter Real q_out = 1 "Outflow";
  parameter Real h_high = 1.5 "Level at which the pump stops";
  parameter Real h_low = 0.5 "Level at which the pump starts";
  Real h(start=1) "Level";
  Boolean on(start=true) "Pump on";
  output Real level "Level";
equation
  der(h) = (if on then q_in else 0) - q_out;
  when h > h_high then
    on = false;
  elsewhen h < h_low then
    on = true;
  end when;
  level = h;
end TankWhen;
''',
    "Friction": '''
model Friction "Spring and mass with Coulomb friction (sign of the velocity)"
  parameter Real k = 1 "Spring stiffness";
  parameter Real m = 1 "Mass";
  parameter Real F = 0.1 "Coulomb friction force";
  Real x(start=1) "Position";
  Real v(start=0) "Velocity";
  output Real pos "Position";
equation
  der(x) = v;
  m*der(v) = -k*x - F*sign(v);
  pos = x;
end Friction;
''',
    "Breakaway": '''
model Breakaway "A block pushed by a ramp force: stuck until the force reaches the static friction, then sliding"
  parameter Real m = 1 "Mass";
  parameter Real F_s = 2 "Static friction force";
  parameter Real F_c = 1 "Coulomb friction force";
  parameter Real a = 1 "Force ramp";
  Real x(start=0) "Position";
  Real v(start=0) "Velocity";
  Real F "Applied force";
  Real f "Friction force";
  Boolean stuck(start=true) "Stuck";
  output Real pos "Position";
equation
  F = a*time;
  stuck = pre(stuck) and F < F_s;
  f = if stuck then F else F_c*sign(v);
  der(x) = v;
  m*der(v) = F - f;
  pos = x;
end Breakaway;
''',
    "Relay": '''
model Relay "A relation on an input: its mode follows the input at the communication points"
  input Real u(start=1) "Command";
  Real x(start=0) "State";
  output Real y "State";
equation
  der(x) = if u > 0 then 1 else -1;
  y = x;
end Relay;
''',
    "Latch": '''
model Latch "c is a, one relation later: a latch on (a and not c) must never set"
  Real x(start=0) "State";
  Boolean a "x above 1";
  Real s "1 while a";
  Boolean c "Same as a, through s";
  output Boolean latch(start=false) "Set by a glitch of the event iteration only";
equation
  der(x) = 1;
  a = x > 1;
  s = if a then 1 else 0;
  c = s > 0.5;
  latch = pre(latch) or (a and not c);
end Latch;
''',
    "Saturation": '''
model Saturation "A first-order lag whose rate is limited with min and max"
  parameter Real r = 1 "Rate limit";
  Real x(start=0) "State";
  output Real y "State";
equation
  der(x) = max(min(2*sin(time) - x, r), -r);
  y = x;
end Saturation;
''',
    "Kink": '''
model Kink "abs(): continuous, no event (Modelica 3.5 section 3.7.1)"
  Real x(start=-0.5) "State";
  output Real y "State";
equation
  der(x) = 1 - abs(x);
  y = x;
end Kink;
''',
    "Stop": '''
model Stop "An integrator that stops at 0.5: an event"
  Real x(start=0) "State";
  output Real y "State";
equation
  der(x) = if x > 0.5 then 0 else 1;
  y = x;
end Stop;
''',
    "StopNoEvent": '''
model StopNoEvent "The same without events"
  Real x(start=0) "State";
  output Real y "State";
equation
  der(x) = noEvent(if x > 0.5 then 0 else 1);
  y = x;
end StopNoEvent;
''',
    "StopSmooth": '''
model StopSmooth "The same through smooth(), treated as noEvent"
  Real x(start=0) "State";
  output Real y "State";
equation
  der(x) = smooth(0, if x > 0.5 then 0 else 1);
  y = x;
end StopSmooth;
''',
}


@pytest.fixture(scope="module")
def library(tmp_path_factory) -> Path:
    return write_modelica_package(tmp_path_factory.mktemp("evlib"), "Ev", MODELS, "Event test models")


#: Models whose ME2 FMU no test runs: the three integrators that stop are compared in their CS FMUs
#: (:func:`test_an_event_located_inside_the_step_and_without`); what their ME2 FMU would add to the
#: structure test, an ME2 wrapper of one indicator on a state and of none, is Latch's and Kink's ME2.
NO_ME2 = ("Stop", "StopNoEvent", "StopSmooth")


@pytest.fixture(scope="module")
def fmus(library, tmp_path_factory) -> dict[str, dict[str, Path]]:
    """The 11 models' four FMUs (three for :data:`NO_ME2`); the gcc objects shared as ``wmr-cosim build``
    shares them (each model's CasADi code compiled once for its FMUs, not once per FMU)."""
    out = tmp_path_factory.mktemp("evfmus")
    return {name: build_variants(library, f"Ev.{name}", out, object_cache=out / ".objects",
                                 variants=tuple(v for v in VARIANTS if not (v == "ME2" and name in NO_ME2)))
            for name in MODELS}


def _run(fmu: Path, stop: float, outputs: list[str], interval: float = 0.01):
    """fmpy: CVode at relative tolerance 1e-10 with the FMU's event indicators (ME), or doStep (CS)."""
    return simulate_fmu(str(fmu), stop_time=stop, output_interval=interval, relative_tolerance=1e-10,
                        output=outputs)


def _event_times(result, gap: float = 1e-6) -> np.ndarray:
    """fmpy records a row before and after each event at the same time (ME); events closer than
    ``gap`` are one (two relations on one threshold, e.g. the relay and the when on ``h_high``,
    switch within their hysteresis of each other: two events ~1e-8 s apart)."""
    t = result["time"]
    events = t[1:][np.diff(t) == 0.0]
    return events[np.concatenate([[True], np.diff(events) > gap])] if len(events) else events


# --------------------------------------------------------------------------------------
# References
# --------------------------------------------------------------------------------------

def _tank_reference(t: np.ndarray, stop: float):
    """Closed form: h rises at q_in - q_out = 2 from 1 to 1.5, falls at 1 to 0.5, rises, ...

    Returns (h(t), the up-crossing times, all switching times)."""
    h0, up, down, high, low = 1.0, 2.0, 1.0, 1.5, 0.5
    switches, ups = [], []
    tk, rising = (high - h0) / up, True
    while tk <= stop + 1.0:
        switches.append(tk)
        if rising:
            ups.append(tk)
        tk += (high - low) / (down if rising else up)
        rising = not rising
    h = np.empty_like(t)
    for i, ti in enumerate(t):
        if ti <= switches[0]:
            h[i] = h0 + up * ti
            continue
        k = max(j for j, s in enumerate(switches) if s <= ti)
        falling = k % 2 == 0
        h[i] = high - down * (ti - switches[k]) if falling else low + up * (ti - switches[k])
    return h, np.array(ups), np.array(switches)


def _friction_reference(t: np.ndarray):
    """Closed form: with sign(v) constant each half-period pi/omega is harmonic about c = -F/k sign(v):
    x = c + (x_k - c) cos(omega (t - t_k)), amplitude shrinking by 2F/k per half-period."""
    k, m, f = 1.0, 1.0, 0.1
    omega = math.sqrt(k / m)
    half = math.pi / omega
    x = np.empty_like(t)
    for i, ti in enumerate(t):
        n = int(ti // half)
        xk = 1.0
        for j in range(n):      # x_k after each half-period: reflected about the centre
            c = f / k if xk > 0 else -f / k
            xk = 2 * c - xk
        c = f / k if xk > 0 else -f / k   # moving towards the other side: friction opposes
        x[i] = c + (xk - c) * math.cos(omega * (ti - n * half))
    return x, half * np.arange(1, int(t[-1] // half) + 1)


def _saturation_segments(stop: float):
    """scipy solve_ivp (DOP853, rtol 1e-12) of x' = clip(2 sin t - x, -1, 1) on [0, stop], restarted at
    each kink located by its own ``events`` (2 sin t - x = +-1).

    Returns (the segments ``(t0, t1, dense solution)``, the kink times)."""
    def rhs(t, x):
        return [np.clip(2 * np.sin(t) - x[0], -1.0, 1.0)]

    kinks = [lambda t, x, c=c: 2 * np.sin(t) - x[0] - c for c in (1.0, -1.0)]
    t0, x0 = 0.0, [0.0]
    segments, times = [], []
    while t0 < stop:
        sol = solve_ivp(rhs, (t0, stop), x0, method="DOP853", rtol=1e-12, atol=1e-14, events=kinks,
                        dense_output=True)
        found = [te for tev in sol.t_events for te in tev if te > t0 + 1e-9]
        t1 = min(found) if found else stop
        segments.append((t0, t1, sol.sol))
        if found:
            times.append(t1)
        t0, x0 = t1, [float(sol.sol(t1)[0])]
    return segments, np.array(times)


SATURATION_STOP = 10.0


@pytest.fixture(scope="module")
def saturation_segments():
    """The reference's solution on [0, SATURATION_STOP], integrated once for the four FMUs (its dense
    output is evaluated at each FMU's own output times, event rows included)."""
    return _saturation_segments(SATURATION_STOP)


def _saturation_reference(t_eval: np.ndarray, segments):
    """The reference's x at ``t_eval`` (within ``segments``' span) from their dense outputs."""
    return np.array([next(s for a, b, s in segments if a <= ti <= b)(ti)[0] for ti in t_eval])


# --------------------------------------------------------------------------------------
# Structure of the FMUs
# --------------------------------------------------------------------------------------

@pytest.mark.parametrize("name, indicators", [("Tank", 3), ("TankWhen", 2), ("Friction", 2), ("Breakaway", 3), ("Saturation", 2),
                                              ("Relay", 1), ("Latch", 1), ("Kink", 0),
                                              ("Stop", 1), ("StopNoEvent", 0), ("StopSmooth", 0)])
def test_event_indicators_counted_and_fmus_validate(fmus, name, indicators):
    """One indicator per relation outside noEvent/smooth (sign: two; abs: none), in the ME3 FMU's
    <EventIndicator> list and fmi3GetNumberOfEventIndicators, the ME2 FMU's numberOfEventIndicators;
    fmpy's validation passes on all the model's FMUs (four; three for :data:`NO_ME2`)."""
    assert list(fmus[name]) == [v for v in VARIANTS if not (v == "ME2" and name in NO_ME2)]
    for variant in fmus[name]:
        path = fmus[name][variant]
        assert validate_fmu(str(path)) == [], variant
        md = read_model_description(str(path))
        assert md.numberOfEventIndicators == (indicators if variant.startswith("ME") else 0), variant
        assert md.fmiVersion.split(".")[0] == variant[-1], (variant, md.fmiVersion)        # the kind and FMI
        assert (md.modelExchange is not None, md.coSimulation is not None) == (variant[:2] == "ME", variant[:2] == "CS")


def test_discrete_variables_are_shown_discrete_and_internals_hidden(fmus):
    with zipfile.ZipFile(fmus["Tank"]["ME3"]) as archive:
        root = ET.fromstring(archive.read("modelDescription.xml"))
    variables = {v.get("name"): v for v in root.find("ModelVariables")}
    assert variables["on"].get("variability") == "discrete" and variables["on"].get("causality") == "output"
    for name in ("n", "t_full"):
        assert variables[name].get("variability") == "discrete" and variables[name].get("causality") == "local"
    assert not [n for n in variables if n.startswith(("__wmr_m", "__wmr_q", "__wmr_n"))]
    indicators = [e.get("valueReference") for e in root.find("ModelStructure").findall("EventIndicator")]
    assert [variables_by_vr.get("name") for variables_by_vr in root.find("ModelVariables")
            if variables_by_vr.get("valueReference") in indicators] == ["__wmr_z0", "__wmr_z1", "__wmr_z2"]
    md = read_model_description(str(fmus["Tank"]["ME2"]))
    assert {v.name: v.variability for v in md.modelVariables}["n"] == "discrete"


# --------------------------------------------------------------------------------------
# Against the references
# --------------------------------------------------------------------------------------

@pytest.mark.parametrize("variant", VARIANTS)
def test_tank_relay_and_when_against_the_closed_form(fmus, variant):
    """The relay switches at the closed form's times; ``when`` counts the fillings and samples the time."""
    stop = 6.0
    res = _run(fmus["Tank"][variant], stop, ["level", "on", "n", "t_full", "twice"])
    t = res["time"]
    h_ref, ups, switches = _tank_reference(t, stop)
    tol = 2e-8 if variant.startswith("CS") else 5e-8
    assert np.max(np.abs(res["level"] - h_ref)) < tol
    away = np.min(np.abs(t[:, None] - switches[None, :]), axis=1) > 1e-6
    n_ref = np.array([np.sum(ups <= ti) for ti in t])
    np.testing.assert_array_equal(res["n"][away], n_ref[away])
    np.testing.assert_array_equal(res["twice"][away], n_ref[away] >= 2)
    last = np.array([ups[ups <= ti].max() if np.any(ups <= ti) else -1.0 for ti in t])
    np.testing.assert_allclose(res["t_full"][away], last[away], atol=1e-6)   # event times via when
    assert np.all(res["on"][away] == np.array([np.sum(switches <= ti) % 2 == 0 for ti in t])[away])
    if variant.startswith("ME"):
        found = _event_times(res)
        assert len(found) == len(switches[switches <= stop])
        np.testing.assert_allclose(found, switches[switches <= stop], atol=1e-6)


@pytest.mark.parametrize("variant", VARIANTS)
def test_when_elsewhen_relay_against_the_closed_form(fmus, variant):
    res = _run(fmus["TankWhen"][variant], 6.0, ["level", "on"])
    h_ref, _, switches = _tank_reference(res["time"], 6.0)
    assert np.max(np.abs(res["level"] - h_ref)) < (2e-8 if variant.startswith("CS") else 5e-8)
    if variant.startswith("ME"):
        np.testing.assert_allclose(_event_times(res), switches[switches <= 6.0], atol=1e-6)


@pytest.mark.parametrize("variant", VARIANTS)
def test_coulomb_friction_against_the_closed_form(fmus, variant):
    """sign(v): the velocity's zero crossings at k pi (before the mass sticks at 5 pi) and the motion."""
    stop = 4.5 * math.pi
    res = _run(fmus["Friction"][variant], stop, ["pos"])
    x_ref, crossings = _friction_reference(res["time"])
    assert np.max(np.abs(res["pos"] - x_ref)) < (1e-9 if variant.startswith("CS") else 2e-7)
    if variant.startswith("ME"):
        found = _event_times(res)
        found = found[found > 1e-6]     # sign(0) = 0 at the start: the first mode switch at t ~ 1e-9 s
        np.testing.assert_allclose(found, crossings, atol=1e-6)


@pytest.mark.parametrize("variant", VARIANTS)
def test_breakaway_against_the_closed_form(fmus, variant):
    """Stiction with a discrete stuck state: the block stays put while F = t < F_s = 2, then slides
    against F_c = 1: v = t^2/2 - t, x = t^3/6 - t^2/2 + 2/3 after t = 2 (m = 1). At the breakaway
    sign(0) = 0 for the first ~1e-10 s of sliding: an error ~1e-9."""
    res = _run(fmus["Breakaway"][variant], 4.0, ["pos", "stuck"])
    t = res["time"]
    ref = np.where(t < 2.0, 0.0, t**3 / 6 - t**2 / 2 + 2.0 / 3.0)
    assert np.max(np.abs(res["pos"] - ref)) < 1e-8
    away = np.abs(t - 2.0) > 1e-6
    np.testing.assert_array_equal(res["stuck"][away], (t < 2.0)[away])
    if variant.startswith("ME"):
        np.testing.assert_allclose(_event_times(res)[:1], [2.0], atol=1e-6)


@pytest.mark.parametrize("variant", VARIANTS)
def test_a_relation_on_an_input_follows_the_input(fmus, variant):
    """u steps from 1 to -1 at t = 0.5 (fmpy: a time event for ME; for CS the input is set before the
    doStep starting at 0.5, and the FMU's event iteration at the step's start re-evaluates the mode):
    x = t, then 1 - t."""
    signals = np.array([(0.0, 1.0), (0.5, 1.0), (0.5, -1.0), (1.0, -1.0)], dtype=[("time", float), ("u", float)])
    res = simulate_fmu(str(fmus["Relay"][variant]), stop_time=1.0, output_interval=0.01, input=signals,
                       relative_tolerance=1e-10, output=["y"])
    ref = np.where(res["time"] <= 0.5, res["time"], 1.0 - res["time"])
    assert np.max(np.abs(res["y"] - ref)) < 1e-7


@pytest.mark.parametrize("variant", VARIANTS)
def test_rate_limit_min_max_against_solve_ivp(fmus, saturation_segments, variant):
    segments, kinks = saturation_segments
    res = _run(fmus["Saturation"][variant], SATURATION_STOP, ["y"])
    t = res["time"]
    assert t[-1] == SATURATION_STOP
    x_ref = _saturation_reference(t, segments)
    assert np.max(np.abs(res["y"] - x_ref)) < (1e-10 if variant.startswith("CS") else 5e-8)
    if variant.startswith("ME"):
        np.testing.assert_allclose(_event_times(res), kinks, atol=1e-6)


@pytest.mark.parametrize("variant", VARIANTS)
def test_abs_without_events_against_the_closed_form(fmus, variant):
    """x' = 1 - |x| from -0.5: x = 0.5 e^t - 1 until ln 2, then 1 - e^(ln 2 - t); no event (RK4 across
    the kink in x'' loses accuracy only in the one step containing it)."""
    res = _run(fmus["Kink"][variant], 3.0, ["y"])
    t = res["time"]
    ref = np.where(t < math.log(2), 0.5 * np.exp(t) - 1, 1 - np.exp(math.log(2) - t))
    assert np.max(np.abs(res["y"] - ref)) < 1e-7
    assert len(_event_times(res)) == 0


def _logged_counts(fmu: Path, stop: float, outputs: list[str], interval: float):
    """``_run`` with the CS FMU's logging on: the result and its counts since initialization."""
    messages: list[str] = []
    try:
        res = simulate_fmu(str(fmu), stop_time=stop, output_interval=interval, relative_tolerance=1e-10,
                           output=outputs, debug_logging=True,
                           logger=lambda *a: messages.append(a[-1].decode() if isinstance(a[-1], bytes) else a[-1]))
    finally:
        restore_fmpy_logger()   # fmpy's FMI 2 logger proxy keeps the lambda otherwise (see fmu_testing)
    found = re.search(r"since initialization: (\d+) steps, (\d+) rejected, (\d+) evaluations, (\d+) events",
                      messages[-1])
    return res, dict(zip(("steps", "rejected", "evaluations", "events"), map(int, found.groups())))


@pytest.mark.parametrize("variant", ["CS3", "CS2"])
def test_an_event_located_inside_the_step_and_without(fmus, variant):
    """x' = (if x > 0.5 then 0 else 1): x = min(t, 0.5). With the event the CS FMU locates the switch
    inside its step (bisection on recomputed steps to 1e-12 of the step) and stops x within the
    hysteresis of 0.5 (measured 2e-10), rejecting no step. The noEvent/smooth versions switch inside
    a step, unseen but by the error estimate: the steps straddling the switch are rejected and shrunk
    until their estimate passes the tolerance (1e-10), which bounds the error there (measured 1.1e-9,
    with 24 rejected steps against none); a fixed step would leave up to a whole step's overshoot."""
    errors, counts = {}, {}
    for name in ("Stop", "StopNoEvent", "StopSmooth"):
        res, counts[name] = _logged_counts(fmus[name][variant], 1.0, ["y"], 0.003)
        errors[name] = np.max(np.abs(res["y"] - np.minimum(res["time"], 0.5)))
    assert errors["Stop"] < 1e-8 and counts["Stop"]["events"] == 1 and counts["Stop"]["rejected"] == 0, (errors, counts)
    for name in ("StopNoEvent", "StopSmooth"):
        assert errors[name] < 1e-7 and counts[name]["events"] == 0, (name, errors, counts)
        assert counts[name]["rejected"] >= 10, (name, counts)


@pytest.mark.parametrize("name, signal, stop", [("Tank", "level", 6.0), ("Friction", "pos", 4.5 * math.pi),
                                                ("Saturation", "y", 10.0)])
def test_me_with_cvode_against_cs(fmus, name, signal, stop):
    """fmpy's CVode on the ME FMUs against the CS FMUs: within 1e-4 of each signal's range (the brief
    asks 2 %); measured < 3e-8 of the range."""
    runs = {v: _run(fmus[name][v], stop, [signal]) for v in VARIANTS}
    grid = runs["CS3"]["time"]
    span = np.ptp(runs["CS3"][signal])
    for v in ("ME3", "ME2", "CS2"):
        t, y = runs[v]["time"], runs[v][signal]
        keep = np.concatenate([[True], np.diff(t) > 0])       # the row after each event
        interp = np.interp(grid, t[keep], y[keep])
        assert np.max(np.abs(interp - runs["CS3"][signal])) < 1e-4 * span, v


@pytest.mark.parametrize("variant", VARIANTS)
def test_the_projects_adapter_runs_the_event_fmus(fmus, tmp_path, variant):
    """``wmr-cosim simulate`` (the project's adapter, its own bisection and event iteration for ME)."""
    csv = tmp_path / "tank.csv"
    assert main(["simulate", str(fmus["Tank"][variant]), "--stop-time", "6", "--output-interval", "0.01",
                 "--output-variables", "level", "n", "--output-file", str(csv), "--out", str(tmp_path / "sim"),
                 "--no-plots"]) == 0
    data = np.genfromtxt(csv, delimiter=",", names=True)
    h_ref, ups, switches = _tank_reference(data["time"], 6.0)
    assert np.max(np.abs(data["level"] - h_ref)) < 1e-6
    away = np.min(np.abs(data["time"][:, None] - switches[None, :]), axis=1) > 1e-6
    np.testing.assert_array_equal(data["n"][away], [np.sum(ups <= ti) for ti in data["time"][away]])


@pytest.mark.parametrize("variant", VARIANTS)
def test_the_initial_event_iteration_follows_the_start_values(fmus, variant):
    """A start level above h_high set before initialisation: the initial event iteration (in the FMU)
    turns the pump off (pre(on) = true, h < h_high false), so the level falls from 1.8 to h_low = 0.5
    at t = 1.3, then rises at 2."""
    res = simulate_fmu(str(fmus["Tank"][variant]), stop_time=1.5, output_interval=0.01, start_values={"h": 1.8},
                       relative_tolerance=1e-10, output=["level", "on"])
    t = res["time"]
    ref = np.where(t <= 1.3, 1.8 - t, 0.5 + 2 * (t - 1.3))
    assert np.max(np.abs(res["level"] - ref)) < 5e-8
    assert not res["on"][0]


@pytest.mark.parametrize("variant", VARIANTS)
def test_the_event_iteration_settles_the_modes_before_pre_values(fmus, variant):
    """At x = 1 the relation x > 1 switches, and c = (s > 0.5) follows one pass later. The modes settle
    first with the pre values held (Modelica: pre(v) is the value before the event), so a and c are
    equal whenever pre(latch) is replaced and the latch stays false; taking pre(latch) := latch in
    the pass where c still lags would set it for good."""
    res = _run(fmus["Latch"][variant], 2.0, ["latch"])
    assert not np.any(res["latch"])


def test_the_event_iteration_and_start_values():
    """The ExplicitODE's own event iteration (build time): the relay's pre-value hysteresis."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        (root / "Tank.mo").write_text(MODELS["Tank"].strip() + "\n")
        ode = load_explicit_ode(root, "Tank")
    ev = ode.events
    names = [v.name for v in ev.discrete]
    p = [v.start for v in ode.parameters]
    d0 = [v.start for v in ev.discrete]
    on = names.index("__wmr_q0")
    assert d0[on] == 1.0                        # on(start=true) and h = 1 < h_high: stays on
    for h, pre_on, expected in [(1.0, 0.0, 0.0), (0.4, 0.0, 1.0), (1.6, 1.0, 0.0), (1.0, 1.0, 1.0)]:
        d = list(d0)
        d[on] = pre_on
        assert ev.iterate(0.0, [h], [], p, d)[on] == expected, (h, pre_on)


def test_refused_constructs_are_one_line(tmp_path):
    (tmp_path / "Bad.mo").write_text(
        'model Bad "when in if"\n  Real x(start=1);\n  discrete Real a;\nequation\n  der(x) = -x;\n'
        '  if x > 0 then\n    when x < 0.5 then\n      a = x;\n    end when;\n  else\n    a = 0;\n  end if;\nend Bad;\n')
    with pytest.raises(ModelicaBuildError) as info:
        load_explicit_ode(tmp_path, "Bad")
    assert "\n" not in str(info.value) and "unsupported construct" in str(info.value)


@pytest.mark.parametrize("name, signal, stop, tol", [("Tank", "level", 6.0, 2e-8), ("Friction", "pos", 4.5 * math.pi, 1e-8),
                                                     ("Saturation", "y", 10.0, 1e-8), ("Stop", "y", 1.0, 1e-8),
                                                     ("Kink", "y", 3.0, 1e-7)])
def test_rumoca_compiles_the_event_models_and_agrees(library, fmus, name, signal, stop, tol):
    """rumoca 0.10.2 (an independent Modelica compiler, its own event handling) compiles the if/when/pre/
    sign/min/max/abs models; it meets the closed forms here to ~1e-9 (measured: tank 2e-13, friction
    8e-11, rate limit 6e-9), and the CS3 FMU meets rumoca within the FMU's hysteresis drift."""
    from orchestrate.studies.toolchains.rumoca_backend import RumocaBackend

    run = RumocaBackend().simulate(library / "Ev", f"Ev.{name}", [signal], inputs={}, parameters=None,
                                   stop_time=stop, step=0.01, rtol=1e-10, atol=1e-12)
    cs = _run(fmus[name]["CS3"], stop, [signal])
    keep = np.concatenate([np.diff(run.time) > 0, [True]])     # rumoca adds rows at its events
    assert run.time[keep][-1] >= stop - 1e-9 and len(run.time[keep]) >= len(cs["time"])
    rumoca = np.interp(cs["time"], run.time[keep], run.signals[signal][keep])
    assert np.max(np.abs(rumoca - cs[signal])) < tol
