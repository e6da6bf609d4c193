"""The plant layer's error: the FMU is missing, broken, lacks a variable, or an FMI call failed."""

from __future__ import annotations

from fmpy.fmi1 import FMICallException

from orchestrate.errors import WmrCosimError

__all__ = ["PlantError", "FMICallError"]


class PlantError(WmrCosimError, RuntimeError):
    """The plant FMU is missing, broken, lacks a variable, or an FMI call failed."""


class FMICallError(WmrCosimError, FMICallException):
    """An FMI function of the plant returned a status above warning during a run.

    fmpy's ``FMICallException`` (same message, ``function`` and ``status``), so ``except
    FMICallException`` still catches it; inside :func:`~orchestrate.cosim.master.simulate` it is
    reported as a ``SimulationError``.
    """

    def __init__(self, function: str, status: int):
        FMICallException.__init__(self, function=function, status=status)
