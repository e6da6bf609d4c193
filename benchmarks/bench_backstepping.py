"""Figures of the torque-level backstepping controller on the RigidBody plant FMU.

    .venv/bin/python benchmarks/bench_backstepping.py

Prints (each through the master, `orchestrate.cosim.master.simulate`):

1. the default scenario (start (-1, -1, pi/2), default DixonGains, sampled h = 10 ms, ME3 + RK4,
   60 s) for K_a = k M (the default) and K_a = kappa M: peak |tau_R|, |tau_L| [N.m] and when,
   tau(0), peak |v|, |omega|, final pose error;
2. the same with torque saturation tau_max;
3. continuous mode, pure law (delta_min = 0, k = 2, alpha0 = 1, alpha1 = 0.5): the largest
   |V2(t) / (V2(0) e^{-2kt}) - 1| while V2 > 1e-10 and the fitted pose decay rate;
4. 20 % heavier plant than the controller's model (sampled h = 1 ms, k = 3, alpha1 = 1,
   delta_min = 1e-3): final pose error and V2, against the matched run;
5. the cost of one `signals` call and wall time of the runs.
"""

from __future__ import annotations

import math
import sys
import time
import timeit
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from orchestrate.controllers import DixonGains  # noqa: E402
from orchestrate.controllers.dynamic.backstepping import make_backstepping  # noqa: E402
from orchestrate.cosim.master import simulate  # noqa: E402
from orchestrate.plant.adapter import open_plant  # noqa: E402
from orchestrate.results.result import fitted_rate  # noqa: E402

FMU = Path(__file__).resolve().parents[1] / "fmus"
START = (-1.0, -1.0, math.pi / 2)


def run(params, *, mode="sampled", stop_time=60.0, step=1e-2, variant="ME3", start_values=None, matched=True):
    plant = open_plant(FMU / f"RigidBody_{variant}.fmu")
    ctrl = make_backstepping(params, (0.0, 0.0, 0.0), plant, start_values=start_values if matched else None)
    t0 = time.perf_counter()
    res = simulate(plant, ctrl, stop_time=stop_time, step=step, mode=mode, initial_pose=START,
                   start_values=start_values)
    return res, ctrl, time.perf_counter() - t0


def pose_error(res):
    return math.hypot(res["x"][-1], res["y"][-1]), abs(res["theta"][-1])


def peaks(res):
    i = int(np.argmax(np.maximum(np.abs(res["tau_R"]), np.abs(res["tau_L"]))))
    return (f"peak |tau_R| {np.max(np.abs(res['tau_R'])):6.3f} |tau_L| {np.max(np.abs(res['tau_L'])):6.3f} N.m "
            f"at t={res.time[i]:5.2f} s, tau(0)=({res['tau_R'][0]:+.3f}, {res['tau_L'][0]:+.3f}), "
            f"|v|max {np.max(np.abs(res['v'])):.3f} m/s, |omega|max {np.max(np.abs(res['omega'])):.3f} rad/s")


def main() -> None:
    warnings.simplefilter("ignore")
    probe = open_plant(FMU / "RigidBody_ME3.fmu")
    m, inertia = probe.start_value("m"), probe.start_value("I")
    print(f"1. default start, sampled h = 10 ms, 60 s ({DixonGains()})")
    for kappa in (None, 1.0, 5.0, 20.0):
        params = {} if kappa is None else {"ka": [kappa * m, kappa * inertia]}
        res, ctrl, wall = run(params)
        pos, head = pose_error(res)
        label = "K_a = k M (default)" if kappa is None else f"K_a = {kappa:g} M"
        print(f"   {label:>20}: {peaks(res)}; final |(x~,y~)| {pos:.2e} m, |theta~| {head:.2e} rad [{wall:.1f} s]")
    print("2. default scenario with torque saturation")
    for tau_max in (0.1, 0.05, 0.02):
        res, ctrl, wall = run({"tau_max": tau_max})
        pos, head = pose_error(res)
        sat = res.time[res["tau_scale"] < 1.0]
        span = f"saturated {len(sat) * res.meta['step']:.2f} s (last at {sat[-1]:.2f} s)" if len(sat) else "never saturated"
        print(f"   tau_max {tau_max:g} N.m: {peaks(res)}; {span}; final |(x~,y~)| {pos:.2e} m, |theta~| {head:.2e} rad")
    print("3. continuous, pure law (k = 2, alpha0 = 1, alpha1 = 0.5, delta_min = 0), 10 s")
    pure = {"k": 2.0, "alpha0": 1.0, "alpha1": 0.5, "delta_min": 0.0}
    for label, extra in (("K_a = k M", {}), ("K_a = diag(18, 9)", {"ka": [18.0, 9.0]})):
        res, ctrl, wall = run(pure | extra, mode="continuous", stop_time=10.0, step=1e-3)
        t, V2 = res.time, res["V2"]
        ok = V2 > 1e-10
        ratio = V2[ok] / (V2[0] * np.exp(-2 * ctrl.rate * t[ok]))
        err = np.maximum(np.hypot(res["x"], res["y"]), np.abs(res["theta"]))
        print(f"   {label}: V2(0) = {V2[0]:.3f}, c = {ctrl.rate:g}, V2/(V2(0)e^(-2ct)) in [{ratio.min():.9f}, "
              f"{ratio.max():.9f}] down to V2 = 1e-10 (t = {t[ok][-1]:.2f} s); pose rate "
              f"{fitted_rate(t[t >= 3], err[t >= 3]):.3f} 1/s; {peaks(res)} [{wall:.1f} s]")
    print("4. plant mass 1.2 m, controller nominal (sampled h = 1 ms, k = 3, alpha0 = 1, alpha1 = 1, delta_min = 1e-3)")
    floor = {"k": 3.0, "alpha0": 1.0, "alpha1": 1.0}
    for label, sv, matched in (("matched", None, True), ("mismatch", {"m": 1.2 * m}, False)):
        res, ctrl, wall = run(floor, stop_time=10.0, step=1e-3, start_values=sv, matched=matched)
        pos, head = pose_error(res)
        marks = ", ".join(f"V2({T:g} s) {res['V2'][int(round(T / 1e-3))]:.1e}" for T in (2, 4, 6, 8, 10))
        print(f"   {label:>8}: final |(x~,y~)| {pos:.3e} m, |theta~| {head:.3e} rad; {marks}; {peaks(res)} [{wall:.1f} s]")
    print("5. cost")
    ctrl = make_backstepping({}, (0.0, 0.0, 0.0), probe)
    meas, xc, out = np.array([-1.0, -1.0, 1.5, 0.2, 0.1]), np.zeros(1), np.empty(len(ctrl.signal_names))
    n = 20000
    per = timeit.timeit(lambda: ctrl.signals(1.0, meas, xc, out), number=n) / n
    print(f"   signals(): {per * 1e6:.1f} us per call")
    for variant in ("ME3", "CS3", "CS2"):
        _, _, wall = run(floor, stop_time=10.0, step=1e-3, variant=variant)
        print(f"   10 s sampled at 1 ms on {variant}: {wall:.2f} s wall")


if __name__ == "__main__":
    main()
