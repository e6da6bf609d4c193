"""Master overhead with the Python regulator, its C kernel and the native loop, next to bare FMU stepping.

    .venv/bin/python benchmarks/bench_controller_kernel.py

Prints, for the Kinematic CS3, CS2 and ME3 FMUs (10 s at h = 1 ms, best of 7 interleaved
repetitions): bare stepping (fixed inputs, no controller, no recording) as a Python loop of Plant
calls and as the C loop of ``orchestrate.cosim.native_loop.run_fixed_inputs`` (bench_cosim.bare_c:
fixed inputs, time + outputs recorded); the master with a no-op controller (its bookkeeping);
the master with DixonRegulator / CompiledDixonRegulator on the Python loop (``loop="python"``)
and with CompiledDixonRegulator on the native loop (``loop="native"``). The overhead
(controller + recording) = total - bare, as a ratio to bare stepping, target <= 0.5; the native
loop's against both bare loops. Then the largest difference between the records (native vs
Python loop: must be 0.0). Reuses the timing helpers of bench_cosim.py. Ratios within one run
are what to read; absolute times are noisy.
"""
import math
import sys

import numpy as np
sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parent))
import bench_cosim as B
from orchestrate.controllers.dixon.regulator import DixonRegulator
from orchestrate.controllers.dixon.compiled import CompiledDixonRegulator
from orchestrate.controllers.dixon.gains import DixonGains
from orchestrate.cosim.master import simulate
from orchestrate.plant.adapter import open_plant
g = DixonGains(); stop = 10.0; n = int(stop / B.H); reps = 7

# controller pair alone
y = np.array([-1.0, -1.0, math.pi / 2]); rec = np.empty((n + 1, 13))
def pair(ctrl):
    xc = ctrl.initial_state()
    for i in range(n):
        t = i * B.H
        ctrl.signals(t, y[0:3], xc, out=rec[i, 4:])
        xc = ctrl.advance(t, B.H, y[0:3], xc)
def empty():
    for i in range(n):
        t = i * B.H; y[0:3]; rec[i, 4:]; y[0:3]
mk = {"python": lambda: DixonRegulator(g, B.SETPOINT),
      "compiled": lambda: CompiledDixonRegulator(g, B.SETPOINT, sample_time=B.H),
      "compiled-ctypes": lambda: CompiledDixonRegulator(g, B.SETPOINT, sample_time=B.H, backend="ctypes")}
r = B.interleaved_best({"loop": empty, **{k: (lambda f=f: pair(f())) for k, f in mk.items()}}, reps)
base = r["loop"][0]
for k in mk:
    print(f"signals+advance pair, {k:16s}: {(r[k][0] - base) / n * 1e6:.3f} us (loop skeleton {base / n * 1e6:.3f} us subtracted)")


def us(r, k):
    """Best time of ``r[k]`` in us per step."""
    return r[k][0] / n * 1e6


def over(total, bare):
    """``overhead us = ratio x bare`` text for ``total - bare``."""
    return f"{total - bare:6.2f} us = {(total - bare) / bare:5.2f}x"


print("\ncolumns: us/step (best wall time / 10 000 steps, instantiate + initialize included); overhead = total - bare\n"
      "(us, x bare); bare Py = the Python loop of Plant calls (bare_cs/bare_me), bare C = run_fixed_inputs (B.bare_c:\n"
      "fixed inputs, records time + outputs); held = no-op controller; controller = total - held")
for var in ("CS3", "CS2", "ME3"):
    kind = "ME" if var == "ME3" else "CS"
    plant = open_plant(B.FMUS / f"Kinematic_{var}.fmu", interface_type=kind)
    bare = B.bare_me if kind == "ME" else B.bare_cs
    data_c = np.empty((n + 1, 1 + len(plant.output_roles)))
    def run(ctrl, loop="python"):
        return simulate(plant, ctrl, stop_time=stop, step=B.H, mode="sampled", initial_pose=B.POSE0,
                        loop=loop)
    run(mk["compiled"](), "python"); run(mk["compiled"](), "native"); B.bare_c(plant, n, data_c)   # warm-up, builds
    fns = {"bare": lambda: bare(plant, n), "bare C": lambda: B.bare_c(plant, n, data_c), "held": lambda: run(B.HeldCommands())}
    fns |= {k: (lambda f=f: run(f(), "python")) for k, f in mk.items()}
    fns["native"] = lambda: run(mk["compiled"](), "native")
    r = B.interleaved_best(fns, reps)
    ub, uc, uh = us(r, "bare"), us(r, "bare C"), us(r, "held")
    print(f"Kinematic_{var}: bare Py {ub:.2f} us/step; bare C {uc:.3f}; held (no-op ctrl, Python loop) {uh:.2f} "
          f"(bookkeeping {over(uh, ub).strip()} bare Py)")
    for k in mk:
        u = us(r, k)
        print(f"   {k + ', loop=python':28s} total {u:6.2f}  overhead {over(u, ub)} bare Py   controller {u - uh:5.2f} us")
    u = us(r, "native")
    print(f"   {'compiled, loop=native':28s} total {u:6.2f}  overhead {over(u, ub)} bare Py;  vs bare C: {over(u, uc)} bare C")
    res = {k: r[k][1].data for k in ("python", "compiled", "native")}
    d_native = float(np.max(np.abs(res["native"] - res["compiled"])))
    d_ctrl = float(np.max(np.abs(res["compiled"] - res["python"])))
    print(f"   max|native - python loop| over the record ({len(res['native'])} rows, compiled controller both): "
          f"{d_native} (must be 0.0); max|compiled - python controller|: {d_ctrl}")
