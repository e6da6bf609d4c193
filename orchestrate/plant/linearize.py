"""Linearize a Model Exchange FMU at an operating point through its (FMI 3 or 2) directional derivatives.

    plant = open_plant("fmus/MotorDriven_ME3.fmu"); plant.initialize()
    sys = linearize(plant, x=x0, u=u0)              # control.StateSpace, names on it
    sys.A, sys.B, sys.C, sys.D

For ``der(x) = f(t, x, u)``, ``y = g(t, x, u)`` at ``(t, x, u)``::

    A = df/dx,  B = df/du,  C = dg/dx,  D = dg/du

each column from one ``fmi3GetDirectionalDerivative`` (FMI 2: ``fmi2GetDirectionalDerivative``)
call with a unit seed (exact up to rounding: the project's FMUs evaluate it by CasADi's
forward-mode AD, not by differences).
fmpy 0.3.32 exposes ``getDirectionalDerivative`` but has no linearization of its own.

Units: states in the FMU's units (the order of ``plant.state_names``); inputs and outputs
given as interface *roles* are SI (the interface's unit factors are applied to ``B, C, D``),
those given as FMU variable names are in FMU units.
"""

from __future__ import annotations

from typing import Sequence

import control
import numpy as np

from orchestrate.errors import WmrCosimError, first_line
from orchestrate.plant.adapter import Plant, PlantError

__all__ = ["LinearizationError", "linearize"]


class LinearizationError(WmrCosimError, ValueError):
    """The plant cannot be linearized (not Model Exchange, bad operating point or name)."""


def _jacobian_columns(plant: Plant, unknowns: list[str], knowns: list[str]) -> np.ndarray:
    """``d(unknowns)/d(known_j)`` for every known, one directional derivative (unit seed) per column."""
    seed = np.ones(1)
    jac = np.empty((len(unknowns), len(knowns)))
    for j, known in enumerate(knowns):
        jac[:, j] = plant.directional_derivative(unknowns, [known], seed)
    return jac


def _resolve(plant: Plant, names: Sequence[str] | None, direction: str) -> tuple[list[str], list[str], np.ndarray]:
    """(labels, FMU variable names, SI factors) of the chosen inputs or outputs."""
    maps = {m.role: m for m in (plant.interface.inputs if direction == "input" else plant.interface.outputs)}
    roles = plant.input_roles if direction == "input" else plant.output_roles
    labels = list(roles if names is None else names)
    fmu_names, scales = [], []
    for label in labels:
        if label in maps:
            fmu_names.append(maps[label].name)
            scales.append(maps[label].scale)
        else:
            try:
                var = plant.variable(label)
            except PlantError:
                raise LinearizationError(f"{plant.path.name}: '{label}' is neither an {direction} role "
                                         f"({', '.join(roles)}) nor a variable of the FMU") from None
            if direction == "input" and var.causality != "input":
                raise LinearizationError(f"{plant.path.name}: '{label}' is not an input (causality {var.causality})")
            fmu_names.append(label)
            scales.append(1.0)
    return labels, fmu_names, np.array(scales)


def linearize(plant: Plant, t: float = 0.0, x: Sequence[float] | None = None, u: Sequence[float] | None = None,
              *, inputs: Sequence[str] | None = None, outputs: Sequence[str] | None = None) -> control.StateSpace:
    """Linear model ``(A, B, C, D)`` of a Model Exchange FMU at ``(t, x, u)`` as a ``control.StateSpace``.

    Parameters
    ----------
    plant : a Model Exchange :class:`~orchestrate.plant.adapter.Plant` (FMI 3 or 2) that provides directional
        derivatives; initialized with its
        start values first if it is not yet.
    t : time [s] of the operating point.
    x : state vector in the order of ``plant.state_names`` (FMU units); default: the FMU's current states.
    u : all plant inputs, SI, in the order of ``plant.input_roles``; default zeros.
    inputs, outputs : columns of ``B, D`` / rows of ``C, D`` -- interface roles (SI) or FMU
        variable names; default all input roles / all output roles.

    Returns a StateSpace with ``states=plant.state_names`` and the chosen input and output names.
    """
    if plant.kind != "ME":
        raise LinearizationError(f"{plant.path.name}: linearization needs a Model Exchange FMU, this one is {plant.kind}")
    if not plant.initialized:
        plant.initialize()
    in_labels, in_names, in_scale = _resolve(plant, inputs, "input")
    out_labels, out_names, out_scale = _resolve(plant, outputs, "output")
    x = plant.states() if x is None else np.asarray(x, dtype=float).ravel()
    u = np.zeros(len(plant.input_roles)) if u is None else np.asarray(u, dtype=float).ravel()
    if x.shape != (plant.nx,):
        raise LinearizationError(f"x must have {plant.nx} entries ({', '.join(plant.state_names)}), got {x.size}")
    if u.shape != (len(plant.input_roles),):
        raise LinearizationError(f"u must have {len(plant.input_roles)} entries ({', '.join(plant.input_roles)}), got {u.size}")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(u)) and np.isfinite(t)):
        raise LinearizationError("operating point (t, x, u) must be finite")

    plant.derivatives(float(t), x, u)              # loads t, x, u into the FMU
    der_names = [plant.model_description.derivatives[i].variable.name for i in range(plant.nx)]
    unknowns = der_names + out_names
    knowns = list(plant.state_names) + in_names
    try:
        jac = _jacobian_columns(plant, unknowns, knowns)
    except PlantError:
        raise
    except Exception as exc:  # FMICallException from fmpy
        raise PlantError(f"{plant.path.name}: GetDirectionalDerivative failed: {first_line(exc)}") from None
    nx = plant.nx
    A = jac[:nx, :nx]
    B = jac[:nx, nx:] / in_scale[np.newaxis, :]
    C = out_scale[:, np.newaxis] * jac[nx:, :nx]
    D = out_scale[:, np.newaxis] * jac[nx:, nx:] / in_scale[np.newaxis, :]
    return control.ss(A, B, C, D, states=list(plant.state_names), inputs=in_labels, outputs=out_labels,
                      name=f"{plant.path.stem}_lin")
