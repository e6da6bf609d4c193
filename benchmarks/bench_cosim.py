"""Cost of one co-simulation step, Python master against the physical limit, side by side in one run.

Usage::

    python benchmarks/bench_cosim.py [--reps N] [--stop-time T] [--no-profile] [--no-memory]

One scenario for every line: the Dixon regulator with the default ``DixonGains()``, initial
pose (-1, -1, pi/2) -> setpoint (0, 0, 0), 10 s at h = 1 ms (10 000 communication steps),
classical RK4. Each line prints microseconds per communication step (wall time of the run
divided by 10 000; best of ``--reps``) and the ratio to line (e), the pure C closed loop.
Every line that produces a trajectory is checked against a C reference computed here:

* ``S`` = (e), the *sampled* loop (controller at t_i, commands held over the step, RK4 of the
  plant, exact phase advance) -- what the Python master computes;
* ``C`` = the *continuous* closed loop (controller inside the right-hand side) with one RK4
  step of 1 ms per row -- what the Modelica closed-loop FMU ``KinematicClosedLoop`` computes.

The ``max|d|`` column is the largest deviation over the grid of x, y, theta, v, omega (and,
where the line records them, the other 7 controller signals) from that reference. S and C
themselves differ by the zero-order hold (printed). Lines (see ``benchmarks/README.md``):

(e)  C: the sampled closed loop in plain C (benchmarks/c/closed_loop.c), -O2.
(a)  Python master ``orchestrate.cosim.master.simulate(mode="sampled")`` on Kinematic_{ME3,CS3,CS2},
     and the *bare* FMU stepping of the same plant through ``orchestrate.plant.adapter.Plant`` (the
     master's RK4 with fixed inputs, no controller, no recording); overhead = total - bare.
     Below them the same ``simulate`` with CompiledDixonRegulator and ``loop="native"`` (the
     master's loop in C, orchestrate/cosim/native_loop.py), its overhead against the bare Python loop
     and against the bare C loop ``orchestrate.cosim.native_loop.run_fixed_inputs`` (fixed inputs).
(b)  ``fmpy.simulate_fmu`` on the closed-loop FMUs (fmpy has no controller hook); ME: fmpy's
     only fixed-step solver, forward Euler at 1 ms (and CVode); CS: one doStep per 1 ms.
(c)  python-control ``nlsys`` + ``interconnect`` + ``input_output_response``: continuous loop.
(d)  scipy ``solve_ivp`` RK45 on a pure-Python right-hand side (continuous loop), and a pure
     Python fixed-step RK4 of the sampled loop (DixonRegulator + a math-module unicycle).
(f)  the compiled closed loop: KinematicClosedLoop_CS3 stepped by fmi3DoStep from C, from
     Python (``Plant.do_step``) and from the native loop (``run_fixed_inputs``, one C call per
     500 output rows) at 1, 10 and 100 ms per call; RK4 in C over KinematicClosedLoop_ME3 through the
     FMI 3 C API; and the master's own loop in C over Kinematic_ME3 (with the 23 FMI calls
     per step master.py made before commit f5588b1, and with the 12 it needs).
(a*) sketches of the suggestions: the (a) loops with raw ctypes FMI calls, no generator.

Then: the FMI calls the master makes per step, per-call costs, a cProfile of (a) ME3, and the
peak memory of (a) in a subprocess. C sources are compiled with gcc into a temporary folder.
"""

from __future__ import annotations

import argparse
import cProfile
import ctypes
import gc
import io
import json
import math
import pstats
import subprocess
import sys
import tempfile
import time
from ctypes import POINTER, c_char_p, c_double, c_int, c_long, c_size_t, c_uint32, c_void_p
from dataclasses import asdict
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from fmpy import extract, read_model_description  # noqa: E402

from orchestrate.compiler.fmu_writer import PLATFORM_FMI3, fmi_headers_dir  # noqa: E402
from orchestrate.controllers.dixon.regulator import DixonRegulator  # noqa: E402
from orchestrate.controllers.dixon.compiled import CompiledDixonRegulator  # noqa: E402
from orchestrate.controllers.dixon.gains import DixonGains  # noqa: E402
from orchestrate.plant.interface import PlantInterface, RoleMap  # noqa: E402
from orchestrate.cosim.integrators.fixed import make_stages, rk4_step  # noqa: E402
from orchestrate.cosim.master import pose_start_values, simulate  # noqa: E402
from orchestrate.cosim.native_loop import run_fixed_inputs  # noqa: E402
from orchestrate.plant.adapter import Plant, open_plant  # noqa: E402

FMUS = REPO / "fmus"
C_DIR = Path(__file__).resolve().parent / "c"
DIXON_C_DIR = REPO / "orchestrate" / "controllers" / "dixon" / "c"   # the project's kernel: dixon_kernel.c/.h
POSE0 = (-1.0, -1.0, math.pi / 2)
SETPOINT = (0.0, 0.0, 0.0)
H = 1e-3
SIGNALS = ("x", "y", "theta", "v", "omega", "w", "z1", "z2", "zd1", "zd2", "delta_d", "V")
FAIR_TOL = 1e-9  # (e) must reproduce the Python master's trajectory to this (brief); rounding gives ~1e-15
BARE_U = np.array([0.5, 0.2])  # fixed (v, omega) of the bare stepping loops [m/s, rad/s]


# ------------------------------------------------------------------------------------------
# helpers
# ------------------------------------------------------------------------------------------
def best_time(fn, reps: int) -> tuple[float, object]:
    """``(best wall time in s, value of the last call)`` over ``reps`` calls of ``fn()``."""
    best, value = math.inf, None
    for _ in range(reps):
        t0 = time.perf_counter()
        value = fn()
        best = min(best, time.perf_counter() - t0)
    return best, value


def interleaved_best(fns: dict, reps: int) -> dict:
    """``{name: (best wall time in s, last value)}``, the functions run in turn ``reps`` times, so
    that a burst of load from other processes hits all of them alike."""
    best = {k: (math.inf, None) for k in fns}
    for _ in range(reps):
        for k, fn in fns.items():
            t0 = time.perf_counter()
            value = fn()
            best[k] = (min(best[k][0], time.perf_counter() - t0), value)
    return best


def max_dev(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(np.asarray(a, float) - np.asarray(b, float))))


def gains_vector(g: DixonGains) -> np.ndarray:
    return np.array([g.k, g.alpha0, g.alpha1, g.delta_min, g.phase0])


