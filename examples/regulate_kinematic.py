"""A co-simulation script: the paper's regulator on the kinematic plant FMU, in a few lines.

    .venv/bin/python examples/regulate_kinematic.py [OUT_DIR]
"""

import sys

from orchestrate import DixonGains, DixonRegulator, open_plant, simulate
from orchestrate.controllers.dixon.regulator import aligned_phase
from orchestrate.scenario.project import ensure_project_fmu
from orchestrate.scenario.scenario import PROJECT_FMU_DIR

out_dir = sys.argv[1] if len(sys.argv) > 1 else "results/example"

plant = open_plant(ensure_project_fmu(PROJECT_FMU_DIR / "Kinematic_ME3.fmu"))   # builds it if missing
start, goal = (2.0, 1.0, 0.5), (0.0, 0.0, 0.0)            # x [m], y [m], theta [rad]
gains = DixonGains(k=1.0, alpha0=3.0, alpha1=0.4, phase0=aligned_phase(start, goal))
result = simulate(plant, DixonRegulator(gains, goal), stop_time=30.0, step=0.01, mode="sampled",
                  initial_pose=start)

print("final theta error [rad]:", result["theta"][-1])
print("settling time to 1 cm and 1 deg [s]:", result.summary()["settling_time_1cm_1deg"])
result.save(out_dir)           # result.csv, summary.json, path.png, errors.png, ...
