"""Peak commands and settling of the Dixon regulator on the ideal unicycle, and its per-call cost.

    .venv/bin/python benchmarks/controller_peaks.py [k alpha0 alpha1]

Closed loop: unicycle (1)-(4) + :class:`DixonRegulator` (continuous oscillator), solved by
scipy DOP853 (rtol 1e-10). For each start pose prints the peak |v| [m/s], |omega| [rad/s],
the largest distance from the setpoint [m], the time the max pose error first stays
below 1 cm [s], with ``phase0 = 0`` and with ``phase0 = aligned_phase(pose0)``. The first poses are
the default scenario's start and the README's example (and its former start, (2, 1, 3)).
"""

from __future__ import annotations

import sys
import timeit
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from orchestrate.controllers import DixonGains, DixonRegulator, aligned_phase  # noqa: E402

POSES = [(-1.0, -1.0, np.pi / 2), (2.0, 1.0, 0.5), (2.0, 1.0, 3.0), (-1.0, -1.0, 0.0), (0.0, 1.0, 0.0), (0.0, 2.0, 0.0), (2.0, 0.0, 0.0), (0.0, 0.0, 1.0),
         (-1.5, 1.0, 1.0), (1.0, -2.0, -1.0), (-2.0, -2.0, 1.0), (-1.0, 0.0, np.pi), (-6.0, 4.0, 0.5)]


def closed_loop(gains: DixonGains, pose0, t_end: float = 120.0):
    reg = DixonRegulator(gains, (0.0, 0.0, 0.0))
    row = np.empty(len(reg.signal_names))

    def rhs(t, s):
        reg.signals(t, s[:3], s[3:], row)
        return [row[0] * np.cos(s[2]), row[0] * np.sin(s[2]), row[1], reg.derivative(t, s[:3], s[3:])[0]]

    sol = solve_ivp(rhs, (0.0, t_end), np.r_[pose0, reg.initial_state()], method="DOP853",
                    rtol=1e-10, atol=1e-12, dense_output=True)
    ts = np.unique(np.r_[np.linspace(0.0, t_end, 12001), sol.t])
    states = sol.sol(ts)
    sig = np.array([reg.signals(t, states[:3, i], states[3:, i]).copy() for i, t in enumerate(ts)])
    return ts, states, sig


def main() -> None:
    base = DixonGains(*map(float, sys.argv[1:4])) if len(sys.argv) >= 4 else DixonGains()
    print(f"gains: {base}")
    print(f"{'start pose':>24} | {'phase0=0: |v|  |om| maxdist t<1cm':>36} | {'aligned: |v|  |om| maxdist t<1cm':>36}")
    for pose in POSES:
        cols = []
        for aligned in (False, True):
            g = DixonGains(base.k, base.alpha0, base.alpha1, base.delta_min,
                           aligned_phase(pose, (0, 0, 0)) if aligned else base.phase0)
            ts, s, sig = closed_loop(g, pose)
            err = np.max(np.abs(s[:3]), axis=0)
            above = np.nonzero(err >= 0.01)[0]
            t1 = ts[above[-1] + 1] if above.size and above[-1] + 1 < ts.size else (0.0 if not above.size else np.inf)
            cols.append(f"{np.abs(sig[:, 0]).max():6.2f} {np.abs(sig[:, 1]).max():5.2f} "
                        f"{np.hypot(s[0], s[1]).max():6.2f} {t1:6.1f}")
        print(f"{str(tuple(round(p, 3) for p in pose)):>24} | {cols[0]:>36} | {cols[1]:>36}")

    reg = DixonRegulator(base, (0.5, -0.3, 0.2))
    meas, xc, out = np.array([-1.0, -1.0, 0.3]), np.array([0.4]), np.empty(9)
    n = 20000
    for name, stmt in [("signals", lambda: reg.signals(3.0, meas, xc, out)),
                       ("derivative", lambda: reg.derivative(3.0, meas, xc)),
                       ("advance", lambda: reg.advance(3.0, 1e-3, meas, xc)),
                       ("command_derivative", lambda: reg.command_derivative(3.0, meas, xc, meas))]:
        dt = min(timeit.repeat(stmt, number=n, repeat=3)) / n
        print(f"{name:>20}: {dt * 1e6:6.2f} us/call")


if __name__ == "__main__":
    main()
