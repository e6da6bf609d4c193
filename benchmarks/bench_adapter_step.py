"""Step cost of the plant adapter on FMUs without events (issue 13: it must not change).

    .venv/bin/python benchmarks/bench_adapter_step.py [--fmus DIR] [--repeat N]

For the Kinematic plant as FMI 3 / FMI 2, Model Exchange / Co-Simulation (``fmus/``), prints the
best of N (default 7) timings, in microseconds per call, of

* ``Plant.state_derivatives`` (ME: SetTime + SetContinuousStates + GetDerivatives), the same calls
  on C arrays as CVode's right-hand side makes them (``Plant.state_derivatives_into``), and
  ``Plant.outputs_at``, or ``Plant.do_step`` + ``Plant.outputs`` (CS);
* one communication step of the master's Python loop (``simulate(..., loop="python")`` with the
  Dixon regulator, 20 000 steps of 1 ms, divided by the steps).

Run it from two checkouts (before/after a change) with the same ``--fmus`` to compare.
"""

from __future__ import annotations

import argparse
import ctypes
import sys
import timeit
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from orchestrate.controllers.dixon.gains import DixonGains  # noqa: E402
from orchestrate.controllers.dixon.regulator import DixonRegulator  # noqa: E402
from orchestrate.cosim.master import simulate  # noqa: E402
from orchestrate.plant.adapter import open_plant  # noqa: E402


def _best(fn, number: int, repeat: int) -> float:
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number * 1e6


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--fmus", type=Path, default=REPO / "fmus")
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    print(f"orchestrate from {REPO}")
    print(f"{'FMU':<20} {'call':<28} {'us/call':>9}")
    for variant in ("ME3", "ME2", "CS3", "CS2"):
        path = args.fmus / f"Kinematic_{variant}.fmu"
        plant = open_plant(path)
        plant.initialize({"x": -1.0, "y": -1.0})
        u = np.array([0.3, 0.2])
        if variant.startswith("ME"):
            x, out, y = plant.states(), np.empty(plant.nx), np.empty(3)
            plant.set_inputs(u)
            xp, outp = (a.ctypes.data_as(ctypes.POINTER(ctypes.c_double)) for a in (x, out))
            calls = {"state_derivatives": lambda: plant.state_derivatives(0.1, x, out),
                     "state_derivatives_into": lambda: plant.state_derivatives_into(0.1, xp, outp),
                     "outputs_at": lambda: plant.outputs_at(0.1, x, u, y)}
        else:
            y = np.empty(3)
            calls = {"do_step (1 ms)": lambda: plant.do_step(0.0, 1e-3, u), "outputs": lambda: plant.outputs(y)}
        for name, fn in calls.items():
            print(f"{path.name:<20} {name:<28} {_best(fn, 20000, args.repeat):9.3f}")
        plant.close()
        ctrl = DixonRegulator(DixonGains(k=1.0, alpha0=1.0, alpha1=0.25), setpoint=(0.0, 0.0, 0.0))
        n = 20000

        def run():
            simulate(open_plant(path), ctrl, stop_time=n * 1e-3, step=1e-3, initial_pose=(-1.0, -1.0, 1.5),
                     loop="python")
        per_step = min(timeit.repeat(run, number=1, repeat=max(2, args.repeat // 2))) / n * 1e6
        print(f"{path.name:<20} {'master step (python loop)':<28} {per_step:9.3f}")


if __name__ == "__main__":
    main()
