"""Time events ``when sample(start, interval)`` in the Modelica -> FMU build (issue 25), in ME3, ME2, CS3, CS2.

References, each independent of the build: closed forms written in this file from the Modelica
semantics (3.7.5: ``sample(start, interval)`` is true at ``start + k interval``, ``k >= 0``, and
only during the event iteration there), evaluated by numpy; the FMUs are run by fmpy's
``simulate_fmu`` (its own CVode for ME, its own doStep loop for CS), an importer the project did
not write.

Which instant an output at time ``t`` shows:

* ME: fmpy stops at ``nextEventTime`` and records a row before and one after the event; the last
  row at ``t`` shows every sample ``t_k <= t``;
* CS: a sample due at a communication point is taken at the start of the next ``doStep``, with
  the inputs set for it, so the outputs at ``t`` show the samples ``t_k < t``; samples strictly
  inside a step are taken there, with the inputs of the step's start.

The model also integrates the held value (``der(s) = held``): piecewise constant, so any
integrator that stops exactly at each instant gets ``s`` to rounding; one that stepped over an
instant, or handled it late, would integrate the old value past it.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from fmu_testing import VARIANTS, build_variants, write_modelica_package
from orchestrate.compiler.event_lowering import TIME_EVENT_TOLERANCE
from orchestrate.compiler.frontend import ModelicaBuildError, load_explicit_ode
from orchestrate.compiler.frontend.events import MAX_EVENT_ITERATIONS
from orchestrate.native_build import read_c_source

pytestmark = pytest.mark.slow

T, T0 = 0.1, 0.05   # interval and start of the sample in Sampled

MODELS = {
    "Sampled": f'''
model Sampled "a sampled counter, a sampled-and-held signal and its integral"
  parameter Real T = {T} "interval";
  parameter Real t0 = {T0} "start";
  input Real u "sampled input";
  discrete Real n(start = 0) "instants passed";
  discrete Real held(start = 0) "sin(t_k) + u(t_k)";
  Real s(start = 0) "integral of held";
  output Real y_n "n";
  output Real y_held "held";
  output Real y_s "s";
equation
  der(s) = held;
  when sample(t0, T) then
    n = pre(n) + 1;
    held = sin(time) + u;
  end when;
  y_n = n;
  y_held = held;
  y_s = s;
end Sampled;
''',
    "Counter": '''
model Counter "a sampled counter without continuous states, with a phase built by pre()"
  parameter Real T = 0.25 "interval";
  discrete Real n(start = 0) "instants passed";
  discrete Real acc(start = 1) "doubled at each instant";
  output Real y_n "n";
  output Real y_acc "acc";
equation
  when sample(0, T) then
    n = pre(n) + 1;
    acc = 2*pre(acc);
  end when;
  y_n = n;
  y_acc = acc;
end Counter;
''',
}

def interval_model(name: str, interval: str) -> str:
    """A model counting ``sample(0, T)`` with the parameter ``T = interval`` (its text as written)."""
    return f'''
model {name}
  parameter Real T = {interval};
  Real x(start = 1);
  discrete Real n(start = 0);
equation
  der(x) = 1;
  when sample(0, T) then
    n = pre(n) + 1;
  end when;
end {name};
'''


REFUSED = {
    "StateInterval": ('''
model StateInterval
  Real x(start = 1);
  discrete Real n(start = 0);
equation
  der(x) = 1;
  when sample(0, x) then
    n = pre(n) + 1;
  end when;
end StateInterval;
''', r"sample\(0, x\).* must be parameter expressions"),
    "ZeroInterval": (interval_model("ZeroInterval", "0"), r"interval that is not positive"),
    "NegativeInterval": (interval_model("NegativeInterval", "-0.1"), r"interval that is not positive"),
    "OneArgument": ('''
model OneArgument
  Real x(start = 1);
  discrete Real n(start = 0);
equation
  der(x) = 1;
  when sample(0.5) then
    n = pre(n) + 1;
  end when;
end OneArgument;
''', r"sample takes a start time and an interval"),
}


@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> dict[str, dict[str, Path]]:
    library = write_modelica_package(tmp_path_factory.mktemp("telib"), "Te", MODELS, "Time event test models")
    out = tmp_path_factory.mktemp("tefmus")   # the gcc objects shared as wmr-cosim build shares them
    return {name: build_variants(library, f"Te.{name}", out, object_cache=out / ".objects") for name in MODELS}


def _u(t):
    """The input signal: a ramp, which fmpy interpolates linearly between the rows of the table."""
    return 2.0 * np.asarray(t) - 0.3


def _last_rows(result) -> tuple[np.ndarray, np.ndarray]:
    """The last row at each recorded time (after the event where fmpy recorded before and after)."""
    t = result["time"]
    keep = np.concatenate([t[1:] != t[:-1], [True]])
    return t[keep], keep


def _instants(t0: float, interval: float, stop: float) -> np.ndarray:
    return t0 + interval * np.arange(int(np.floor((stop - t0) / interval + 1e-9)) + 1)


def _sampled_closed_form(t: np.ndarray, stop: float, step_starts: np.ndarray | None):
    """(n, held, s) at each ``t``: the samples ``t_k <= t`` (ME, ``step_starts`` None) or ``t_k < t`` (CS)
    with ``held_k = sin(t_k) + u`` (u at t_k for ME and for a sample at a step start; for a sample
    inside a CS step, u at that step's start), ``s`` the exact integral of the held value."""
    tk = _instants(T0, T, stop + T)
    if step_starts is None:
        u_k = _u(tk)
    else:   # the inputs a CS FMU holds over each step: those set at the step's start
        idx = np.searchsorted(step_starts, tk + 1e-9 * T, side="right") - 1
        u_k = _u(step_starts[np.clip(idx, 0, None)])
    held_k = np.sin(tk) + u_k
    n, held, s = np.zeros(len(t)), np.zeros(len(t)), np.zeros(len(t))
    for i, ti in enumerate(t):
        m = int(np.sum(tk <= ti + 1e-9 * T)) if step_starts is None else int(np.sum(tk < ti - 1e-9 * T))
        n[i] = m
        held[i] = held_k[m - 1] if m else 0.0
        ends = np.minimum(np.append(tk[1:m], ti), ti)
        s[i] = float(np.sum(held_k[:m] * (ends - tk[:m]))) if m else 0.0
    return n, held, s


def _input_table(stop: float) -> np.ndarray:
    t = np.linspace(0.0, stop, 11)
    return np.array(list(zip(t, _u(t))), dtype=[("time", float), ("u", float)])


@pytest.mark.parametrize("variant, interval", [
    *[pytest.param(v, 0.05, id=f"step-half-T-{v}") for v in VARIANTS],
    # the ME output interval does not change where the events are: the longer step is a CS case only
    *[pytest.param(v, 0.25, id=f"step-2.5T-{v}") for v in VARIANTS if v.startswith("CS")],
])
def test_sampled_counter_held_value_and_integral(fmus, variant, interval):
    """n, the held sin(t_k) + u(t_k) and its integral equal the closed form; in ME every
    instant is a time event of its own (fmpy records a row before and after it); with a CS
    step of 2.5 intervals the samples inside a step are taken there (the integrator stops on
    them: the integral of the held value is exact only if it does).

    Tolerances: n exactly; the held value 1e-12 (sin and the input's linear interpolation by
    fmpy, both evaluated at the same instants; the instants t0 + k T rounded); s 1e-9: CS, the
    Dormand-Prince steps of a piecewise-constant derivative are exact up to rounding; ME,
    fmpy's CVode at rtol 1e-10 on the same (its error control is exact on a constant rate,
    what is left is its stopping at each instant).
    """
    stop = 1.0
    res = simulate_fmu(str(fmus["Sampled"][variant]), stop_time=stop, output_interval=interval,
                       relative_tolerance=1e-10, input=_input_table(stop), output=["y_n", "y_held", "y_s"])
    t, keep = _last_rows(res)
    cs = variant.startswith("CS")
    n, held, s = _sampled_closed_form(t, stop, np.arange(0.0, stop, interval) if cs else None)
    np.testing.assert_array_equal(res["y_n"][keep], n)
    np.testing.assert_allclose(res["y_held"][keep], held, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res["y_s"][keep], s, rtol=0, atol=1e-9)
    if not cs:   # every instant is an event of its own: a row before it (the held value before) and after
        ev = res["time"][1:][np.diff(res["time"]) == 0.0]
        np.testing.assert_allclose(ev, _instants(T0, T, stop), rtol=0, atol=1e-12)


@pytest.mark.parametrize("variant", VARIANTS)
def test_stateless_counter_and_pre(fmus, variant):
    """A model of discrete variables only (no continuous state): n(t) = #{k >= 0: k T <= t}
    (ME) or < t (CS), acc = 2^n exactly; the first sample, at the start time, fires after the
    initialization (not during it: n = 0 and acc = 1 at the initial row of a CS run)."""
    stop, interval = 1.0, 0.125
    res = simulate_fmu(str(fmus["Counter"][variant]), stop_time=stop, output_interval=interval,
                       output=["y_n", "y_acc"])
    t, keep = _last_rows(res)
    tk = 0.25 * np.arange(5)
    if variant.startswith("CS"):
        n = np.array([np.sum(tk < ti - 1e-12) for ti in t])
        assert res["y_n"][0] == 0.0 and res["y_acc"][0] == 1.0
    else:
        n = np.array([np.sum(tk <= ti + 1e-12) for ti in t])
    np.testing.assert_array_equal(res["y_n"][keep], n)
    np.testing.assert_array_equal(res["y_acc"][keep], 2.0 ** n)


@pytest.mark.parametrize("variant", VARIANTS)
def test_time_event_fmus_validate(fmus, variant):
    """fmpy's validation (the FMI schemas and its own rules) passes on every variant, and each is the
    kind and FMI version its name says (fmpy runs either, so the tests above would not notice)."""
    for name in MODELS:
        assert validate_fmu(str(fmus[name][variant])) == []
        md = read_model_description(str(fmus[name][variant]))
        assert md.fmiVersion.split(".")[0] == variant[-1], (name, variant, md.fmiVersion)
        assert (md.modelExchange is not None, md.coSimulation is not None) == (variant[:2] == "ME", variant[:2] == "CS")


@pytest.mark.parametrize("name", sorted(REFUSED))
def test_bad_samples_refused_with_one_line(tmp_path, name):
    """A sample whose interval is not a parameter expression, is not positive, or that lacks an
    argument is refused with one line naming it."""
    text, pattern = REFUSED[name]
    library = write_modelica_package(tmp_path, "Te", {name: text}, "Time event test models")
    with pytest.raises(ModelicaBuildError, match=pattern) as info:
        load_explicit_ode(library, f"Te.{name}")
    assert "\n" not in str(info.value)


def _c_define(header: str, name: str) -> float:
    """The value of ``#define name <number>`` in the package's ``c/<header>`` (exactly one such line)."""
    found = re.findall(rf"^#define {name} ([0-9.eE+-]+)\b", read_c_source("orchestrate.compiler", header), re.M)
    assert len(found) == 1, (header, name, found)
    return float(found[0])


def test_the_c_layers_constants_agree_with_the_front_ends():
    """Constants the C layers hard-code and the Python front end states: the event iteration's passes
    (the front end's check at the start values must not accept what the FMU then refuses) and the CS
    layer's snap of a sample instant to a communication point (c/wmr_dopri5_events.h): at least the
    1e-9 relative with which importers compare times (fmpy's ``math.isclose``, the relative part of
    event_lowering.TIME_EVENT_TOLERANCE), and at most a small fraction of the step, so that the
    points either side of an instant are never taken for it. (The snap and the model's slack need no
    order: the layer checks for state events with the time events masked, test_time_events_snap.py.)"""
    assert _c_define("wmr_events.h", "WMR_EV_MAX_ITER") == MAX_EVENT_ITERATIONS
    assert _c_define("wmr_dopri5_events.h", "WMR_EV_TSNAP") >= TIME_EVENT_TOLERANCE > 0
    assert 0 < _c_define("wmr_dopri5_events.h", "WMR_EV_TSNAP_STEP") <= 0.1
