"""The Co-Simulation layer's snap of sample instants onto communication points, at its limits.

The CS contract (``orchestrate/compiler/cosim_wrap.py``, tests/compiler/test_time_events.py): a
sample due at a communication point is taken at the start of the next ``doStep``, with the inputs set
for it; the outputs read at a point show the samples before it. The importer's time and the model's
``start + n interval`` differ in their last bits, so "at" means within the CS layer's snap
(``c/wmr_dopri5_events.h``: ``wmr_ev_snap``), while the model takes an instant ``T`` as due from
``T - TIME_EVENT_TOLERANCE (|T| + interval)`` (its slack, ``event_lowering.py``).

The reference is the closed form of that contract, written here from the grid the test drives (no
part of the build): with the inputs ``u_k`` set at ``t_k`` and the sample ``T`` at the point ``t_m``
(``|t_m - T|`` within rounding), the output read at ``t_k`` is ``n = 1`` for ``k > m`` and 0 before,
``held = u_m`` after, and ``s`` (``der(s) = held``) is ``u_m (t_k - t_m)``: a constant integrand, which
any integrator that starts it at ``t_m`` gets to rounding. A sample taken a step early (at the previous
point, or inside the step before it) holds ``u_{m-1}`` and integrates over one more step; one
missed shows ``n = 0``; one doubled ``n = 2``.

The grids are built as an importer builds them: by summing the step (``t += H``), which is where
the last bits come from (0.001 summed a thousand times is 1 + 6.7e-16), and by ``t0 + k H``.

Cases:

* an interval much longer than the instant and the step (``sample(1, 1000)``, ``H`` = 1 ms): the
  model's slack (1e-9 x 1001 = 1e-6 s) is a hundred times the snap (1e-8 x 1.001 = 1e-8 s). Before the
  CS layer checked for state events with the time events masked, it looked for one at
  ``T - snap``, inside the slack: the sample showed as a state event of the step before, located at
  ``T - slack`` and taken with that step's inputs. That check was right only while the snap exceeds
  the slack, ``1e-8 (|T| + H) > 1e-9 (|T| + interval)``, i.e. ``interval < 9 |T| + 10 H`` (9.01 s
  here): the intervals 8.9 and 9.1 s sit on either side of that boundary;
* an instant near 1e6 s, ``H`` = 0.1 s: a unit in the last place of the time is 1.2e-10 s, the
  model's slack 1e-3 s, and a snap growing with ``|T|`` alone (1e-8 x 1e6 = 1e-2 s) is a tenth of
  the step; at ``|T|`` = 2e5 s and ``H`` = 1 ms it would be twice the step and take the sample at the
  point before: the snap is at most a fraction of the step (``WMR_EV_TSNAP_STEP``);
* a grid whose point lies a fraction of the snap before the instant (an importer's time off by more than
  rounding): the sample is taken at that point, and the outputs read there are those of the point --
  ``y_t = time`` reads ``t_k`` exactly (the closed form), not the instant (the layer set the time to
  the instant at the end of such a doStep, and ``time`` read up to the snap, 1 ms at 1e6 s, ahead);
* the same at ``|T|`` = 2e5 s, ``H`` = 1 ms and 2 ms (the snap capped at 1 % of the step, the model's
  slack 2e-4 s a fifth or a tenth of the step). With 2 ms the summed points drift above the instants
  (by 8.7e-11 and 3.9e-9 s): a snap without its ``|T|`` term (1e-8 H = 2e-11 s) would leave the instant
  inside the step before its point, cut that step there and take the sample with its inputs.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fmu_testing import cs_run, open_fmu, write_modelica_package

pytestmark = pytest.mark.slow

MODEL = '''
model Snap "a sampled input, held, and its integral"
  parameter Real t0 = 1 "start";
  parameter Real T = 1000 "interval";
  input Real u "sampled input";
  discrete Real n(start = 0) "instants passed";
  discrete Real held(start = 0) "u at the last instant";
  Real s(start = 0) "integral of held";
  output Real y_n "n";
  output Real y_held "held";
  output Real y_s "s";
  output Real y_t "time";
equation
  der(s) = held;
  when sample(t0, T) then
    n = pre(n) + 1;
    held = u;
  end when;
  y_n = n;
  y_held = held;
  y_s = s;
  y_t = time;
end Snap;
'''


@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> dict[str, Path]:
    from orchestrate.compiler.cosim_wrap import wrap_cosim
    from orchestrate.compiler.fmu_writer import write_me_fmu
    from orchestrate.compiler.frontend import load_explicit_ode

    library = write_modelica_package(tmp_path_factory.mktemp("snaplib"), "Sn", {"Snap": MODEL})
    out = tmp_path_factory.mktemp("snapfmus")
    objects = out / ".objects"   # the gcc objects shared as wmr-cosim build shares them
    me3 = write_me_fmu(load_explicit_ode(library, "Sn.Snap"), out / "Snap_ME3.fmu", object_cache=objects)
    return {"CS3": wrap_cosim(me3, out / "Snap_CS3.fmu", fmi_version=3, object_cache=objects),
            "CS2": wrap_cosim(me3, out / "Snap_CS2.fmu", fmi_version=2, object_cache=objects)}


def _grid(first: float, step: float, count: int, summed: bool) -> np.ndarray:
    """``count + 1`` points from ``first``: summed as ``t += step`` (an importer's loop), or ``first + k step``."""
    if not summed:
        return first + step * np.arange(count + 1)
    t, points = first, [first]
    for _ in range(count):
        t += step
        points.append(t)
    return np.array(points)


def _check(rows: np.ndarray, grid: np.ndarray, instants: list[float], u: np.ndarray, step: float) -> None:
    """The outputs (n, held, s) read at each grid point against the contract (module docstring)."""
    ms = [int(np.argmin(np.abs(grid - T))) for T in instants]
    for T, m in zip(instants, ms):
        # a point at each instant, within the importer's drift (a thousand sums of 1 ms at 2e5 s: 1.1e-8 s),
        # well inside the snap (here >= 1e-8 (|T| + H) or 1 % of the step)
        assert abs(grid[m] - T) < 1e-3 * step, "the grid has a point at each instant"
    n_ref = np.array([sum(k > m for m in ms) for k in range(len(grid))], dtype=float)
    np.testing.assert_array_equal(rows[:, 0], n_ref)   # none early, none missed, none doubled
    held_ref = np.zeros(len(grid))
    s_ref = np.zeros(len(grid))
    for k in range(len(grid)):
        done = [m for m in ms if k > m]
        if done:
            held_ref[k] = u[done[-1]]
        for i, m in enumerate(done):   # held from the point of its instant to that of the next, or to t_k
            end = grid[done[i + 1]] if i + 1 < len(done) else grid[k]
            s_ref[k] += u[m] * (end - grid[m])
    np.testing.assert_array_equal(rows[:, 1], held_ref)
    # s: a piecewise-constant integrand, which Dormand-Prince integrates exactly but for rounding: of the
    # time (an ulp of t per step, a few steps per doStep) times |held| <= 1.2e3, and of s itself
    tol = 100 * np.spacing(max(abs(grid[-1]), 1.0)) * np.abs(u).max() + 1e-13 * np.abs(s_ref).max()
    np.testing.assert_allclose(rows[:, 2], s_ref, rtol=0, atol=tol)


@pytest.mark.parametrize("variant", ["CS3", "CS2"])
@pytest.mark.parametrize("first, count, summed", [
    pytest.param(0.0, 1010, True, id="summed-from-0"),      # 1 + 6.7e-16 at the instant
    pytest.param(0.99, 20, True, id="summed-from-0.99"),
    pytest.param(0.99, 20, False, id="multiplied"),
])
@pytest.mark.parametrize("interval", [8.9, 9.1, 1000.0])
def test_sample_at_a_point_is_taken_there_for_an_interval_longer_than_the_snap(fmus, tmp_path, variant, first,
                                                                                count, summed, interval):
    step = 1e-3
    grid = _grid(first, step, count, summed)
    u = 10.0 + np.arange(len(grid), dtype=float)   # a new input at every point: a step early shows
    fmu = open_fmu(fmus[variant], tmp_path / "x")
    rows = cs_run(fmu, grid, lambda t: {"u": float(u[np.searchsorted(grid, t)])}, params={"t0": 1.0, "T": interval},
                  outputs=["y_n", "y_held", "y_s"])
    _check(rows, grid, [1.0], u, step)


@pytest.mark.parametrize("variant", ["CS3", "CS2"])
@pytest.mark.parametrize("start, interval, step, count", [
    pytest.param(1e6, 1.0, 0.1, 25, id="1e6-step-0.1"),
    pytest.param(2e5, 1.0, 1e-3, 1100, id="2e5-step-1ms"),       # the sums drift below the instants
    pytest.param(2e5, 1.0, 2e-3, 600, id="2e5-step-2ms-drift-up"),  # above them: +8.7e-11, +3.9e-9 s
])
def test_sample_near_a_large_time_is_taken_at_its_point(fmus, tmp_path, variant, start, interval, step, count):
    grid = _grid(start - 10 * step, step, count, True)
    u = 10.0 + np.arange(len(grid), dtype=float)
    instants = [T for T in (start, start + interval) if T < grid[-1] - 0.5 * step]
    fmu = open_fmu(fmus[variant], tmp_path / "x")
    rows = cs_run(fmu, grid, lambda t: {"u": float(u[np.searchsorted(grid, t)])},
                  params={"t0": start, "T": interval}, outputs=["y_n", "y_held", "y_s"])
    _check(rows, grid, instants, u, step)


@pytest.mark.parametrize("variant", ["CS3", "CS2"])
@pytest.mark.parametrize("start, step, early", [
    pytest.param(1e6, 0.1, 5e-5, id="1e6-step-0.1"),      # snap 1e-3 s (1 % of the step), slack 1e-3 s
    pytest.param(1.0, 1e-3, 5e-9, id="1-step-1ms"),       # snap 1.0e-8 s, slack 2e-9 s
])
def test_the_outputs_read_at_a_point_are_those_of_the_point(fmus, tmp_path, variant, start, step, early):
    """A point ``early`` (within the snap) before the instant: the sample is taken there (the contract of
    :func:`_check`), and ``y_t = time`` read after each doStep is the communication point ``t_k`` bit for
    bit -- the FMU is at ``t_k`` (FMI: ``doStep`` computes the state at ``tc + h``), whether or not an
    instant follows within the snap. Reference: the grid itself (``y_t = time``, no arithmetic)."""
    grid = _grid(start - 10 * step - early, step, 20, True)
    m = int(np.argmin(np.abs(grid - start)))
    assert 0.5 * early < start - grid[m] < 2 * early        # the point before the instant, by about ``early``
    u = 10.0 + np.arange(len(grid), dtype=float)
    fmu = open_fmu(fmus[variant], tmp_path / "x")
    rows = cs_run(fmu, grid, lambda t: {"u": float(u[np.searchsorted(grid, t)])},
                  params={"t0": start, "T": 1.0}, outputs=["y_n", "y_held", "y_s", "y_t"])
    _check(rows[:, :3], grid, [start], u, step)
    np.testing.assert_array_equal(rows[:, 3], grid)