def closed_loop_start_values(g: DixonGains) -> dict[str, float]:
    """Start values of KinematicClosedLoop for the scenario (as orchestrate.studies.toolchain derives them)."""
    return dict(zip(("x0", "y0", "theta0"), POSE0)) | dict(zip(("x_d", "y_d", "theta_d"), SETPOINT)) \
        | {k: float(v) for k, v in asdict(g).items()}


class Line:
    """One row of the result table."""

    def __init__(self, key: str, what: str, us: float, ref: str = "", dev: float | None = None,
                 calls: str = "", note: str = ""):
        self.key, self.what, self.us, self.ref, self.dev, self.calls, self.note = key, what, us, ref, dev, calls, note


# ------------------------------------------------------------------------------------------
# the C library
# ------------------------------------------------------------------------------------------
def build_c(work: Path) -> ctypes.CDLL:
    lib = work / "libbench_cosim.so"
    kernel = DIXON_C_DIR / "dixon_kernel.c"   # the project's regulator kernel (c/dixon.h adapts it to the loops)
    cmd = ["gcc", "-O2", "-ffp-contract=off", "-Wall", "-shared", "-fPIC", f"-I{fmi_headers_dir()}", f"-I{C_DIR}",
           f"-I{DIXON_C_DIR}", "-o", str(lib), str(C_DIR / "closed_loop.c"), str(C_DIR / "fmi3_loops.c"), str(kernel),
           "-ldl", "-lm"]
    subprocess.run(cmd, check=True)
    c = ctypes.CDLL(str(lib))
    pd, pu = POINTER(c_double), POINTER(c_uint32)
    for name in ("cl_sampled", "cl_continuous"):
        getattr(c, name).argtypes = [pd, pd, pd, c_double, c_long, c_int, pd]
        getattr(c, name).restype = c_double
    c.fmu_load.argtypes, c.fmu_load.restype = [c_char_p], c_void_p
    c.fmu_unload.argtypes, c.fmu_unload.restype = [c_void_p], None
    c.me_plant_sampled.argtypes = [c_void_p, c_char_p, c_char_p, pu, pd, c_size_t, pu, pu, pd, pd, c_double,
                                   c_long, c_int, c_int, pd]
    c.me_closed_loop.argtypes = [c_void_p, c_char_p, c_char_p, pu, pd, c_size_t, c_size_t, pu, c_size_t,
                                 c_double, c_long, c_int, pd]
    c.cs_closed_loop.argtypes = [c_void_p, c_char_p, c_char_p, pu, pd, c_size_t, pu, c_size_t, c_double,
                                 c_long, c_int, pd]
    for name in ("me_plant_sampled", "me_closed_loop", "cs_closed_loop"):
        getattr(c, name).restype = c_double
    return c


def ptr(a: np.ndarray, ctype=c_double):
    return a.ctypes.data_as(POINTER(ctype))


class FmuFiles:
    """An extracted FMU: its binary, token, resources and value references by name."""

    def __init__(self, fmu: Path, work: Path):
        self.md = read_model_description(str(fmu), validate=False)
        self.dir = Path(extract(str(fmu), str(work / fmu.stem)))
        iface = self.md.modelExchange or self.md.coSimulation
        self.library = self.dir / "binaries" / PLATFORM_FMI3 / f"{iface.modelIdentifier}.so"
        self.token = self.md.guid.encode()
        self.resources = (str(self.dir / "resources") + "/").encode()
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.nx = len(self.md.derivatives)

    def vrs(self, names) -> np.ndarray:
        return np.array([self.vr[n] for n in names], dtype=np.uint32)


def c_check(value: float, what: str) -> float:
    if value < 0:
        raise RuntimeError(f"{what}: the C loop failed (code {value:g})")
    return value


# ------------------------------------------------------------------------------------------
# (a) the Python master and the bare FMU stepping
# ------------------------------------------------------------------------------------------
def run_master(plant: Plant, gains: DixonGains | None, stop: float):
    """``simulate`` re-instantiates and initializes the (already opened and extracted) plant FMU;
    ``gains=None`` runs it with :class:`HeldCommands` instead of the Dixon regulator."""
    ctrl = HeldCommands() if gains is None else DixonRegulator(gains, SETPOINT)
    return simulate(plant, ctrl, stop_time=stop, step=H, mode="sampled", solver="rk4",
                    initial_pose=POSE0)


def run_master_native(plant: Plant, gains: DixonGains, stop: float):
    """``simulate`` with :class:`CompiledDixonRegulator` on the native loop (the master's loop in C)."""
    return simulate(plant, CompiledDixonRegulator(gains, SETPOINT, sample_time=H), stop_time=stop, step=H,
                    mode="sampled", solver="rk4", initial_pose=POSE0, loop="native")


class HeldCommands:
    """A controller block that costs (almost) nothing: fixed ``(v, omega)``, the 9 signal columns of
    DixonRegulator, no state. Run through ``simulate`` it measures the master's own bookkeeping."""

    measured_roles = ("x", "y", "theta")
    command_names = ("v", "omega")
    signal_names = DixonRegulator.signal_names
    n_states = 0

    def __init__(self):
        self._row = np.concatenate([BARE_U, np.zeros(7)])

    def initial_state(self):
        return np.zeros(0)

    def signals(self, t, measured, xc, out=None):
        if out is None:
            return self._row.copy()
        out[:] = self._row
        return out

    def derivative(self, t, measured, xc):
        return xc

    def advance(self, t, h, measured, xc):
        return xc


def bare_me(plant: Plant, n: int) -> np.ndarray:
    """The master's RK4 through the same Plant calls, with fixed inputs, no controller, no recording.

    Mirrors ``loops.run_sampled_me``: outputs_at, then (with ``Plant.state_derivatives``, the
    inputs written once per step) set_inputs + 4 state_derivatives, else 4 derivatives; then
    completed_step when the FMU needs it. :func:`count_calls` checks that it makes as many FMI
    calls per step as the master.
    """
    plant.initialize({"x": POSE0[0], "y": POSE0[1], "theta": POSE0[2]})
    x = plant.states()
    y = np.empty(len(plant.output_roles))
    u = BARE_U
    stages = make_stages(plant.nx)
    held = getattr(plant, "state_derivatives", None)
    f = held if held is not None else (lambda t, x, out: plant.derivatives(t, x, u, out))
    completed = getattr(plant, "needs_completed_step", True)
    h = H
    for i in range(n):
        t = i * h
        plant.outputs_at(t, x, u, out=y)
        if held is not None:
            plant.set_inputs(u)
        x = rk4_step(f, t, x, h, stages)    # the master's one RK4 step function
        if completed:
            plant.completed_step(t + h, x)
    plant.close()
    return x


