"""Each of the master's Python loops (``orchestrate.cosim.loops``) stops at the first non-finite row.

The reference is the run without the fault: every row before it is kept bit for bit, and the error
names the column and the time. One test per loop, since each loop has its own row check (the CS loop
inlines it for speed): sampled ME (rk4 and cvode), sampled CS (FMI 2 and 3) and continuous.
"""

from __future__ import annotations

import numpy as np
import pytest

from orchestrate.controllers.dixon.gains import DixonGains
from orchestrate.controllers.dixon.regulator import DixonRegulator
from orchestrate.cosim.master import SimulationError, simulate
from orchestrate.plant.adapter import open_plant
from wrapped_block import Wrapped

POSE0 = (-1.0, -1.0, 0.5)


@pytest.mark.parametrize("variant, kw", [
    ("ME3", {"solver": "rk4"}), ("ME3", {"solver": "cvode"}), ("CS2", {}), ("CS3", {}),
    ("ME3", {"mode": "continuous"}),
])
def test_a_nan_command_stops_every_loop_with_the_rows_before_it(built_fmus, variant, kw):
    fmu = built_fmus["Kinematic"][variant]
    clean = simulate(open_plant(fmu), DixonRegulator(DixonGains()), stop_time=1.0, step=0.01, initial_pose=POSE0,
                     loop="python", **kw)
    with pytest.raises(SimulationError) as err:
        simulate(open_plant(fmu), Wrapped(DixonRegulator(DixonGains()), nan_from=0.5), stop_time=1.0, step=0.01,
                 initial_pose=POSE0, loop="python", **kw)
    kept = err.value.result
    if kw.get("mode") == "continuous":
        # inside the ODE the NaN reaches the state within the solver step that crosses t = 0.5 s: the run
        # stops there, at the measured pose, with the rows before that step kept
        assert "not finite" in str(err.value) and 40 <= len(kept) <= 50
    else:
        assert "(non-finite value in v at t = 0.5 s)" in str(err.value)
        assert len(kept) == 50                                  # t = 0 .. 0.49 s
    np.testing.assert_array_equal(kept.data, clean.data[:len(kept)])
