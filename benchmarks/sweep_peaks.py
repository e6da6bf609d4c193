"""Peak commands of the default sweep: one fixed ``phase0 = 0`` against ``phase0`` aligned per pose.

    nice .venv/bin/python benchmarks/sweep_peaks.py [N] [SEED]

Runs the tasks of ``wmr-cosim sweep`` (the default gains of ``DixonGains``, the default pose box and
step; N runs, default 200, seed default 1) in this process twice: with ``phase0 = 0`` for every run
(what a sweep did before it aligned the phase) and with the sweep's default, ``phase0 = "aligned"``
(each run's z_d(0) along its z(0)). Prints the median and maximum of the runs' peak |v| [m/s] and
peak |omega| [rad/s], and how many runs settled. The project's Kinematic_ME3.fmu is built on first use.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from orchestrate.scenario.run import ensure_project_fmu  # noqa: E402
from orchestrate.scenario.scenario import PROJECT_FMU_DIR  # noqa: E402
from orchestrate.studies.sweep import make_tasks, run_task  # noqa: E402


def peaks(n: int, seed: int, gains: dict) -> tuple[np.ndarray, np.ndarray, int]:
    plant = ensure_project_fmu(PROJECT_FMU_DIR / "Kinematic_ME3.fmu")
    runs = [run_task(t) for t in make_tasks(n, seed, gains=gains, plant=plant)]
    v = np.array([r["peak_abs_v_m_s"] for r in runs], dtype=float)
    om = np.array([r["peak_abs_omega_rad_s"] for r in runs], dtype=float)
    return v, om, sum(bool(r["converged"]) for r in runs)


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 200
    seed = int(sys.argv[2]) if len(sys.argv) > 2 else 1
    print(f"default sweep, {n} runs, seed {seed}")
    for label, gains in (("phase0 = 0", {"phase0": 0.0}), ("phase0 aligned (default)", {})):
        t0 = time.process_time()
        v, om, settled = peaks(n, seed, gains)
        print(f"{label:>26}: peak |v| median {np.nanmedian(v):.3g} max {np.nanmax(v):.3g} m/s, "
              f"peak |omega| median {np.nanmedian(om):.3g} max {np.nanmax(om):.3g} rad/s, "
              f"{settled}/{n} settled ({time.process_time() - t0:.1f} s CPU)")


if __name__ == "__main__":
    main()
