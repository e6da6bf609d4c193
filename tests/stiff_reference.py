"""Independent references of the stiff test models (``tests/data/StiffModels``, ``tests/plant/fmus_c``):
the same equations written again in numpy and solved by ``scipy.integrate.solve_ivp`` (Radau, BDF as
the cross-check) at ``rtol = 1e-10``, with analytic Jacobians and, for the diode bridge, event
functions for the diode switches (terminal events, restart with the new modes).

What makes them independent of what they check: no FMU, no CasADi, no code of the project; the
equations are written from the textbooks (Hairer & Wanner, *Solving ODEs II*, section IV.1, for Van der
Pol and Robertson) and from the circuit's node equations (the diode bridge); the integrators are SciPy's
implicit Runge-Kutta (Radau IIA, order 5) and its variable-order BDF, neither of which is SUNDIALS' CVode
that fmpy runs. The bridge's C FMU is written from the same node equations; its Modelica model is
built from components and connections instead (the compiler derives the equations), so the agreement
of the project's FMU with this reference checks the node equations themselves.

Absolute tolerances are per state: ``atol_k = rtol * s_k`` with ``s_k`` the smallest magnitude of state
``k`` at which its *relative* accuracy still matters (below ``s_k`` the error is controlled to
``rtol * s_k`` absolutely), see each model's ``atol``.

    ref = solve(VanDerPol(), 2000.0)                 # Radau, rtol 1e-10 (in tests: the stiff_references fixture)
    ref(np.linspace(0, 2000, 1001))["x1"]            # values on a time grid
    outliers(t, y, lambda s: ref(s)["x1"], dt=1e-6, dy=1e-7)   # indices outside the tube
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np
import pytest
from scipy.integrate import solve_ivp

__all__ = ["VanDerPol", "Robertson", "DiodeBridge", "Reference", "BudgetExceeded", "solve", "outliers", "tube", "tube_outliers", "RTOL",
           "MODELS", "TUBE", "NOMINAL_FACTOR", "shared_reference", "stiff_references"]

#: Relative tolerance of every reference run.
RTOL = 1e-10


@dataclass(frozen=True)
class VanDerPol:
    """``x1' = x2``, ``x2' = mu (1 - x1^2) x2 - omega0^2 x1``; ``x(0) = (2, 0)``.

    ``atol``: ``x1`` is of order 1 (it lives in [-2.01, 2.01]), relative accuracy matters down to 1e-2
    (its zero crossings are passed within milliseconds); ``x2`` is of order 1e-3 on the slow phases
    (``x2 = x1 / (mu (1 - x1^2))``, ``|x2| >= 6.7e-4``) and up to 1.3e3 in the jumps: relative accuracy
    down to 1e-4, so that the slow phase, which fixes the time of the next jump, is resolved."""

    mu: float = 1000.0
    omega0: float = 1.0
    names: tuple[str, ...] = ("x1", "x2")
    x0: tuple[float, ...] = (2.0, 0.0)
    atol: tuple[float, ...] = (RTOL * 1e-2, RTOL * 1e-4)

    def rhs(self, t: float, x: np.ndarray, modes=()) -> np.ndarray:
        return np.array([x[1], self.mu * (1.0 - x[0] ** 2) * x[1] - self.omega0 ** 2 * x[0]])

    def jac(self, t: float, x: np.ndarray, modes=()) -> np.ndarray:
        return np.array([[0.0, 1.0],
                         [-2.0 * self.mu * x[0] * x[1] - self.omega0 ** 2, self.mu * (1.0 - x[0] ** 2)]])

    def signals(self, t: np.ndarray, x: np.ndarray, modes=()) -> dict[str, np.ndarray]:
        return {"x1": x[0], "x2": x[1]}


@dataclass(frozen=True)
class Robertson:
    """``y1' = -k1 y1 + k3 y2 y3``, ``y2' = k1 y1 - k3 y2 y3 - k2 y2^2``, ``y3' = k2 y2^2``; ``y(0) = (1, 0, 0)``.

    ``atol``: ``y1`` and ``y3`` are mole fractions of order 1 (``y1`` falls to 0.018 at 1e5 s, ``y3``
    rises from 0, 1.1e-5 at 1 ms): relative accuracy down to 1e-4; ``y2`` rises as ``k1 t`` to its peak
    3.65e-5 at 4.6 ms, then falls to 7.3e-8 at 1e5 s: relative accuracy down to 1e-12 (from t = 25 ps
    on, and five decades below its last value)."""

    k1: float = 0.04
    k2: float = 3e7
    k3: float = 1e4
    names: tuple[str, ...] = ("y1", "y2", "y3")
    x0: tuple[float, ...] = (1.0, 0.0, 0.0)
    atol: tuple[float, ...] = (RTOL * 1e-4, RTOL * 1e-12, RTOL * 1e-4)

    def rhs(self, t: float, y: np.ndarray, modes=()) -> np.ndarray:
        r1, r2, r3 = self.k1 * y[0], self.k2 * y[1] ** 2, self.k3 * y[1] * y[2]
        return np.array([-r1 + r3, r1 - r2 - r3, r2])

    def jac(self, t: float, y: np.ndarray, modes=()) -> np.ndarray:
        k1, k2, k3 = self.k1, self.k2, self.k3
        return np.array([[-k1, k3 * y[2], k3 * y[1]],
                         [k1, -k3 * y[2] - 2.0 * k2 * y[1], -k3 * y[1]],
                         [0.0, 2.0 * k2 * y[1], 0.0]])

    def signals(self, t: np.ndarray, y: np.ndarray, modes=()) -> dict[str, np.ndarray]:
        return {"y1": y[0], "y2": y[1], "y3": y[2]}


@dataclass(frozen=True)
class DiodeBridge:
    """Full-wave rectifier, written from its node equations (node voltages to ground, the source's
    return is ground): the AC input node ``in`` (capacitance ``C_in`` to ground, fed through ``R_s``
    by ``V sin(2 pi f t)``), the positive rail ``pos`` and the negative rail ``neg`` (capacitance
    ``C_p`` and the bleeder ``R_g`` to ground), the smoothing capacitor ``C`` and the load ``R_L``
    between the rails. States ``(v_in, v_load, v_neg)``, ``v_pos = v_neg + v_load``. Diodes (anode ->
    cathode): D1 in -> pos, D2 ground -> pos, D3 neg -> in, D4 neg -> ground; each conducts
    ``G_off V_knee + (v - V_knee)/R_on`` when its mode is on, else ``G_off v``; its mode switches when
    ``v - V_knee`` crosses zero, with a hysteresis of ``v_hyst`` (1 nV) on either side:

        C_in v_in'   = i_s - i1 + i3,          i_s = (V sin(2 pi f t) - v_in) / R_s
        C v_load'    = i1 + i2 - v_load / R_L  (the current into pos that does not go into the load)
        C_p v_neg'   = i1 + i2 - i3 - i4 - v_neg / R_g   (the net current into the rails' node pair)

    Why the bleeder ``R_g``: D1 and D4 (D2 and D3) are in series. Without ``R_g`` the rails float on
    the diodes' leakage: when the first of a pair blocks, the other is left carrying only leakage, a
    current that passes its knee value ``G_off V_knee`` slowly and tangentially (continuity of the
    current gives the indicator a zero rate in the new mode), so its switching time is
    ill-conditioned (it moves by 40 us when ``v_hyst`` goes from 1 nV to 0.24 nV, ``v_neg`` by
    8e-4 V). With ``R_g`` the second diode carries the bleeder's milliamperes and blocks transversally.

    Why the hysteresis: it is the C FMU's (where an importer's root finding, which is not directional,
    needs it: at a restart the switched diode's indicator is zero to rounding and may be found again),
    so that both are the same model. This reference would not need it (its events are directional: an
    on diode only looks for a downward crossing), and the solution moves by less than 1e-7 V when it is
    1e-12 V or none (measured). 1 nV is 1e-10 of the source amplitude.

    ``atol``: every state is a voltage of order 1-10 V; relative accuracy down to 0.1 V (``v_neg``
    sits at +-0.7 V while a lower diode conducts, ``v_load`` starts at 0). ``max_step``: SciPy's dense
    output (what a time grid is read from) is of lower order than the steps (Radau's collocation
    polynomial is cubic); on the sine the unlimited steps reach 0.5 ms and the interpolated ``v_in``
    is 3e-5 V off between them, with steps of at most 0.1 ms it is within 1e-8 V."""

    V: float = 10.0
    f: float = 50.0
    R_s: float = 0.1
    C_in: float = 1e-8
    V_knee: float = 0.7
    R_on: float = 0.01
    G_off: float = 1e-6
    C: float = 1e-3
    R_L: float = 100.0
    C_p: float = 1e-8
    R_g: float = 1000.0
    v_hyst: float = 1e-9
    max_step: float = 1e-4
    names: tuple[str, ...] = ("v_in", "v_load", "v_neg", "i_source")
    x0: tuple[float, ...] = (0.0, 0.0, 0.0)
    atol: tuple[float, ...] = (RTOL * 0.1,) * 3
    n_modes: int = 4

    def diode_voltages(self, x) -> tuple:
        """The four diodes' voltages (anode - cathode), for states ``x`` (floats or arrays over time)."""
        v_in, v_load, v_neg = x[0], x[1], x[2]
        v_pos = v_neg + v_load
        return v_in - v_pos, -v_pos, v_neg - v_in, v_neg

    def initial_modes(self, x: np.ndarray) -> tuple[bool, ...]:
        return tuple(bool(v > self.V_knee + self.v_hyst) for v in self.diode_voltages(x))

    def _current(self, v: float, on: bool) -> float:
        return self.G_off * self.V_knee + (v - self.V_knee) / self.R_on if on else self.G_off * v

    def source(self, t):
        return self.V * np.sin(2.0 * math.pi * self.f * t)

    def rhs(self, t: float, x: np.ndarray, modes) -> np.ndarray:
        v1, v2, v3, v4 = self.diode_voltages(x)
        i1, i2, i3, i4 = (self._current(v1, modes[0]), self._current(v2, modes[1]), self._current(v3, modes[2]),
                          self._current(v4, modes[3]))
        i_s = (self.V * math.sin(2.0 * math.pi * self.f * t) - x[0]) / self.R_s
        return np.array([(i_s - i1 + i3) / self.C_in, (i1 + i2 - x[1] / self.R_L) / self.C,
                         (i1 + i2 - i3 - i4 - x[2] / self.R_g) / self.C_p])

    def jac(self, t: float, x: np.ndarray, modes) -> np.ndarray:
        g = np.array([1.0 / self.R_on if m else self.G_off for m in modes])
        # d(diode voltages)/d(v_in, v_load, v_neg), then d(diode currents)/d(states)
        di = np.array([[1.0, -1.0, -1.0], [0.0, -1.0, -1.0], [-1.0, 0.0, 1.0], [0.0, 0.0, 1.0]]) * g[:, None]
        return np.array([(np.array([-1.0 / self.R_s, 0.0, 0.0]) - di[0] + di[2]) / self.C_in,
                         (di[0] + di[1] - np.array([0.0, 1.0 / self.R_L, 0.0])) / self.C,
                         (di[0] + di[1] - di[2] - di[3] - np.array([0.0, 0.0, 1.0 / self.R_g])) / self.C_p])

    def indicator(self, x, modes, k: int) -> float:
        """``v - V_knee`` of diode ``k``, moved by the hysteresis ``v_hyst`` to the side of its mode (``+``
        while on, ``-`` while off): a mode switches where its indicator crosses zero, ``v_hyst`` past the
        knee, and a switched diode's indicator starts ``2 v_hyst`` inside its new side."""
        return self.diode_voltages(x)[k] - self.V_knee + (self.v_hyst if modes[k] else -self.v_hyst)

    def signals(self, t: np.ndarray, x: np.ndarray, modes=()) -> dict[str, np.ndarray]:
        return {"v_in": x[0], "v_load": x[1], "v_neg": x[2], "i_source": (self.source(t) - x[0]) / self.R_s}


