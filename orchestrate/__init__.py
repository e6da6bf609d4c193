"""wmr-cosim: setpoint regulation of a wheeled mobile robot on Modelica plant FMUs.

The controller is the oscillator-based, globally exponential regulator of
W. E. Dixon, Z. P. Jiang and D. M. Dawson, "Global exponential setpoint control
of wheeled mobile robots: a Lyapunov approach", Automatica 36 (2000) 1741-1746.

    from orchestrate import DixonGains, DixonRegulator, open_plant, simulate

    plant = open_plant("fmus/Kinematic_ME3.fmu")
    controller = DixonRegulator(DixonGains(k=1.0, alpha0=1.0, alpha1=0.25), setpoint=(0.0, 0.0, 0.0))
    result = simulate(plant, controller, stop_time=30.0, step=0.01, initial_pose=(2.0, 1.0, 3.0))
    result.save("results/mine")

    from orchestrate import simulate_fmu            # any FMU open loop (fmpy's arguments), e.g. a foreign plant
    res = simulate_fmu("Other.fmu", stop_time=5.0, input={"cmd.v": ([0, 5], [0.5, 0.5])})

The names below are the public API; each is imported from its sub-package on first use, so
``import orchestrate`` (and every ``wmr-cosim`` subcommand) pays only for what it touches.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

#: Public name -> the module that defines it.
_API: dict[str, str] = {
    "simulate": "orchestrate.cosim.master",
    "SimulationError": "orchestrate.cosim.master",
    "simulate_fmu": "orchestrate.cosim.open_loop",
    "open_plant": "orchestrate.plant.adapter",
    "Plant": "orchestrate.plant.adapter",
    "run_scenario": "orchestrate.scenario.run",
    "Scenario": "orchestrate.scenario.scenario",
    "load_scenario": "orchestrate.scenario.scenario",
    "default_scenario": "orchestrate.scenario.scenario",
    "DixonRegulator": "orchestrate.controllers.dixon.regulator",
    "DixonGains": "orchestrate.controllers.dixon.gains",
    "SimulationResult": "orchestrate.results.result",
    "WmrCosimError": "orchestrate.errors",
}

__all__ = sorted(_API)


def __getattr__(name: str) -> Any:
    """``orchestrate.<name>`` for the public API, imported on first use (PEP 562)."""
    module = _API.get(name)
    if module is None:
        raise AttributeError(f"module 'orchestrate' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_API))