def bare_cs(plant: Plant, n: int) -> np.ndarray:
    """outputs + do_step per step with fixed inputs (the master's CS loop without controller and record)."""
    plant.initialize({"x": POSE0[0], "y": POSE0[1], "theta": POSE0[2]})
    y = np.empty(len(plant.output_roles))
    for i in range(n):
        plant.outputs(out=y)
        plant.do_step(i * H, H, BARE_U)
    plant.close()
    return y


def bare_c(plant: Plant, n: int, data: np.ndarray) -> np.ndarray:
    """The native loop with fixed inputs ``BARE_U`` and no controller (``run_fixed_inputs``): the C
    counterpart of :func:`bare_cs`/:func:`bare_me`; it also records time + outputs into ``data``
    (``(n + 1, 1 + outputs)``, allocated once by the caller) and checks every row for NaN/Inf."""
    plant.initialize(pose_start_values(plant, POSE0))
    try:
        run_fixed_inputs(plant, data, H, n, BARE_U)
    finally:
        plant.close()
    return data


def lean_python_cs(fmu: FmuFiles, gains: DixonGains, n: int, with_controller: bool) -> np.ndarray:
    """A sketch: the CS master loop with raw ctypes calls (SetFloat64, DoStep with out-parameters
    allocated once, GetFloat64), the controller called directly, no generator."""
    from ctypes import byref

    from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3Float64

    m = FMU3Slave(guid=fmu.md.guid, unzipDirectory=str(fmu.dir), modelIdentifier=fmu.md.coSimulation.modelIdentifier,
                  instanceName="lean")
    m.instantiate()
    m.setFloat64(list(map(int, fmu.vrs(("x", "y", "theta")))), list(POSE0))
    m.enterInitializationMode()
    m.exitInitializationMode()
    d, inst = m.dll, m.component
    set_f, get_f, do_step = d.fmi3SetFloat64, d.fmi3GetFloat64, d.fmi3DoStep
    ev, term, early, last = fmi3Boolean(), fmi3Boolean(), fmi3Boolean(), fmi3Float64()
    out_params = (byref(ev), byref(term), byref(early), byref(last))
    u, y = np.zeros(2), np.zeros(3)
    pu, py = ptr(u), ptr(y)
    in_vr = (c_uint32 * 2)(*map(int, fmu.vrs(("v", "omega"))))
    out_vr = (c_uint32 * 3)(*map(int, fmu.vrs(("x", "y", "theta"))))
    reg = DixonRegulator(gains, SETPOINT)
    xc = reg.initial_state()
    data = np.empty((n + 1, 13)) if with_controller else None
    h = H
    for i in range(n + 1):
        t = i * h
        get_f(inst, out_vr, 3, py, 3)
        if with_controller:
            row = data[i]
            row[0] = t
            row[1:4] = y
            sig = reg.signals(t, y, xc, out=row[4:])
            u[0], u[1] = sig[0], sig[1]
        else:
            u[:] = BARE_U
        if i == n:
            break
        set_f(inst, in_vr, 2, pu, 2)
        if do_step(inst, t, h, True, *out_params) > 1:
            raise RuntimeError("fmi3DoStep failed")
        if with_controller:
            xc = reg.advance(t, h, y, xc)
    m.terminate()
    m.freeInstance()
    return data


def lean_python_me(fmu: FmuFiles, gains: DixonGains, n: int, with_controller: bool) -> np.ndarray:
    """A sketch of the suggestions: raw ctypes FMI 3 calls, 12 per step, no fmpy wrapper, no generator.

    With the controller it records the master's 13 columns (for the fairness check); without
    it it is the bare stepping with fixed inputs.
    """
    from fmpy.fmi3 import FMU3Model

    m = FMU3Model(guid=fmu.md.guid, unzipDirectory=str(fmu.dir), modelIdentifier=fmu.md.modelExchange.modelIdentifier,
                  instanceName="lean")
    m.instantiate()
    sv_vr = fmu.vrs(("x", "y", "theta"))
    m.setFloat64(list(map(int, sv_vr)), list(POSE0))
    m.enterInitializationMode()
    m.exitInitializationMode()
    m.updateDiscreteStates()
    m.enterContinuousTimeMode()
    d, inst = m.dll, m.component
    set_time, set_x, get_dx = d.fmi3SetTime, d.fmi3SetContinuousStates, d.fmi3GetContinuousStateDerivatives
    set_f, get_f = d.fmi3SetFloat64, d.fmi3GetFloat64
    nx = fmu.nx
    x, u, y = np.zeros(nx), np.zeros(2), np.zeros(3)
    stages = make_stages(nx)
    px, pu, py = ptr(x), ptr(u), ptr(y)
    pointers = {id(a): ptr(a) for a in stages}
    now = [0.0]                 # the FMU's time; its states are x's between steps

    def f(t: float, xs: np.ndarray, out: np.ndarray) -> None:
        """The derivatives by raw calls for :func:`rk4_step` (the master's one RK4 step function): the
        time and the states written only when they differ from the FMU's, so 12 FMI calls a step."""
        if t != now[0]:
            set_time(inst, t)
            now[0] = t
        if xs is not x:
            set_x(inst, pointers[id(xs)], nx)
        get_dx(inst, pointers[id(out)], nx)
    in_vr = (c_uint32 * 2)(*map(int, fmu.vrs(("v", "omega"))))
    out_vr = (c_uint32 * 3)(*map(int, fmu.vrs(("x", "y", "theta"))))
    d.fmi3GetContinuousStates(inst, px, nx)
    set_x(inst, px, nx)
    reg = DixonRegulator(gains, SETPOINT)
    xc = reg.initial_state()
    data = np.empty((n + 1, 13)) if with_controller else None
    h = H
    for i in range(n + 1):
        t = i * h
        get_f(inst, out_vr, 3, py, 3)
        if with_controller:
            row = data[i]
            row[0] = t
            row[1:4] = y
            sig = reg.signals(t, y, xc, out=row[4:])
            u[0], u[1] = sig[0], sig[1]
        else:
            u[:] = BARE_U
        if i == n:
            break
        set_f(inst, in_vr, 2, pu, 2)
        x[:] = rk4_step(f, t, x, h, stages)
        set_x(inst, px, nx)
        if with_controller:
            xc = reg.advance(t, h, y, xc)
    m.terminate()
    m.freeInstance()
    return data