@dataclass
class Reference:
    """A reference run: dense output piece by piece (one piece per constant set of modes).

    Calling it with times returns ``name -> values`` (the piece that holds each time; at an event
    time the piece after it, the value after the event)."""

    model: object
    method: str
    pieces: list = field(default_factory=list)       # (t0, t1, OdeSolution, modes)
    events: list = field(default_factory=list)       # (time, index of the diode that switched)
    n_steps: int = 0

    def __call__(self, t) -> dict[str, np.ndarray]:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        starts = np.array([p[0] for p in self.pieces])
        which = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(self.pieces) - 1)
        out = {name: np.empty(t.shape) for name in self.model.names}
        for k in np.unique(which):
            sel = which == k
            t0, t1, sol, modes = self.pieces[k]
            ts = np.clip(t[sel], t0, t1)
            for name, values in self.model.signals(ts, sol(ts), modes).items():
                out[name][sel] = values
        return out

    @property
    def stop_time(self) -> float:
        return self.pieces[-1][1]


def _mode_events(model, modes) -> list[Callable]:
    """Terminal event functions of the diode indicators; an off diode switches on an upward crossing of
    ``v - V_knee``, an on diode on a downward one (so the crossing just handled at a restart, whose
    indicator is zero to rounding there, is never found again)."""
    def indicator(k: int, on: bool) -> Callable:
        def g(t, x, modes):                 # solve_ivp passes its ``args`` (the modes) to events too
            return model.indicator(x, modes, k)
        g.terminal = True
        g.direction = -1.0 if on else 1.0
        return g

    return [indicator(k, on) for k, on in enumerate(modes)]


