r"""Rigid-body dynamics of the differential-drive robot, ``M v' + V_m(v) v + F(v) = B tau``.

The model the torque-level (backstepping) controller inverts, built from the *plant's own
parameters* so there is one source of truth (``modelica/WMR/Components/DiffDriveBody.mo``
with ``J = 0``, as in ``WMR.Plants.RigidBody``)::

    v = [v, omega]        forward speed of the axle midpoint [m/s], turn rate [rad/s]
    tau = [tau_R, tau_L]  wheel torques [N.m]
    M      = diag(m, I)                              [kg, kg.m2]
    V_m(v) = [[0, -m d omega], [m d omega, 0]]       (so V_m(v) v = [-m d omega^2, m d omega v])
    F(v)   = [f_v v, f_omega omega]                  viscous friction [N, N.m]
    B      = (1/r) [[1, 1], [L, -L]]                 [1/m, 1]

``m`` mass, ``I`` inertia about the vertical axis through the axle midpoint, ``d`` distance of
the centre of mass ahead of the axle, ``r`` wheel radius, ``L`` half the track. ``B`` is
invertible (``det B = -2 L / r^2``), so any generalized force ``B tau`` can be produced.

:meth:`DynamicModel.from_plant` reads the FMU's declared start values (parameter defaults),
optionally overridden by the scenario's ``start_values`` (by FMU variable name); an interface
file's ``[parameters]`` table may rename them. Values are taken as SI (the project's FMUs
declare kg, kg.m2, m, N.s/m, N.m.s/rad).
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from orchestrate.checks import check_number
from orchestrate.errors import WmrCosimError

__all__ = ["ModelError", "DynamicModel", "MODEL_PARAMETERS", "check_parameters", "validate_parameters",
           "plant_parameters"]


def plant_parameters(plant, names: tuple[str, ...], overrides: Mapping[str, float] | None,
                     error: type[Exception], context: str) -> dict[str, float]:
    """``{name: value}`` of the plant's parameters: ``overrides`` (by FMU variable name) first,
    else the FMU's declared start value; an interface file's ``[parameters]`` table may rename
    them. One source of truth for every model-based controller. Raises ``error`` (one line)."""
    overrides = dict(overrides or {})
    renames = dict(getattr(getattr(plant, "interface", None), "parameters", {}) or {})
    values = {}
    for name in names:
        fmu_name = renames.get(name, name)
        if fmu_name in overrides:
            values[name] = overrides[fmu_name]
            continue
        try:
            values[name] = plant.start_value(fmu_name)
        except (RuntimeError, LookupError, ValueError) as exc:  # PlantError: absent or no start value
            raise error(f"{context}: {str(exc).splitlines()[0]}") from None
    return values


def check_parameters(values: Mapping[str, object], *, positive: tuple[str, ...], nonnegative: tuple[str, ...],
                     error: type[Exception], what: str) -> dict[str, float]:
    """Physical parameters checked: every value a finite real, the ``positive`` ones > 0, the
    ``nonnegative`` ones >= 0; else ``error`` (one line naming ``what`` and the parameter).

    Parameters
    ----------
    values : mapping
        Parameter name -> value, in the order they are checked.
    positive, nonnegative : tuple of str
        The names bounded below by 0 (strictly, or not).
    error : exception class
        Raised with the one-line message.
    what : str
        The kind of parameter in the message (``"motor parameter"``).

    Returns
    -------
    dict
        The values as ``float``, in the order given.
    """
    checked = {name: check_number(value, f"{what} {name}", error=error) for name, value in values.items()}
    for name in positive:
        if checked[name] <= 0:
            raise error(f"{what} {name} must be > 0, got {checked[name]!r}")
    for name in nonnegative:
        if checked[name] < 0:
            raise error(f"{what} {name} must be >= 0, got {checked[name]!r}")
    return checked


def validate_parameters(params, *, positive: tuple[str, ...], nonnegative: tuple[str, ...],
                        error: type[Exception], what: str) -> None:
    """Check a frozen dataclass of physical parameters (:func:`check_parameters` on its fields) and
    store them as ``float``."""
    checked = check_parameters({f.name: getattr(params, f.name) for f in fields(params)}, positive=positive,
                               nonnegative=nonnegative, error=error, what=what)
    for name, value in checked.items():
        object.__setattr__(params, name, value)

#: Parameter names of the model (= the RigidBody plant's parameter names).
MODEL_PARAMETERS: tuple[str, ...] = ("m", "I", "d", "r", "L", "f_v", "f_omega")


class ModelError(WmrCosimError, ValueError):
    """A dynamic-model parameter is missing, not a finite number, or out of range."""


@dataclass(frozen=True)
class DynamicModel:
    """``M v' + V_m(v) v + F(v) = B tau`` with the parameters of the RigidBody plant (SI units).

    m [kg] > 0, I [kg.m2] > 0, d [m], r [m] > 0, L [m] > 0, f_v [N.s/m] >= 0, f_omega [N.m.s/rad] >= 0.
    """

    m: float
    I: float  # noqa: E741 (the plant's name)
    d: float
    r: float
    L: float
    f_v: float
    f_omega: float

    def __post_init__(self) -> None:
        validate_parameters(self, positive=("m", "I", "r", "L"), nonnegative=("f_v", "f_omega"),
                            error=ModelError, what="model parameter")

    # -- construction ------------------------------------------------------------------
    @classmethod
    def from_plant(cls, plant, overrides: Mapping[str, float] | None = None) -> "DynamicModel":
        """The model of ``plant`` (an :class:`orchestrate.plant.adapter.Plant`): its declared start values.

        ``overrides`` maps FMU variable names (e.g. the scenario's ``start_values``) to values
        that replace the declared ones; entries that are not model parameters (pose start
        values, ...) are ignored. The FMU need not be initialized.
        """
        return cls(**plant_parameters(plant, MODEL_PARAMETERS, overrides, ModelError,
                                      "cannot build the dynamic model"))

    def with_overrides(self, **values: float) -> "DynamicModel":
        """A copy with some parameters replaced (e.g. ``m=10.8`` for a mismatch study)."""
        unknown = set(values) - set(MODEL_PARAMETERS)
        if unknown:
            raise ModelError(f"unknown model parameter(s) {', '.join(sorted(unknown))}; "
                             f"known: {', '.join(MODEL_PARAMETERS)}")
        return replace(self, **values)

    def as_dict(self) -> dict[str, float]:
        return {n: getattr(self, n) for n in MODEL_PARAMETERS}

    # -- the matrices ----------------------------------------------------------------------
    @property
    def mass_matrix(self) -> NDArray[np.float64]:
        """``M = diag(m, I)``."""
        return np.diag([self.m, self.I])

    @property
    def input_matrix(self) -> NDArray[np.float64]:
        """``B = (1/r) [[1, 1], [L, -L]]``: ``B tau = [force (N), torque (N.m)]``."""
        return np.array([[1.0, 1.0], [self.L, -self.L]]) / self.r

    def coriolis_matrix(self, velocity: ArrayLike) -> NDArray[np.float64]:
        """``V_m(v) = [[0, -m d omega], [m d omega, 0]]`` (skew-symmetric)."""
        c = self.m * self.d * float(np.asarray(velocity, dtype=float)[1])
        return np.array([[0.0, -c], [c, 0.0]])

    def coriolis(self, velocity: ArrayLike) -> NDArray[np.float64]:
        """``V_m(v) v = [-m d omega^2, m d omega v]`` [N, N.m] (numpy-friendly, last axis ``(v, omega)``)."""
        vel = np.asarray(velocity, dtype=float)
        v, om = vel[..., 0], vel[..., 1]
        md = self.m * self.d
        return np.stack([-md * om * om, md * om * v], axis=-1)

    def friction(self, velocity: ArrayLike) -> NDArray[np.float64]:
        """``F(v) = [f_v v, f_omega omega]`` [N, N.m]."""
        return np.asarray(velocity, dtype=float) * np.array([self.f_v, self.f_omega])

    def generalized_force(self, tau: ArrayLike) -> NDArray[np.float64]:
        """``B tau = [(tau_R + tau_L)/r, L (tau_R - tau_L)/r]`` [N, N.m]."""
        tau = np.asarray(tau, dtype=float)
        tr, tl = tau[..., 0], tau[..., 1]
        return np.stack([(tr + tl) / self.r, self.L * (tr - tl) / self.r], axis=-1)

    def torques(self, force: ArrayLike) -> NDArray[np.float64]:
        """``tau = B^-1 f``: ``tau_R, tau_L = (r/2) (f_1 +- f_2 / L)`` [N.m]."""
        f = np.asarray(force, dtype=float)
        f1, f2 = f[..., 0], f[..., 1] / self.L
        return np.stack([0.5 * self.r * (f1 + f2), 0.5 * self.r * (f1 - f2)], axis=-1)

    def acceleration(self, velocity: ArrayLike, tau: ArrayLike) -> NDArray[np.float64]:
        """``v' = M^-1 (B tau - V_m(v) v - F(v))`` [m/s2, rad/s2] (forward dynamics)."""
        rhs = self.generalized_force(tau) - self.coriolis(velocity) - self.friction(velocity)
        return rhs / np.array([self.m, self.I])