# ------------------------------------------------------------------------------------------
# (c), (d): the closed loop without FMUs
# ------------------------------------------------------------------------------------------
def python_control_run(gains: DixonGains, stop: float, max_step: float | None):
    import control as ct

    reg = DixonRegulator(gains, SETPOINT)
    sig = np.empty(9)

    def plant_upd(t, x, u, params):
        return np.array([u[0] * math.cos(x[2]), u[0] * math.sin(x[2]), u[1]])

    def ctrl_upd(t, xc, u, params):
        return reg.derivative(t, u, xc)

    def ctrl_out(t, xc, u, params):
        return reg.signals(t, u, xc, sig)[:2].copy()

    plant = ct.nlsys(plant_upd, None, inputs=["v", "omega"], outputs=["x", "y", "theta"],
                     states=["x", "y", "theta"], name="plant")
    ctrl = ct.nlsys(ctrl_upd, ctrl_out, inputs=["x", "y", "theta"], outputs=["v", "omega"], states=["phi"],
                    name="ctrl")
    loop = ct.interconnect([plant, ctrl], inputs=[], outputs=["x", "y", "theta", "v", "omega"])
    grid = np.arange(int(round(stop / H)) + 1) * H
    kw = dict(rtol=1e-8, atol=1e-10) | ({"max_step": max_step} if max_step else {})
    r = ct.input_output_response(loop, grid, 0.0, [*POSE0, gains.phase0], solve_ivp_method="RK45",
                                 solve_ivp_kwargs=kw)
    return r.outputs.T  # (n+1, 5): x, y, theta, v, omega


def solve_ivp_run(gains: DixonGains, stop: float, max_step: float | None):
    from scipy.integrate import solve_ivp

    reg = DixonRegulator(gains, SETPOINT)
    sig = np.empty(9)
    nfev = [0]

    def rhs(t, s):
        nfev[0] += 1
        u = reg.signals(t, s[:3], s[3:], sig)
        th = s[2]
        return [u[0] * math.cos(th), u[0] * math.sin(th), u[1], reg.derivative(t, s[:3], s[3:])[0]]

    grid = np.arange(int(round(stop / H)) + 1) * H
    kw = {"max_step": max_step} if max_step else {}
    sol = solve_ivp(rhs, (0.0, grid[-1]), [*POSE0, gains.phase0], method="RK45", t_eval=grid, rtol=1e-8,
                    atol=1e-10, **kw)
    out = np.empty((grid.size, 5))
    for i in range(grid.size):  # commands on the grid, for the deviation check (not timed separately)
        s = sol.y[:, i]
        out[i, :3] = s[:3]
        out[i, 3:] = reg.signals(grid[i], s[:3], s[3:], sig)[:2]
    return out, nfev[0]


def python_rk4_sampled(gains: DixonGains, n: int) -> np.ndarray:
    """The master's algorithm in pure Python floats, no FMU: DixonRegulator.signals/advance + RK4 of the unicycle."""
    reg = DixonRegulator(gains, SETPOINT)
    xc = reg.initial_state()
    data = np.empty((n + 1, 13))
    x, y, th = POSE0
    h = H
    cos, sin = math.cos, math.sin
    meas = np.empty(3)
    for i in range(n + 1):
        t = i * h
        row = data[i]
        row[0], row[1], row[2], row[3] = t, x, y, th
        meas[0], meas[1], meas[2] = x, y, th
        reg.signals(t, meas, xc, out=row[4:])
        v, om = row[4], row[5]
        if i == n:
            break
        k1x, k1y = v * cos(th), v * sin(th)
        t2 = om * (0.5 * h) + th
        k2x, k2y = v * cos(t2), v * sin(t2)
        k3x, k3y = k2x, k2y  # theta' = omega is held: the 2nd and 3rd stages see the same heading
        t4 = om * h + th
        k4x, k4y = v * cos(t4), v * sin(t4)
        x = x + (k1x + (k2x + k3x) * 2.0 + k4x) * (h / 6.0)
        y = y + (k1y + (k2y + k3y) * 2.0 + k4y) * (h / 6.0)
        th = th + (om + (om + om) * 2.0 + om) * (h / 6.0)
        xc = reg.advance(t, h, meas, xc)
    return data


# ------------------------------------------------------------------------------------------
# (b), (f) from Python: fmpy.simulate_fmu and Plant.do_step on the closed-loop FMUs
# ------------------------------------------------------------------------------------------
def fmpy_run(fmu: FmuFiles, fmi_type: str, solver: str, sv: dict, stop: float) -> np.ndarray:
    from fmpy import simulate_fmu

    kw = dict(step_size=H) if solver == "Euler" else {}
    res = simulate_fmu(str(fmu.dir), validate=False, start_time=0.0, stop_time=stop, solver=solver,
                       output_interval=H, record_events=False, fmi_type=fmi_type, start_values=sv,
                       output=list(SIGNALS), model_description=fmu.md, **kw)
    return np.column_stack([res[s] for s in ("time",) + SIGNALS])


def plant_closed_loop_cs(fmu_path: Path, sv: dict, H_call: float, n_calls: int):
    plant = Plant(fmu_path, PlantInterface("closed_loop", (), tuple(RoleMap(s, s) for s in SIGNALS), "bench"),
                  interface_type="CS")
    no_u = np.zeros(0)
    data = np.empty((n_calls + 1, len(SIGNALS)))

    def run():
        plant.initialize(sv)
        t0 = time.perf_counter()
        plant.outputs(out=data[0])
        for i in range(n_calls):
            plant.do_step(i * H_call, H_call, no_u)
            plant.outputs(out=data[i + 1])
        dt = time.perf_counter() - t0
        plant.close()
        return dt
    return plant, run, data


def native_closed_loop_cs(fmu_path: Path, sv: dict, H_call: float, n_calls: int):
    """:func:`plant_closed_loop_cs` with the loop in C (``run_fixed_inputs``: DoStep + GetFloat64 per
    call, 500 calls per Python call); ``data`` holds time + the 12 signals. Timed without
    initialize and close, like the Python line."""
    plant = Plant(fmu_path, PlantInterface("closed_loop", (), tuple(RoleMap(s, s) for s in SIGNALS), "bench"),
                  interface_type="CS")
    data = np.empty((n_calls + 1, 1 + len(SIGNALS)))

    def run():
        plant.initialize(sv)
        t0 = time.perf_counter()
        run_fixed_inputs(plant, data, H_call, n_calls)
        dt = time.perf_counter() - t0
        plant.close()
        return dt
    return plant, run, data


