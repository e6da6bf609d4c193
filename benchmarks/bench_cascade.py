"""Figures of the PI cascade and the voltage-level backstepping law on the MotorDriven FMUs.

    .venv/bin/python benchmarks/bench_cascade.py [out_dir]

Prints (each through the master, `orchestrate.cosim.master.simulate`, default scenario (-1, -1, pi/2) -> origin,
k = 1, alpha0 = 3, alpha1 = 0.4, phase0 aligned, delta_min = 1e-3):

1. `compare_cascades` sampled at h = 1 ms, 30 s (ME3 + master RK4): the PI cascade (with and without EMF
   feed-forward) and the voltage law (weight 1 = the V3 of the brief, and weight 100);
2. the same in continuous mode (DOP853, rtol 1e-9), 30 s;
3. voltage limits v_max = 3, 2.5, 2 V (CS3, h = 1 ms): which laws still settle;
4. step sizes: h = 2 ms, 2.5 ms (ME3) and 10 ms (CS3, current bandwidth 50 rad/s);
5. the cost of one `signals` call.
"""

from __future__ import annotations

import math
import sys
import tempfile
import timeit
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from orchestrate.studies.cascade_compare import compare_cascades  # noqa: E402
from orchestrate.controllers.dynamic.cascade import make_backstepping_current  # noqa: E402
from orchestrate.controllers.dixon.regulator import aligned_phase  # noqa: E402
from orchestrate.controllers.dynamic.voltage_backstepping import make_voltage_backstepping  # noqa: E402
from orchestrate.cosim.master import SimulationError, simulate  # noqa: E402
from orchestrate.plant.adapter import open_plant  # noqa: E402
from orchestrate.results.result import settling_time  # noqa: E402

FMU = Path(__file__).resolve().parents[1] / "fmus"
START = (-1.0, -1.0, math.pi / 2)
GAINS = {"k": 1.0, "alpha0": 3.0, "alpha1": 0.4, "phase0": aligned_phase(START, (0, 0, 0))}
LAWS = {"PI cascade": ("backstepping-current", {}),
        "PI cascade + EMF ff": ("backstepping-current", {"emf_feedforward": True}),
        "voltage backstepping": ("backstepping-voltage", {}),
        "voltage backstepping, weight 100": ("backstepping-voltage", {"weight": 100.0})}


def table(rows) -> None:
    print(f"  {'law':34s} {'settle [s]':>10s} {'peak|V| [V]':>11s} {'peak|i| [A]':>11s} {'max|di| [A]':>11s} "
          f"{'net [J]':>8s} {'abs [J]':>8s} {'drawn [J]':>9s} {'Cu [J]':>7s} {'wall [s]':>8s}")
    for r in rows:
        st = "-" if r["settling_time_s"] is None else f"{r['settling_time_s']:.3f}"
        print(f"  {r['law']:34s} {st:>10s} {r['peak_abs_V_V']:11.3f} {r['peak_abs_i_A']:11.3f} "
              f"{r['max_current_error_A']:11.3g} {r['energy_net_J']:8.4f} {r['energy_abs_J']:8.4f} "
              f"{r['energy_drawn_J']:9.4f} {r['copper_loss_J']:7.4f} {r['wall_time_s']:8.1f}")


def run(make, params, variant="ME3", h=1e-3, stop_time=25.0):
    plant = open_plant(FMU / f"MotorDriven_{variant}.fmu")
    ctrl = make(GAINS | {"sample_time": h} | params, (0.0, 0.0, 0.0), plant)
    try:
        res = simulate(plant, ctrl, stop_time=stop_time, step=h, initial_pose=START)
    except SimulationError as exc:
        return f"failed: {exc}"
    e = res.errors()
    st = settling_time(res.time, e["position_err"], e["theta_err"])
    V = np.maximum(np.abs(res["V_R"]), np.abs(res["V_L"]))
    clipped = np.sum(V[:-1] >= ctrl.v_max * (1 - 1e-12)) * h
    return (f"settle {'not settled' if st is None else f'{st:.2f} s'}, clipped {clipped:.2f} s, "
            f"final |(x,y)| {math.hypot(res['x'][-1], res['y'][-1]):.2e} m, peak |i| "
            f"{max(np.abs(res['i_R']).max(), np.abs(res['i_L']).max()):.3g} A")


def main() -> None:
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="bench_cascade_"))
    print(f"1. sampled h = 1 ms, 30 s (tables in {out}/sampled)")
    table(compare_cascades({}, out / "sampled", laws=LAWS)["rows"])
    print(f"2. continuous (DOP853), 30 s (tables in {out}/continuous)")
    table(compare_cascades({"mode": "continuous"}, out / "continuous", laws=LAWS)["rows"])
    print("3. voltage limit (CS3, h = 1 ms, 25 s)")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for v_max in (3.0, 2.5, 2.0):
            for label, (kind, extra) in LAWS.items():
                make = make_backstepping_current if kind == "backstepping-current" else make_voltage_backstepping
                print(f"  v_max {v_max:3.1f} V  {label:34s} {run(make, extra | {'v_max': v_max}, 'CS3')}")
        print("4. step size")
        for variant, h, extra in (("ME3", 2e-3, {}), ("ME3", 2.5e-3, {}), ("CS3", 1e-2, {"bandwidth": 50.0})):
            for label, make in (("PI cascade", make_backstepping_current),
                                ("voltage backstepping", make_voltage_backstepping)):
                print(f"  {variant} h = {h * 1e3:4.1f} ms {extra or ''} {label:22s} {run(make, extra, variant, h)}")
    print("5. cost of one signals call")
    x = np.array([-1.0, -1.0, 1.5, 0.1, 0.2, 0.3, 0.1])
    for label, make in (("PI cascade", make_backstepping_current), ("voltage backstepping", make_voltage_backstepping)):
        ctrl = make(GAINS, (0.0, 0.0, 0.0), open_plant(FMU / "MotorDriven_ME3.fmu"))
        xc, row = ctrl.initial_state(), np.empty(len(ctrl.signal_names))
        n = 20000
        ts = iter(np.arange(n * 5) * 1e-6)  # a new t every call: the cascade's cache must not hit
        dt = timeit.timeit(lambda: ctrl.signals(next(ts), x, xc, out=row), number=n) / n
        print(f"  {label:22s} {dt * 1e6:6.1f} us")


if __name__ == "__main__":
    main()