class BudgetExceeded(RuntimeError):
    """A reference run needed more right-hand-side evaluations than its budget (a wrong equation)."""


def solve(model, stop_time: float, method: str = "Radau", rtol: float = RTOL, atol: Sequence[float] | None = None,
          max_events: int = 1000, max_evaluations: int = 500_000) -> Reference:
    """Solve ``model`` from 0 to ``stop_time`` by ``solve_ivp(method)`` at ``rtol`` with ``atol`` (default: the
    model's) and the analytic Jacobian, steps of at most the model's ``max_step`` (if it has one); a model
    with ``n_modes`` is restarted at each located switch with that mode flipped (at most ``max_events``
    switches, else RuntimeError). At most ``max_evaluations`` of the right-hand side (else
    :class:`BudgetExceeded`; the runs here take 1e3 to 7e4), so that a model broken into something far
    stiffer fails in seconds instead of running for an hour."""
    atol = np.array(model.atol if atol is None else atol, dtype=float)
    evaluations = 0

    def rhs(t, x, modes):
        nonlocal evaluations
        evaluations += 1
        if evaluations > max_evaluations:
            raise BudgetExceeded(f"{type(model).__name__} ({method}): more than {max_evaluations} evaluations "
                                 f"before t = {t:g} s")
        return model.rhs(t, x, modes)

    ref = Reference(model, method)
    x = np.array(model.x0, dtype=float)
    n_modes = getattr(model, "n_modes", 0)
    modes = model.initial_modes(x) if n_modes else ()
    t = 0.0
    while True:
        events = _mode_events(model, modes) if n_modes else None
        sol = solve_ivp(rhs, (t, stop_time), x, method=method, rtol=rtol, atol=atol,
                        jac=model.jac, args=(modes,), events=events, dense_output=True,
                        max_step=getattr(model, "max_step", np.inf))
        if sol.status < 0:
            raise RuntimeError(f"{type(model).__name__} ({method}): {sol.message}")
        ref.pieces.append((t, float(sol.t[-1]), sol.sol, modes))
        ref.n_steps += len(sol.t) - 1
        if sol.status == 0:
            return ref
        k = next(i for i, te in enumerate(sol.t_events) if len(te))
        t, x = float(sol.t_events[k][0]), np.array(sol.y_events[k][0])
        modes = tuple(not m if i == k else m for i, m in enumerate(modes))
        ref.events.append((t, k))
        if len(ref.events) > max_events:
            raise RuntimeError(f"{type(model).__name__} ({method}): more than {max_events} mode switches")


