"""Event semantics the models of test_build_events.py do not reach (issue 26: mutations no test noticed).

* ``edge(b)`` written by the user (``b and not pre(b)``, Modelica 3.5 section 3.7.5): counting the
  rising edges of ``sin(t) > 0.5``;
* ``when`` and ``elsewhen`` firing at one event: the first branch whose condition became true wins
  (section 8.3.5: the conditions are tested in order);
* continuous ``a >= b`` and ``a <= b`` (relations with an event indicator; only ``>`` of a state and
  ``>=`` of discrete values are in test_build_events.py).

The models are written here (package ``Sem``) and built into all four FMUs (ME3, ME2, CS3, CS2); the
references are closed forms written here, independent of the build. fmpy runs the FMUs (ME: CVode at
relative tolerance 1e-10 with the FMU's event indicators; CS: the project's Dormand-Prince with its root
finding). Tolerances: a relation switches within ``HYSTERESIS * (1 + |lhs| + |rhs|)`` = 1.5e-10 of its
threshold and the piecewise-linear integrators are exact between events, so 1e-8 on the stopped
integrator bounds CVode's error at 1e-10 a decade above (test_build_events.py measures the same for
``Stop``); the counters and the when-values are compared exactly away from the events (1e-6 s).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu

from fmu_testing import VARIANTS, build_variants, write_modelica_package

MODELS = {
    "EdgeCount": '''
model EdgeCount "edge() counts the rising edges of sin(t) > 0.5"
  Real x(start=0) "sin(time)";
  Boolean b "x above 0.5";
  output Integer n(start=0) "Rising edges of b";
equation
  der(x) = cos(time);
  b = x > 0.5;
  n = if edge(b) then pre(n) + 1 else pre(n);
end EdgeCount;
''',
    "WhenFirst": '''
model WhenFirst "when and elsewhen firing at one event: the when branch wins; a later elsewhen alone"
  Real x(start=0) "time";
  Boolean b "x above 1";
  output Real v(start=0) "Set by the branch that fired";
equation
  der(x) = 1;
  b = x > 1;
  when b then
    v = 1;
  elsewhen b then
    v = 2;
  elsewhen x > 2 then
    v = 3;
  end when;
end WhenFirst;
''',
    "StopGe": '''
model StopGe "Integrators that stop at +-0.5, written with >= and <="
  Real x(start=0) "Rising";
  Real w(start=0) "Falling";
  output Real y "x";
  output Real yw "w";
equation
  der(x) = if x >= 0.5 then 0 else 1;
  der(w) = if w <= -0.5 then 0 else -1;
  y = x;
  yw = w;
end StopGe;
''',
}


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    """``fmus(name)`` -> ``{variant: path}``, each model built on first use (a model the build refuses
    fails only its own tests)."""
    root = write_modelica_package(tmp_path_factory.mktemp("semlib"), "Sem", MODELS, "Event semantics test models")
    out = tmp_path_factory.mktemp("semfmus")
    built: dict[str, dict[str, Path]] = {}

    def build(name: str) -> dict[str, Path]:
        if name not in built:
            built[name] = build_variants(root, f"Sem.{name}", out, object_cache=out / ".objects")
        return built[name]

    return build


def _run(fmu: Path, stop: float, outputs: list[str]):
    return simulate_fmu(str(fmu), stop_time=stop, output_interval=0.01, relative_tolerance=1e-10, output=outputs)


def _away(t: np.ndarray, events: list[float]) -> np.ndarray:
    return np.min(np.abs(t[:, None] - np.array(events)[None, :]), axis=1) > 1e-6


@pytest.mark.parametrize("variant", VARIANTS)
def test_edge_counts_the_rising_edges(fmus, variant):
    """sin(t) > 0.5 rises at pi/6 + 2 pi k and falls at 5 pi/6 + 2 pi k: over [0, 14] n is 0, then 1
    after pi/6, 2 after pi/6 + 2 pi, 3 after pi/6 + 4 pi; the falls do not count, nor does the start
    (b = false = pre(b) there)."""
    res = _run(fmus("EdgeCount")[variant], 14.0, ["n"])
    t = res["time"]
    rises = [math.pi / 6 + 2 * math.pi * k for k in range(3)]
    falls = [5 * math.pi / 6 + 2 * math.pi * k for k in range(2)]
    away = _away(t, rises + falls)
    expected = np.array([sum(r <= ti for r in rises) for ti in t])
    assert res["n"][0] == 0
    np.testing.assert_array_equal(res["n"][away], expected[away])


@pytest.mark.parametrize("variant", VARIANTS)
def test_when_wins_over_elsewhen_at_one_event(fmus, variant):
    """At t = 1 both ``b`` branches fire: v = 1 (the when branch), not 2; at t = 2 only the last
    elsewhen fires: v = 3."""
    res = _run(fmus("WhenFirst")[variant], 3.0, ["v"])
    t = res["time"]
    away = _away(t, [1.0, 2.0])
    expected = np.where(t < 1, 0.0, np.where(t < 2, 1.0, 3.0))
    np.testing.assert_array_equal(res["v"][away], expected[away])


@pytest.mark.parametrize("variant", VARIANTS)
def test_continuous_greater_equal_and_less_equal(fmus, variant):
    """x rises at rate 1 until x >= 0.5, w falls until w <= -0.5: y = min(t, 0.5), yw = -min(t, 0.5)."""
    res = _run(fmus("StopGe")[variant], 1.0, ["y", "yw"])
    t = res["time"]
    assert np.max(np.abs(res["y"] - np.minimum(t, 0.5))) < 1e-8
    assert np.max(np.abs(res["yw"] + np.minimum(t, 0.5))) < 1e-8


@pytest.mark.parametrize("name, signals, stop, events", [
    ("EdgeCount", ["n"], 14.0, [math.pi / 6 + 2 * math.pi * k for k in range(3)]
     + [5 * math.pi / 6 + 2 * math.pi * k for k in range(2)]),
    ("WhenFirst", ["v"], 3.0, [1.0, 2.0]),
    ("StopGe", ["y", "yw"], 1.0, [0.5])])
def test_rumoca_reads_the_semantics_the_same_way(fmus, tmp_path, name, signals, stop, events):
    """rumoca 0.10.2, an independent Modelica compiler with its own event handling, on the same models:
    it agrees with the CS3 FMU away from the events (the counters and when-values exactly; the stopped
    integrators to 1e-8, as above), so the closed forms above are Modelica's semantics as another
    tool reads them, not only this compiler's."""
    from orchestrate.studies.toolchains.rumoca_backend import RumocaBackend

    write_modelica_package(tmp_path, "Sem", {name: MODELS[name]}, "Event semantics test models")
    run = RumocaBackend().simulate(tmp_path / "Sem", f"Sem.{name}", signals, inputs={}, parameters=None,
                                   stop_time=stop, step=0.01, rtol=1e-10, atol=1e-12)
    cs = _run(fmus(name)["CS3"], stop, signals)
    keep = np.concatenate([np.diff(run.time) > 0, [True]])     # rumoca adds rows at its events
    assert run.time[keep][-1] >= stop - 1e-9
    away = _away(cs["time"], events)
    for s in signals:
        ref = np.interp(cs["time"], run.time[keep], run.signals[s][keep])
        if name == "StopGe":
            assert np.max(np.abs(ref - cs[s])) < 1e-8, s
        else:
            np.testing.assert_array_equal(ref[away], cs[s][away].astype(float))
