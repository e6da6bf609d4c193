"""The master's law behind a Jacobi engine's coupling (``docs/engines.md``, "The coupling").

:class:`JacobiHold` hands the plant over ``[t_i, t_{i+1}]`` the law's sample of ``t_{i-1}``, with the
engine's start (:class:`~orchestrate.studies.engine_checks.Coupling`); :func:`couplings` is each
engine's start, libcosim's first command read from the controller FMU
(:func:`controller_initial_outputs`).
"""

from __future__ import annotations

import math
import shutil
from typing import Sequence

import numpy as np

from orchestrate.controllers.block import BlockInfo
from orchestrate.controllers.dixon.regulator import DixonRegulator
from orchestrate.ssp.export import COMMANDS, CONTROLLER, Loop, POSE
from orchestrate.studies.engine_checks import Coupling, EngineError

__all__ = ["JacobiHold", "controller_initial_outputs", "couplings"]


class JacobiHold(BlockInfo):
    """A sampled law behind a Jacobi coupling: the command over ``[t_i, t_{i+1}]`` is the law's sample
    of ``t_{i-1}`` (what a master that steps plant and controller together from the same inputs hands
    the plant), and over ``[t_0, t_1]`` the coupling's first command; the first sample sees the
    coupling's first pose (:class:`Coupling`).

    State ``xc = [phi, x, y, theta, t]``: the inner law's phase, pose and time of the last sample
    (``t`` NaN before the first step). ``signals`` evaluates the inner law there; ``advance``
    propagates the inner phase from that sample to ``t`` with that pose held, and takes ``(t, p)``.

    Parameters
    ----------
    inner : DixonRegulator
        The sampled law (13)-(17), (38); its ``signals`` and ``advance`` do all the arithmetic.
    coupling : Coupling
        The engine's start.
    """

    measured_roles: tuple[str, ...] = ("x", "y", "theta")
    command_names: tuple[str, ...] = ("v", "omega")

    def __init__(self, inner: DixonRegulator, coupling: Coupling):
        self.inner = inner
        self.coupling = coupling
        self.signal_names = inner.signal_names
        self.n_states = 5
        self.setpoint, self.gains = inner.setpoint, inner.gains

    def initial_state(self) -> np.ndarray:
        return np.array([float(self.inner.initial_state()[0]), 0.0, 0.0, 0.0, math.nan])

    def signals(self, t: float, measured: np.ndarray, xc: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        if math.isnan(xc[4]):
            first = self.coupling.first_command
            if first is None:
                pose = measured if self.coupling.first_pose is None else np.asarray(self.coupling.first_pose, float)
                return self.inner.signals(t, pose, xc[:1], out)
            out = np.zeros(len(self.signal_names)) if out is None else out
            out[:] = 0.0
            out[0], out[1] = first
            return out
        return self.inner.signals(float(xc[4]), xc[1:4], xc[:1], out)

    def derivative(self, t: float, measured: np.ndarray, xc: np.ndarray) -> np.ndarray:
        raise EngineError("JacobiHold is a sampled block: run it in sampled mode")

    def advance(self, t: float, h: float, measured: np.ndarray, xc: np.ndarray) -> np.ndarray:
        if math.isnan(xc[4]):
            first = self.coupling.first_pose
            pose = np.asarray(measured, dtype=float)[:3] if first is None else np.asarray(first, dtype=float)
            return np.array([float(xc[0]), *pose, t])
        phi = self.inner.advance(float(xc[4]), t - float(xc[4]), xc[1:4], xc[:1])
        return np.array([float(phi[0]), float(measured[0]), float(measured[1]), float(measured[2]), t])


def controller_initial_outputs(loop: Loop, pose: Sequence[float]) -> tuple[float, float]:
    """``(v, omega)`` of the loop's controller FMU right after its initialization with its ``.ssv``
    values and the inputs ``pose`` (fmpy's FMI 2 calls): what libcosim hands the plant over
    ``[t_0, t_1]``, since its initialization passes the plant's initial pose to the controller.

    Parameters
    ----------
    loop : Loop
        The loop (its controller component and start time).
    pose : sequence of float
        ``(x, y, theta)`` at its inputs.

    Returns
    -------
    tuple of float
        The initial commands.
    """
    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave
    comp = next(c for c in loop.components if c.name == CONTROLLER)
    md = comp.read_model_description()          # the loop read it
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipped = extract(str(comp.fmu))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="probe")
    try:
        fmu.instantiate()
        fmu.setupExperiment(startTime=loop.start_time)
        names = list(comp.parameters) + list(POSE)
        values = [v for v, _ in comp.parameters.values()] + [float(p) for p in pose]
        fmu.setReal([vr[n] for n in names], values)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        v, omega = fmu.getReal([vr[c] for c in COMMANDS])
        fmu.terminate()
    finally:
        fmu.freeInstance()
        shutil.rmtree(unzipped, ignore_errors=True)
    return float(v), float(omega)


def couplings(loop: Loop, pose: Sequence[float]) -> dict[str, Coupling]:
    """Each engine's start (module docstring): libcosim's first command is the controller's initial
    output and its first sample sees ``p_0``; fmpy's runner starts every connector at 0.

    Parameters
    ----------
    loop : Loop
        The loop (its controller FMU is probed, :func:`controller_initial_outputs`).
    pose : sequence of float
        The initial pose ``(x, y, theta)``.

    Returns
    -------
    dict of str to Coupling
        ``{"libcosim": ..., "fmpy": ...}``.
    """
    return {"libcosim": Coupling("libcosim", controller_initial_outputs(loop, pose), None, 1),
            "fmpy": Coupling("fmpy", (0.0, 0.0), (0.0, 0.0, 0.0), 2)}