# ------------------------------------------------------------------------------------------
# FMI call counting, per-call costs, profile, memory
# ------------------------------------------------------------------------------------------
def count_calls(run, steps: int = 200) -> dict[str, float]:
    """FMI calls per step of ``run(n_steps)``, counted at fmpy's ``_FMU._call`` (every call through
    fmpy's wrappers) and at the raw ctypes functions :class:`Plant` binds for its per-step calls
    (``Plant._bind_hot_calls`` is handed counting stand-ins). Calls made from C (the native loop)
    are not seen. Two runs of n and 2n steps: the difference removes the set-up and tear-down calls."""
    from fmpy import fmi1

    counts: dict[str, int] = {}
    original, original_bind = fmi1._FMU._call, Plant._bind_hot_calls

    def counting(self, fname, *args):
        counts[fname] = counts.get(fname, 0) + 1
        return original(self, fname, *args)

    def counted_raw(fname, f):
        def call(*args):
            counts[fname] = counts.get(fname, 0) + 1
            return f(*args)
        return call

    def bind(self, fmu, v3):
        real = fmu._functions
        fmu._functions = {name: counted_raw(name, f) for name, f in real.items()}
        try:
            original_bind(self, fmu, v3)
        finally:
            fmu._functions = real

    def counted(n):
        counts.clear()
        fmi1._FMU._call, Plant._bind_hot_calls = counting, bind
        try:
            run(n)
        finally:
            fmi1._FMU._call, Plant._bind_hot_calls = original, original_bind
        return dict(counts)

    small, big = counted(steps), counted(2 * steps)
    return {k.removeprefix("fmi3"): (big.get(k, 0) - small.get(k, 0)) / steps
            for k in big if big.get(k, 0) != small.get(k, 0)}


def calls_text(calls: dict[str, float]) -> str:
    return f"{sum(calls.values()):g} FMI calls/step (" + ", ".join(f"{k} {v:g}" for k, v in sorted(calls.items())) + ")"


def per_call_costs(gains: DixonGains) -> list[tuple[str, float]]:
    """Microseconds per call of the pieces a master step is made of (best of 5 x 20 000)."""
    import timeit
    from ctypes import byref

    from fmpy.fmi3 import fmi3Boolean, fmi3Float64

    me = open_plant(FMUS / "Kinematic_ME3.fmu")
    me.initialize({"x": POSE0[0], "y": POSE0[1], "theta": POSE0[2]})
    cs = open_plant(FMUS / "Kinematic_CS3.fmu", interface_type="CS")
    cs.initialize({"x": POSE0[0], "y": POSE0[1], "theta": POSE0[2]})
    x, u, y, k = me.states(), BARE_U.copy(), np.empty(3), np.empty(3)
    reg = DixonRegulator(gains, SETPOINT)
    xc, sig = reg.initial_state(), np.empty(9)
    items = []
    fmu3, fmu3s = getattr(me, "_fmu", None), getattr(cs, "_fmu", None)  # fmpy objects (Plant internals)
    if fmu3 is not None and fmu3s is not None:
        inst, insts = fmu3.component, fmu3s.component
        raw_set_time, raw_do_step = fmu3.dll.fmi3SetTime, fmu3s.dll.fmi3DoStep
        outp = tuple(byref(o) for o in (fmi3Boolean(), fmi3Boolean(), fmi3Boolean(), fmi3Float64()))
        tt = [0.0]

        def fmpy_do_step():
            fmu3s.doStep(tt[0], 1e-6); tt[0] += 1e-6

        def raw_step():
            raw_do_step(insts, tt[0], 1e-6, True, *outp); tt[0] += 1e-6

        items += [("fmi3SetTime through fmpy's wrapper (fmu.fmi3SetTime -> _FMU._call)", lambda: fmu3.fmi3SetTime(inst, 0.1)),
                  ("fmi3SetTime through the raw ctypes function (fmu.dll.fmi3SetTime)", lambda: raw_set_time(inst, 0.1)),
                  ("fmi3DoStep(1 us) through fmpy (fmu.doStep: 4 ctypes out-objects per call)", fmpy_do_step),
                  ("fmi3DoStep(1 us) raw ctypes, out-parameters allocated once", raw_step)]
    items += [("Plant.set_inputs", lambda: me.set_inputs(u)),
              ("Plant.derivatives(t, x, u)", lambda: me.derivatives(0.1, x, u, k))]
    if hasattr(me, "state_derivatives"):
        items.append(("Plant.state_derivatives(t, x)", lambda: me.state_derivatives(0.1, x, k)))
    items += [("Plant.outputs_at (ME)", lambda: me.outputs_at(0.1, x, u, out=y)),
              ("Plant.completed_step", lambda: me.completed_step(0.1, x)),
              ("Plant.outputs (CS)", lambda: cs.outputs(out=y)),
              ("DixonRegulator.signals", lambda: reg.signals(0.1, x, xc, sig)),
              ("DixonRegulator.advance", lambda: reg.advance(0.1, H, x, xc)),
              ("np.all(np.isfinite(13-row))", lambda: np.all(np.isfinite(sig))),
              ("math.isfinite(np.add.reduce(13-row))", lambda: math.isfinite(np.add.reduce(sig))),
              ("numpy RK4 stage: np.multiply(k, c, out=xt); xt += x", lambda: (np.multiply(k, 0.5, out=y), y.__iadd__(x))),
              ("row[1:4] = y (slice assignment of 3)", lambda: sig.__setitem__(slice(1, 4), y)),
              ("fancy index y[idx] (idx an int array)", lambda: y[np.array([0, 1, 2])])]
    out = []
    for name, fn in items:
        t = min(timeit.repeat(fn, number=20000, repeat=5)) / 20000 * 1e6
        out.append((name, t))
    me.close()
    cs.close()
    return out