def outliers(t: Sequence[float], y: Sequence[float], reference: Callable[[np.ndarray], np.ndarray],
             dt: float, dy: float, samples: int = 9) -> np.ndarray:
    """Indices of ``y(t)`` outside the tube around a reference: ``fmpy.util.validate_signal``'s band
    (the minimum and maximum of the reference over a horizontal window, widened vertically), taken on
    the dense reference instead of a resampled grid: at ``t_i`` the band is
    ``[min r - dy, max r + dy]`` over ``r(s)``, ``s`` in ``[t_i - dt, t_i + dt]`` (``samples`` points,
    ends included). ``dt`` absorbs a small shift in time of a fast transition, ``dy`` the error in
    value. NaN values are outliers; ``t`` and ``y`` must have the same non-zero length."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.ndim != 1 or t.shape != y.shape or t.size == 0:
        raise ValueError(f"t and y must be 1-D of the same non-zero length, got {t.shape} and {y.shape}")
    if not (dt >= 0.0 and dy >= 0.0):
        raise ValueError(f"dt and dy must be >= 0, got {dt}, {dy}")
    offsets = np.linspace(-dt, dt, samples) if dt > 0 else np.zeros(1)
    window = reference((t[:, None] + offsets[None, :]).ravel()).reshape(t.size, offsets.size)
    lo, hi = window.min(axis=1) - dy, window.max(axis=1) + dy
    return np.flatnonzero(~((y >= lo) & (y <= hi)))


#: The three models with the spans [s] the tests compare on: Van der Pol through two jumps (t = 807 and
#: 1614 s) to the published point t = 2000 s, Robertson over ten decades, the bridge over five periods.
MODELS = {"VanDerPol": (VanDerPol(), 2000.0), "Robertson": (Robertson(), 1e5), "DiodeBridge": (DiodeBridge(), 0.1)}


#: The tube an FMU integrated at relative tolerance 1e-10 is held to against the reference, per model:
#: ``(dt [s], dy as a fraction of the reference signal's range over the compared points)``.
#:
#: * Van der Pol: a jump's time carries the error accumulated over the slow phase before it (800 s at
#:   rtol 1e-10: SciPy's BDF is 4e-5 s off Radau at the second jump, fmpy's CVode 1e-4 s); dt = 1e-3 s
#:   covers that ten times over and is still 1e-6 of the phase, while dy = 1e-6 of the range is
#:   1e4 rtol, 70 times fmpy's measured 1.4e-8 outside the jumps (so a jump that comes 1e-3 s late
#:   passes, a wrong mu -- 1e-3 off moves the first jump by 0.8 s -- does not);
#: * Robertson: no fast transition on the compared grids (dt = 0); dy = 1e-7 of the range is 1e3 rtol,
#:   50 times the largest measured deviation of the C FMUs (2.1e-9 of y1's range);
#: * diode bridge: the switching times of two integrators differ by their event location (within
#:   1e-9 s) plus the hysteresis' effect (1 nV over a crossing rate of at least 0.03 V/s: 3e-8 s):
#:   dt = 1e-7 s; dy = 2e-7 of the range: i_source = (v_s - v_in)/R_s magnifies the error of v_in
#:   (measured 9e-9 V) ten times and has a fifth of its range (measured 2.2e-8 of its range).
#:
#: To ``dy`` the comparisons add ``NOMINAL_FACTOR * rtol * nominal`` of the signal as the FMU declares it
#: (1 if it does not): the absolute tolerance an importer like fmpy asks CVode to hold (``atol = rtol *
#: nominal``), with room for its accumulation. It matters only for Robertson's y2 in an FMU without
#: y2's nominal value 1e-5 (1e-9 absolute against a peak of 3.6e-5; measured 2.4e-11); every FMU of
#: these tests now declares it (the project's compiler carries Modelica's ``nominal``).
TUBE: dict[str, tuple[float, float]] = {"VanDerPol": (1e-3, 1e-6), "Robertson": (0.0, 1e-7),
                                        "DiodeBridge": (1e-7, 2e-7)}


#: See :data:`TUBE`.
NOMINAL_FACTOR = 10.0


def tube(name: str, rtol: float) -> tuple[float, float]:
    """:data:`TUBE` of model ``name`` for an integrator at ``rtol``: both widths scaled by ``rtol / 1e-10``
    (the global error of a BDF code is about proportional to its tolerance; fmpy's CVode at rtol 1e-8
    needs 1/30 to 1/100 of the scaled tube on these models)."""
    dt, dy = TUBE[name]
    return dt * rtol / 1e-10, dy * rtol / 1e-10


def tube_outliers(t, y, reference: Reference, signal: str, dt: float, dy_fraction: float,
                  atol: float = 0.0) -> np.ndarray:
    """:func:`outliers` of ``y(t)`` against ``reference``'s ``signal`` with ``dy = dy_fraction`` times the
    range of the reference over the points ``t``, plus ``atol``."""
    t = np.asarray(t, dtype=float)
    scale = float(np.ptp(reference(t)[signal])) if t.size else 0.0
    return outliers(t, y, lambda s: reference(s)[signal], dt, dy_fraction * scale + atol)


def shared_reference(tmp_path_factory: pytest.TempPathFactory, name: str) -> Reference:
    """The Radau reference of model ``name`` of :data:`MODELS` over its span (``solve(*MODELS[name])``),
    solved once per test run: the first module (of any xdist worker) that asks solves it and pickles it
    (:func:`shared_builds.shared_pickle`), the others read the pickle -- the same pieces, the same values.

    Parameters
    ----------
    tmp_path_factory
        pytest's session temporary-folder factory (the run's shared folder holds the pickle).
    name
        A key of :data:`MODELS`.

    Returns
    -------
    Reference
        A fresh copy of the run's reference of ``name``.
    """
    from shared_builds import shared_pickle

    return shared_pickle(tmp_path_factory, f"stiff_reference_{name}", lambda: solve(*MODELS[name]))


@pytest.fixture(scope="session")
def stiff_references(tmp_path_factory):
    """``get(name)``: the Radau reference of model ``name`` of :data:`MODELS` over its span, solved once per
    test run on first use (a few seconds each; :func:`shared_reference`)."""
    cache: dict[str, Reference] = {}

    def get(name: str) -> Reference:
        if name not in cache:
            cache[name] = shared_reference(tmp_path_factory, name)
        return cache[name]

    return get
