"""The explicit ODE handed from the Modelica front end to the FMU writer.

An :class:`ExplicitODE` is the contract between :mod:`orchestrate.compiler.frontend`
(Modelica -> equations solved for ``[der(x); algebraics]``) and
:mod:`orchestrate.compiler.fmu_writer` (explicit ODE -> FMI 3.0 Model Exchange FMU):

    xdot = f(t, x, u, p)        y = g(t, x, u, p)

Every variable carries the unit and description of its Modelica declaration so the
FMU's modelDescription.xml can show them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca


@dataclass(frozen=True)
class Variable:
    """One scalar variable of the model.

    ``name`` is the flattened Modelica name (for example ``"theta"`` or
    ``"motR.i"``); ``unit`` an SI unit string (``""`` if dimensionless);
    ``start`` the start value (initial state, default input, parameter value).
    """

    name: str
    unit: str = ""
    description: str = ""
    start: float = 0.0


@dataclass
class ExplicitODE:
    """An explicit ODE ``xdot = f(t, x, u, p)``, outputs ``y = g(t, x, u, p)``.

    ``rhs`` is a :class:`casadi.Function` with inputs ``(t, x, u, p)`` and outputs
    ``(xdot, y)``, all dense column vectors ordered as ``states``, ``inputs``,
    ``parameters`` and ``outputs``. An output whose name equals a state's name is
    that state itself exposed with causality ``output`` (its ``y`` entry is the state).
    ``time_dependent`` says whether ``rhs`` depends explicitly on ``t``.
    """

    name: str
    description: str
    states: list[Variable]
    inputs: list[Variable]
    outputs: list[Variable]
    parameters: list[Variable]
    rhs: ca.Function
    time_dependent: bool = False
    source_files: list[str] = field(default_factory=list)

    @property
    def model_identifier(self) -> str:
        """A C identifier for the FMU: ``WMR.Plants.Kinematic`` -> ``WMR_Plants_Kinematic``."""
        return self.name.replace(".", "_")