def profile_master(fmu: Path, kind: str, gains: DixonGains, stop: float, top: int = 14) -> str:
    plant = open_plant(fmu, interface_type=kind)
    reg = DixonRegulator(gains, SETPOINT)
    prof = cProfile.Profile()
    prof.enable()
    simulate(plant, reg, stop_time=stop, step=H, mode="sampled", solver="rk4", initial_pose=POSE0)
    prof.disable()
    st = pstats.Stats(prof)
    total = st.total_tt
    n_steps = int(round(stop / H))
    rows = []
    for (file, line, func), (cc, nc, tt, ct, callers) in st.stats.items():
        rows.append((tt, ct, nc, f"{Path(file).name}:{line}({func})" if line else func))
    rows.sort(reverse=True)
    buf = io.StringIO()
    buf.write(f"  cProfile of (a) {fmu.stem}, {n_steps} steps: {total * 1e3:.0f} ms profiled "
              f"(cProfile inflates Python calls; shares are what matter)\n")
    buf.write(f"  {'own time':>9} {'share':>6} {'calls/step':>10} {'us/call':>8} {'cum ms':>7}  function\n")
    for tt, ct, nc, name in rows[:top]:
        buf.write(f"  {tt * 1e3:7.1f}ms {tt / total:6.1%} {nc / n_steps:10.2f} {tt / nc * 1e6:8.2f} {ct * 1e3:7.1f}  "
                  f"{name[:90]}\n")
    return buf.getvalue()


_MEMORY_CHILD = r"""
import json, math, sys, tracemalloc
sys.path.insert(0, sys.argv[1])
from orchestrate.controllers.dixon.regulator import DixonRegulator
from orchestrate.controllers.dixon.compiled import CompiledDixonRegulator
from orchestrate.cosim.master import simulate
from orchestrate.plant.adapter import open_plant

def status_kib(field):
    for line in open("/proc/self/status"):
        if line.startswith(field + ":"):
            return int(line.split()[1])

fmu, stop, use_trace, loop = sys.argv[2], float(sys.argv[3]), sys.argv[4] == "1", sys.argv[5]
plant = open_plant(fmu)
reg = DixonRegulator() if loop == "python" else CompiledDixonRegulator(sample_time=1e-3)
simulate(plant, reg, stop_time=0.01, step=1e-3, initial_pose=(-1.0, -1.0, math.pi / 2), loop=loop, solver="rk4")  # warm
rss0, hwm0 = status_kib("VmRSS"), status_kib("VmHWM")
try:  # "5" resets the peak RSS (VmHWM) to the current RSS (Linux >= 4.0)
    open("/proc/self/clear_refs", "w").write("5")
    reset = True
except OSError:
    reset = False
if use_trace:
    tracemalloc.start()
res = simulate(plant, reg, stop_time=stop, step=1e-3, initial_pose=(-1.0, -1.0, math.pi / 2), loop=loop, solver="rk4")
peak = tracemalloc.get_traced_memory()[1] if use_trace else 0
print(json.dumps({"rss0": rss0, "hwm0": hwm0, "rss1": status_kib("VmRSS"), "hwm1": status_kib("VmHWM"),
                  "reset": reset, "trace_peak": peak, "rows": len(res), "result_bytes": res.data.nbytes}))
"""


def measure_memory(fmu: Path, stop: float, loop: str = "python") -> dict:
    """Peak memory of one ``simulate`` in a fresh interpreter: ``loop="python"`` with DixonRegulator,
    ``"native"`` with CompiledDixonRegulator on the native loop. Keys "0" (RSS), "1" (tracemalloc)."""
    out = {}
    for trace in ("0", "1"):
        p = subprocess.run([sys.executable, "-c", _MEMORY_CHILD, str(REPO), str(fmu), str(stop), trace, loop],
                           capture_output=True, text=True, check=True)
        out[trace] = json.loads(p.stdout.strip().splitlines()[-1])
    return out


