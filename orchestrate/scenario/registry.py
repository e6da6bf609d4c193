"""The controller registry: which controller block a scenario's ``[controller]`` table names.

    block = make_controller({"type": "dixon", "k": 1.0}, setpoint=(0, 0, 0))

Model-based laws are imported when first made (``_lazy``), so ``wmr-cosim run`` with the
kinematic law does not pay for python-control; ``tests/scenario`` checks every entry resolves.
"""

from __future__ import annotations

import importlib
import warnings
from dataclasses import fields
from typing import Any, Callable

from orchestrate.controllers.baselines.common import BASELINES, make_baseline
from orchestrate.controllers.dixon.compiled import CompiledDixonRegulator
from orchestrate.controllers.dixon.gains import DixonGains
from orchestrate.controllers.dixon.regulator import DixonRegulator, aligned_phase
from orchestrate.controllers.sensors import SensedBlock, SensorConfig, SensorWarning, noise_warning
from orchestrate.errors import unknown_key_message
from orchestrate.scenario.scenario import Scenario, ScenarioError

__all__ = ["CONTROLLERS", "SAMPLED_DESIGNS", "make_controller", "controller_params", "with_sensors", "odometry_geometry"]


#: The keys of a ``dixon`` controller table besides ``type``: the gains of (13)-(17) and ``compiled``.
DIXON_KEYS = tuple(f.name for f in fields(DixonGains)) + ("compiled",)


def _dixon(params: dict[str, Any], setpoint, plant=None, start_values=None):
    """``compiled = true``: the same law as a C kernel (bit-identical, ~5x cheaper per step)."""
    unknown = sorted(set(params) - set(DIXON_KEYS))
    if unknown:
        raise ScenarioError(f"controller 'dixon': {unknown_key_message(unknown[0], DIXON_KEYS)}")
    params = dict(params)
    if params.pop("compiled", False):
        return CompiledDixonRegulator(DixonGains(**params), setpoint)
    return DixonRegulator(DixonGains(**params), setpoint)


def _lazy(module: str, factory: str) -> Callable:
    """``module.factory(params, setpoint, plant, start_values)``, imported on first use."""
    def make(params: dict[str, Any], setpoint, plant=None, start_values=None):
        return getattr(importlib.import_module(module), factory)(params, setpoint, plant, start_values)
    make.__name__ = factory
    return make


#: Controllers whose inner loop is designed for the sampling period: they get ``sample_time = step``
#: in sampled mode (a zero-order-hold design), none in continuous mode.
SAMPLED_DESIGNS = ("backstepping-current", "backstepping-voltage")


def _baseline(name: str) -> Callable:
    def factory(params: dict[str, Any], setpoint, plant=None, start_values=None):
        return make_baseline(name, setpoint, **params)
    return factory


#: Controller types a scenario's ``[controller] type`` can name -> factory(params, setpoint, plant, start_values).
CONTROLLERS: dict[str, Callable] = {
    "dixon": _dixon,
    "backstepping": _lazy("orchestrate.controllers.dynamic.backstepping", "make_backstepping"),
    "backstepping-current": _lazy("orchestrate.controllers.dynamic.cascade", "make_backstepping_current"),
    "backstepping-voltage": _lazy("orchestrate.controllers.dynamic.voltage_backstepping", "make_voltage_backstepping"),
    **{name: _baseline(name) for name in BASELINES},
}


def make_controller(spec: dict[str, Any], setpoint, plant=None, start_values: dict[str, float] | None = None) -> Any:
    """Build the controller block a scenario's ``[controller]`` table describes.

    ``plant`` lets a model-based controller read the plant's own parameters (one source of truth),
    with the scenario's ``start_values`` applied, so the controller's model matches the plant as run.
    """
    params = dict(spec)
    kind = params.pop("type", "dixon")
    if kind not in CONTROLLERS:
        raise ScenarioError(f"unknown controller type {kind!r}; known: {', '.join(CONTROLLERS)}")
    try:
        return CONTROLLERS[kind](params, setpoint, plant, start_values)
    except TypeError as exc:  # unknown gain name
        raise ScenarioError(f"controller {kind!r}: {exc}") from None


def controller_params(sc: Scenario) -> dict[str, Any]:
    """The scenario's ``[controller]`` table with ``phase0 = "aligned"`` resolved to the angle
    that points z_d(0) along z(0) (:func:`~orchestrate.controllers.dixon.regulator.aligned_phase`)."""
    spec = dict(sc.controller)
    if spec.get("type") in SAMPLED_DESIGNS and sc.mode == "sampled" and sc.engine == "python":
        spec.setdefault("sample_time", sc.sensors.get("controller_period", sc.step))
    if spec.get("phase0") != "aligned":
        return spec
    return spec | {"phase0": aligned_phase(sc.initial, sc.setpoint)}


#: The odometry's geometry: ``SensorConfig`` field -> the plant parameter that declares it
#: (``WMR.Plants.BaseClasses``: ``r`` wheel radius, ``L`` half the track).
_GEOMETRY = {"wheel_radius": "r", "half_axle": "L"}


def odometry_geometry(sc: Scenario, plant=None) -> dict[str, float]:
    """``{"wheel_radius", "half_axle"}`` [m] for the encoder odometry: the plant's declared parameters
    ``r`` and ``L`` (with the scenario's ``start_values``) when it has them, else the ``[sensors]`` keys,
    else the sensor's defaults (the project's robot). A ``[sensors]`` value that contradicts the plant's
    parameter is refused (one source of truth: set the plant's through ``start_values``)."""
    out = {}
    renames = dict(getattr(getattr(plant, "interface", None), "parameters", {}) or {})
    for key, param in _GEOMETRY.items():
        name = renames.get(param, param)
        declared = None
        if plant is not None:
            try:
                declared = float(sc.start_values.get(name, plant.start_value(name)))
            except (RuntimeError, LookupError, ValueError, TypeError):   # PlantError: no such parameter
                declared = None
        given = sc.sensors.get(key)
        if declared is not None and given is not None and float(given) != declared:
            raise ScenarioError(f"[sensors] {key} = {given:g} contradicts the plant's parameter {name} = "
                                f"{declared:g}: set it through start_values instead")
        if declared is not None:
            out[key] = declared
        elif given is not None:
            out[key] = float(given)
    return out


def with_sensors(controller: Any, sc: Scenario, plant=None) -> Any:
    """``controller`` behind the scenario's sensor (:class:`~orchestrate.controllers.sensors.SensedBlock`),
    or ``controller`` itself when ``[sensors]`` asks for nothing. Warns (:class:`SensorWarning`) when the
    noise is comparable to the law's ``delta_min`` (:func:`~orchestrate.controllers.sensors.noise_warning`)."""
    cfg = sc.sensor_config()
    if cfg is None:
        return controller
    if cfg.encoder_ticks is not None:
        cfg = SensorConfig(**(cfg.as_dict() | {"noise": cfg.noise} | odometry_geometry(sc, plant)))
    block = SensedBlock(controller, cfg, sc.step)
    gains = getattr(controller, "gains", None)
    delta_min = getattr(gains, "delta_min", None)        # the laws with the floor of Remark 4
    period = cfg.controller_period if cfg.controller_period is not None else sc.step
    message = noise_warning(cfg, delta_min, float(getattr(gains, "k", 1.0)), period)
    if message is not None:
        warnings.warn(message, SensorWarning, stacklevel=2)
    return block
