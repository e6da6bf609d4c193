"""The plant layer's error: the FMU is missing, broken, lacks a variable, or an FMI call failed."""

from __future__ import annotations

from fmpy.fmi1 import FMICallException

from orchestrate.errors import WmrCosimError

__all__ = ["PlantError", "PlantTerminated", "FMICallError"]


class PlantError(WmrCosimError, RuntimeError):
    """The plant FMU is missing, broken, lacks a variable, or an FMI call failed."""


class PlantTerminated(PlantError):
    """The FMU asked to end the simulation (``terminateSimulation``) at ``time`` [s].

    :func:`~orchestrate.cosim.master.simulate` ends the run there and keeps the rows so far
    (status ``terminated by the FMU at t = ...``); it is not a failure.
    """

    def __init__(self, fmu_name: str, time: float):
        super().__init__(f"{fmu_name}: the FMU asked to terminate the simulation at t = {time:.6g} s")
        self.time = float(time)


class FMICallError(WmrCosimError, FMICallException):
    """An FMI function of the plant returned a status above warning during a run.

    fmpy's ``FMICallException`` (same message, ``function`` and ``status``), so ``except
    FMICallException`` still catches it; inside :func:`~orchestrate.cosim.master.simulate` it is
    reported as a ``SimulationError``.
    """

    def __init__(self, function: str, status: int):
        FMICallException.__init__(self, function=function, status=status)