# ------------------------------------------------------------------------------------------
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=3, help="Python runs per line, best taken (default 3)")
    ap.add_argument("--stop-time", type=float, default=10.0, help="simulated seconds (default 10)")
    ap.add_argument("--no-profile", action="store_true")
    ap.add_argument("--no-memory", action="store_true")
    args = ap.parse_args(argv)
    stop, reps = args.stop_time, max(1, args.reps)
    n = int(round(stop / H))
    gains = DixonGains()
    gv, spv, p0 = gains_vector(gains), np.array(SETPOINT), np.array(POSE0)
    missing = [p for p in ("Kinematic_ME3", "Kinematic_CS3", "Kinematic_CS2", "KinematicClosedLoop_ME3",
                           "KinematicClosedLoop_CS3", "KinematicClosedLoop_CS2") if not (FMUS / f"{p}.fmu").is_file()]
    if missing:
        print(f"bench_cosim: missing {', '.join(missing)} in {FMUS}: run `wmr-cosim build` first", file=sys.stderr)
        return 2
    wall0 = time.perf_counter()
    import os

    import control  # noqa: F401  -- imports outside every timed region (control alone takes ~2 s)
    import fmpy.simulation  # noqa: F401
    import fmpy.sundials  # noqa: F401
    import scipy.integrate  # noqa: F401

    print(f"bench_cosim: Dixon regulator, DixonGains() = {gains}, pose {tuple(round(v, 4) for v in POSE0)} -> "
          f"{SETPOINT}, {stop:g} s at h = {H * 1e3:g} ms ({n} steps), RK4; {os.cpu_count()} CPUs, "
          f"load {os.getloadavg()[0]:.2f}; Python {sys.version.split()[0]}")
    lines: list[Line] = []
    with tempfile.TemporaryDirectory(prefix="bench-cosim-") as tmp:
        work = Path(tmp)
        c = build_c(work)

        # ---- (e) and the continuous C reference --------------------------------------------
        ref_s, ref_c = np.empty((n + 1, 13)), np.empty((n + 1, 13))
        us_e = c_check(c.cl_sampled(ptr(gv), ptr(spv), ptr(p0), H, n, 50, ptr(ref_s)), "(e)")
        us_ec = c_check(c.cl_continuous(ptr(gv), ptr(spv), ptr(p0), H, n, 50, ptr(ref_c)), "(e) continuous")
        zoh = max_dev(ref_s[:, 1:6], ref_c[:, 1:6])
        lines.append(Line("e", "pure C, sampled loop (unicycle + Dixon + exact phase advance, RK4)", us_e,
                          note="the physical limit"))
        lines.append(Line("e'", "pure C, continuous loop RK4 (reference C of the closed-loop FMUs)", us_ec,
                          "S", zoh, note="S vs C: effect of the zero-order hold"))

        # ---- (a) the Python master and the bare stepping -----------------------------------
        master_data, overhead = {}, {}
        for var in ("ME3", "CS3", "CS2"):
            kind = "ME" if var == "ME3" else "CS"
            plant = open_plant(FMUS / f"Kinematic_{var}.fmu", interface_type=kind)
            bare = bare_me if kind == "ME" else bare_cs
            data_c = np.empty((n + 1, 1 + len(plant.output_roles)))
            run_master(plant, gains, 0.1)  # warm-up (imports, page cache)
            run_master_native(plant, gains, 0.1)  # warm-up (compiles the native loop once per cache)
            timed = interleaved_best({"master": lambda: run_master(plant, gains, stop),
                                      "held": lambda: run_master(plant, None, stop),
                                      "bare": lambda: bare(plant, n),
                                      "native": lambda: run_master_native(plant, gains, stop),
                                      "bare C": lambda: bare_c(plant, n, data_c)}, reps + 2)
            (t, res), (tn, _), (tb, _) = timed["master"], timed["held"], timed["bare"]
            (tv, res_v), (tc, _) = timed["native"], timed["bare C"]
            us_n = tn / n * 1e6
            master_data[var] = res.data
            us, us_b = t / n * 1e6, tb / n * 1e6
            c_m = count_calls(lambda k: run_master(plant, gains, k * H))
            c_b = count_calls(lambda k: bare(plant, k))
            same = "" if c_m == c_b else f"; MASTER MAKES {calls_text(c_m)}: bare loop out of date with master.py"
            lines.append(Line("a", f"Python master simulate(sampled) on Kinematic_{var}", us, "S",
                              max_dev(res.data, ref_s), calls=calls_text(c_m),
                              note="incl. instantiate + initialize, not open_plant"))
            what = "Plant RK4 loop, the master's Plant calls" if kind == "ME" else "Plant loop (outputs + do_step)"
            lines.append(Line("a", f"  bare stepping, fixed inputs: {what}, {var}", us_b, calls=calls_text(c_b) + same))
            overhead[var] = (us - us_b, (us - us_b) / us_b)
            lines.append(Line("a", f"  master overhead (controller + recording) = total - bare, {var}", us - us_b,
                              note=f"{overhead[var][1]:.2f} x bare (target <= 0.5)"))
            lines.append(Line("a", f"    of which the controller block (signals + advance) = total - held, {var}",
                              us - us_n, note="held = simulate with a no-op controller of fixed commands"))
            lines.append(Line("a", f"    of which the master's bookkeeping (record, checks, loop) = held - bare, {var}",
                              us_n - us_b))
            us_v, us_c = tv / n * 1e6, tc / n * 1e6
            lines.append(Line("a", f"  simulate(loop='native') + CompiledDixonRegulator (master loop in C), {var}", us_v,
                              "S", max_dev(res_v.data, ref_s),
                              note=f"overhead vs bare: {(us_v - us_b) / us_b:.2f} x bare (Python loop), "
                                   f"{(us_v - us_c) / us_c:.2f} x bare C (run_fixed_inputs, {us_c:.3f} us/step)"))
        fair = max_dev(master_data["ME3"], ref_s)

        # ---- (a*) lean Python sketches ------------------------------------------------------
        me_files = FmuFiles(FMUS / "Kinematic_ME3.fmu", work)
        cs_files = FmuFiles(FMUS / "Kinematic_CS3.fmu", work)
        timed = interleaved_best({"loop": lambda: lean_python_me(me_files, gains, n, True),
                                  "bare": lambda: lean_python_me(me_files, gains, n, False)}, reps)
        (t, data), (tb, _) = timed["loop"], timed["bare"]
        lines.append(Line("a*", "sketch, ME3: raw ctypes, 12 FMI calls/step, controller called directly, record",
                          t / n * 1e6, "S", max_dev(data, ref_s), note=f"bare (fixed inputs) {tb / n * 1e6:.2f}"))
        timed = interleaved_best({"loop": lambda: lean_python_cs(cs_files, gains, n, True),
                                  "bare": lambda: lean_python_cs(cs_files, gains, n, False)}, reps)
        (t, data), (tb, _) = timed["loop"], timed["bare"]
        lines.append(Line("a*", "sketch, CS3: raw ctypes SetFloat64 + DoStep (out-params once) + GetFloat64, record",
                          t / n * 1e6, "S", max_dev(data, ref_s), note=f"bare (fixed inputs) {tb / n * 1e6:.2f}"))

        # ---- (b) fmpy.simulate_fmu on the closed-loop FMUs -----------------------------------
        sv = closed_loop_start_values(gains)
        cl = {v: FmuFiles(FMUS / f"KinematicClosedLoop_{v}.fmu", work) for v in ("ME3", "CS3")}
        for var, fmi_type, solver, label in (("ME3", "ModelExchange", "Euler", "forward Euler h = 1 ms"),
                                            ("ME3", "ModelExchange", "CVode", "CVode, rtol 1e-5 (default)"),
                                            ("CS3", "CoSimulation", None, "doStep 1 ms (Dormand-Prince inside)")):
            t, data = best_time(lambda: fmpy_run(cl[var], fmi_type, solver, sv, stop), min(reps, 2))
            dev = max_dev(data[:, 1:], ref_c[:, 1:]) if data.shape[0] == n + 1 else float("nan")
            lines.append(Line("b", f"fmpy.simulate_fmu KinematicClosedLoop_{var}, {label}, output 1 ms",
                              t / n * 1e6, "C", dev, note="whole call from the extracted folder"))

        # ---- (c) python-control ------------------------------------------------------------
        for max_step, label, r in ((None, "adaptive", min(reps, 2)), (H, "max_step = 1 ms", 1)):
            t, out = best_time(lambda: python_control_run(gains, stop, max_step), r)
            lines.append(Line("c", f"python-control nlsys+interconnect, input_output_response RK45 rtol 1e-8, {label}",
                              t / n * 1e6, "C", max_dev(out, ref_c[:, 1:6]),
                              note="continuous loop; outputs evaluated at all grid points"))

        # ---- (d) scipy solve_ivp, pure Python RK4 -------------------------------------------

        for max_step, label in ((None, "adaptive"), (H, "max_step = 1 ms")):
            t, (out, nfev) = best_time(lambda: solve_ivp_run(gains, stop, max_step), reps)
            lines.append(Line("d", f"scipy solve_ivp RK45 rtol 1e-8, t_eval = grid, pure-Python RHS, {label}",
                              t / n * 1e6, "C", max_dev(out, ref_c[:, 1:6]), calls=f"{nfev} RHS",
                              note="incl. commands on the grid"))
        t, data = best_time(lambda: python_rk4_sampled(gains, n), reps)
        lines.append(Line("d", "pure Python fixed-step RK4, sampled loop, no FMU (DixonRegulator + math)",
                          t / n * 1e6, "S", max_dev(data, ref_s)))

        # ---- (f) the compiled closed loop --------------------------------------------------
        out_vr = cl["CS3"].vrs(SIGNALS)
        sv_names = list(sv)
        for var in ("CS3", "ME3"):
            files = cl[var]
            handle = c.fmu_load(str(files.library).encode())
            if not handle:
                raise RuntimeError(f"cannot dlopen {files.library}")
            sv_vr, sv_val = files.vrs(sv_names), np.array([sv[k] for k in sv_names])
            if var == "CS3":
                for H_call in (1e-3, 1e-2, 1e-1):
                    m = int(round(stop / H_call))
                    data = np.empty((m + 1, 13))
                    us = c_check(c.cs_closed_loop(handle, files.token, files.resources, ptr(sv_vr, c_uint32),
                                                  ptr(sv_val), len(sv_vr), ptr(out_vr, c_uint32), len(out_vr), H_call,
                                                  m, 20, ptr(data)), "(f) CS3")
                    stride = int(round(H_call / H))
                    lines.append(Line("f", f"C: fmi3DoStep on KinematicClosedLoop_CS3, {H_call * 1e3:g} ms per call",
                                      us / stride, "C", max_dev(data[:, 1:], ref_c[::stride, 1:]),
                                      calls=f"{us:.2f} us/call"))
            else:
                data = np.empty((n + 1, 13))
                us = c_check(c.me_closed_loop(handle, files.token, files.resources, ptr(sv_vr, c_uint32), ptr(sv_val),
                                              len(sv_vr), files.nx, ptr(files.vrs(SIGNALS), c_uint32), len(SIGNALS),
                                              H, n, 20, ptr(data)), "(f) ME3")
                lines.append(Line("f", "C: RK4 over KinematicClosedLoop_ME3 through the FMI 3 C API", us, "C",
                                  max_dev(data[:, 1:], ref_c[:, 1:]), calls="15 FMI calls/step"))
            c.fmu_unload(handle)
        for H_call in (1e-3, 1e-2, 1e-1):
            m = int(round(stop / H_call))
            plant, run, data = plant_closed_loop_cs(FMUS / "KinematicClosedLoop_CS3.fmu", sv, H_call, m)
            t = min(run() for _ in range(reps))
            stride = int(round(H_call / H))
            lines.append(Line("f", f"Python Plant.do_step on KinematicClosedLoop_CS3, {H_call * 1e3:g} ms per call",
                              t / n * 1e6, "C", max_dev(data, ref_c[::stride, 1:]), calls=f"{t / m * 1e6:.2f} us/call"))
            plant, run, data = native_closed_loop_cs(FMUS / "KinematicClosedLoop_CS3.fmu", sv, H_call, m)
            t = min(run() for _ in range(max(reps, 20)))
            lines.append(Line("f", f"native loop (run_fixed_inputs) on KinematicClosedLoop_CS3, {H_call * 1e3:g} ms per call",
                              t / n * 1e6, "C", max_dev(data[:, 1:], ref_c[::stride, 1:]),
                              calls=f"{t / m * 1e6:.2f} us/call"))
        handle = c.fmu_load(str(me_files.library).encode())
        sv_vr = me_files.vrs(("x", "y", "theta"))
        for lean, calls in ((0, "23 FMI calls/step: master.py before f5588b1"), (1, "12 FMI calls/step")):
            data = np.empty((n + 1, 13))
            us = c_check(c.me_plant_sampled(handle, me_files.token, me_files.resources, ptr(sv_vr, c_uint32), ptr(p0),
                                            3, ptr(me_files.vrs(("v", "omega")), c_uint32),
                                            ptr(me_files.vrs(("x", "y", "theta")), c_uint32), ptr(gv), ptr(spv), H, n,
                                            lean, 20, ptr(data)), "(f) master loop in C")
            lines.append(Line("f", "C: the master's sampled loop over Kinematic_ME3 (FMI 3 C API) + C Dixon",
                              us, "S", max_dev(data, ref_s), calls=calls))
        c.fmu_unload(handle)

        # ---- table ----------------------------------------------------------------------------
        print(f"\n{'':3} {'us/step':>9} {'x (e)':>8} {'ref':>3} {'max|d|':>8}  what")
        for ln in lines:
            dev = "" if ln.dev is None else f"{ln.dev:8.1e}"
            extra = "; ".join(s for s in (ln.calls, ln.note) if s)
            print(f"{ln.key:<3} {ln.us:9.3f} {ln.us / us_e:8.1f} {ln.ref:>3} {dev:>8}  {ln.what}"
                  + (f"  [{extra}]" if extra else ""))
        ok = fair <= FAIR_TOL
        print(f"\nfairness: (e) vs (a) ME3 trajectory, all 12 signals: max|d| = {fair:.1e} "
              f"({'OK' if ok else 'MISMATCH'}, tolerance {FAIR_TOL:g})")

        print("\nper-call costs (us, best of 5 x 20000):")
        for name, us in per_call_costs(gains):
            print(f"  {us:7.3f}  {name}")

        if not args.no_profile:
            print()
            print(profile_master(FMUS / "Kinematic_ME3.fmu", "ME", gains, stop), end="")
            print()
            print(profile_master(FMUS / "Kinematic_CS3.fmu", "CS", gains, stop, top=10), end="")
        if not args.no_memory:
            for loop in ("python", "native"):
                mem = measure_memory(FMUS / "Kinematic_ME3.fmu", stop, loop)
                m0, m1 = mem["0"], mem["1"]
                peak = (f"peak RSS during the run {m0['hwm1'] / 1024:.1f} MiB = +{(m0['hwm1'] - m0['rss0']) / 1024:.1f} MiB"
                        if m0["reset"] else f"peak RSS {m0['hwm0'] / 1024:.1f} -> {m0['hwm1'] / 1024:.1f} MiB")
                print(f"\nmemory of (a) ME3, loop={loop}, {stop:g} s at 1 kHz, {m0['rows']} rows ({m0['result_bytes'] / 2**20:.2f} MiB "
                      f"result), fresh subprocess after imports + open_plant + a 10-step warm run:\n"
                      f"  RSS {m0['rss0'] / 1024:.1f} -> {m0['rss1'] / 1024:.1f} MiB (+{(m0['rss1'] - m0['rss0']) / 1024:.1f}); "
                      f"{peak}; tracemalloc peak during simulate {m1['trace_peak'] / 2**20:.2f} MiB (target <= 50 MB)")
    print(f"\nbench_cosim: {time.perf_counter() - wall0:.0f} s")
    return 0 if ok else 1


if __name__ == "__main__":
    gc.collect()
    sys.exit(main())
