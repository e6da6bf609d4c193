"""Synthetic records with the columns the plants write, for tests of the figures (not of the dynamics).

Smooth decays: ``x = -d``, ``y = -d/2``, ``theta = 1.5 d`` with ``d = exp(-0.4 t)`` over 10 s, every
other column a multiple of ``0.1 d``; the metadata a sampled run of the kinematic law records.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from orchestrate.results.result import SimulationResult

GAINS = {"k": 1.0, "alpha0": 3.0, "alpha1": 0.4, "delta_min": 1e-3, "phase0": 0.0}
#: The columns of a run of the kinematic law, and of a motor-driven plant under backstepping.
KINEMATIC = ("time", "x", "y", "theta", "v", "omega", "w", "z1", "z2", "zd1", "zd2", "delta_d", "V")
DYNAMIC = KINEMATIC + ("V2", "tau_R", "tau_L", "eta1", "eta2", "V_R", "V_L", "i_R", "i_L")


def synthetic_record(names: Sequence[str], controller: str) -> SimulationResult:
    """A 401-row record of ``names`` as ``controller`` would have written it.

    Parameters
    ----------
    names
        The columns, ``"time"`` first.
    controller
        The controller's class name recorded in the metadata.

    Returns
    -------
    SimulationResult
        The record (see the module docstring for its values).
    """
    t = np.linspace(0.0, 10.0, 401)
    d = np.exp(-0.4 * t)
    cols = {"time": t, "x": -d, "y": -0.5 * d, "theta": 1.5 * d}
    data = np.column_stack([cols.get(n, 0.1 * d * (1 + i % 3)) for i, n in enumerate(names)])
    meta = {"controller": controller, "gains": GAINS, "setpoint": [0.0, 0.0, 0.0], "mode": "sampled", "step": 0.025}
    return SimulationResult(names, data, meta)
