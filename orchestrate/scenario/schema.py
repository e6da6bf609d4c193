"""The scenario schema: every key a scenario may hold, its type and its range.

    check_top_level({"stop_tme": 3.0}, "run.toml")
    # ScenarioError: run.toml: unknown key 'stop_tme' (did you mean 'stop_time'?)

One table, :data:`TOP_LEVEL`, names each top-level key with the rule its value must satisfy;
:func:`check_top_level` applies it to a parsed TOML table (unknown keys are refused with the
closest known key), and :class:`~orchestrate.scenario.scenario.Scenario` applies the same rules
to its fields, so a scenario built by a script and one read from a file are checked alike.

Types are strict: a boolean is not a number (TOML's ``true`` is not ``1``), a number is not a
boolean, a string is not a number. Ranges: times are positive and finite; the run may record at
most :data:`MAX_ROWS` rows (``stop_time / step``), so an absurdly small step is refused before
anything is allocated; a file is read only up to :data:`MAX_SCENARIO_BYTES`.

The ``[controller]`` table is checked for types here (``type`` a string, ``compiled``,
``emf_feedforward`` and ``anti_windup`` booleans, ``phase0`` a number or ``"aligned"``, ``ka`` and ``ki``
numbers or lists of numbers, ``model`` a table of numbers,
every other value a finite number); which gain names a controller type knows is its own
business (:func:`orchestrate.scenario.registry.make_controller` refuses an unknown one, again with
the closest known name).

The ``[limits]`` table (``v_max`` [m/s], ``omega_max`` [rad/s], positive; defaults
:data:`DEFAULT_LIMITS`) names what the robot can do: a run whose peak command exceeds a limit is
warned about and ``summary.json`` sets the peaks against them (:func:`command_limits`).
"""

from __future__ import annotations

import math
from typing import Any, Callable, Mapping

from orchestrate.checks import is_number as _is_real
from orchestrate.controllers.sensors import SensorConfig, SensorError
from orchestrate.cosim.integrators import SOLVERS
from orchestrate.errors import WmrCosimError, unknown_key_message

__all__ = ["ScenarioError", "ScenarioTypeError", "MAX_SCENARIO_BYTES", "MAX_ROWS", "MAX_NAME_BYTES", "TOP_LEVEL",
           "SENSOR_KEYS", "LIMIT_KEYS", "DEFAULT_LIMITS", "command_limits", "is_number", "check_top_level", "check_controller", "check_sensors", "check_value"]

#: A scenario file larger than this is refused before it is parsed (a scenario is a few hundred bytes).
MAX_SCENARIO_BYTES = 1 << 20
#: Most rows a run may record (``stop_time / step + 1``). The CLI streams the rows to disk, so memory
#: does not bound a run; this refuses a step that describes no run one could wait for (1e12 rows at
#: ~1 us per step is ~12 days), such as ``step = 1e-300``, before anything is allocated.
MAX_ROWS = 10**12
#: Longest file or folder name (one path component, in bytes) of the file systems Linux uses (NAME_MAX).
MAX_NAME_BYTES = 255

_CHOICES = {
    "mode": ("sampled", "continuous"),
    "solver": SOLVERS,
    "engine": ("python", "compiled"),
    "loop": ("auto", "python", "native"),
}


class ScenarioError(WmrCosimError, ValueError):
    """A scenario file or option is malformed."""


class ScenarioTypeError(ScenarioError, TypeError):
    """A scenario value of the wrong type (a boolean where a number belongs, a string for a pose, ...)."""


def is_number(v: Any) -> bool:
    """``v`` is a finite int or float and not a boolean (``True`` is an ``int`` in Python, not in a scenario)."""
    return _is_real(v) and math.isfinite(v)


def _shown(v: Any) -> str:
    text = repr(v)
    return text if len(text) <= 60 else text[:57] + "..."


def _type_error(name: str, what: str, v: Any) -> ScenarioTypeError:
    return ScenarioTypeError(f"'{name}' must be {what}, got {_shown(v)}")


def _positive_seconds(name: str, v: Any) -> Any:
    if not is_number(v):
        raise _type_error(name, "a positive number of seconds", v)
    if v <= 0:
        raise ScenarioError(f"'{name}' must be a positive number of seconds, got {v!r}")
    return v


def _pose(name: str, v: Any) -> Any:
    if not isinstance(v, (list, tuple)) or len(v) != 3 or not all(is_number(p) for p in v):
        raise _type_error(name, "three finite numbers [x, y, theta]", v)
    return tuple(v)


def _path(name: str, v: Any) -> Any:
    if not isinstance(v, str):
        raise _type_error(name, "a path (a string)", v)
    if not v.strip():
        raise ScenarioError(f"'{name}' is an empty path")
    if "\x00" in v:
        raise ScenarioError(f"'{name}' has a NUL character")
    long = next((part for part in v.replace("\\", "/").split("/") if len(part.encode("utf-8", "replace")) > MAX_NAME_BYTES), None)
    if long is not None:
        raise ScenarioError(f"'{name}' has a file name of {len(long.encode('utf-8', 'replace'))} bytes "
                            f"(at most {MAX_NAME_BYTES}): {long[:40]}...")
    return v


def _optional_path(name: str, v: Any) -> Any:
    return None if v is None else _path(name, v)


def _choice(name: str, v: Any) -> Any:
    options = _CHOICES[name]
    if not isinstance(v, str) or v not in options:
        raise ScenarioError(f"'{name}' must be {' or '.join(options)}, got {_shown(v)}")
    return v


def _optional_choice(name: str, v: Any) -> Any:
    return None if v is None else _choice(name, v)


def _tolerance(name: str, v: Any) -> Any:
    if v is None:
        return None
    if not is_number(v):
        raise _type_error(name, "a number in (0, 1)", v)
    if not 0 < v < 1:
        raise ScenarioError(f"'{name}' must be a number in (0, 1), got {v!r}")
    return float(v)


def _boolean(name: str, v: Any) -> Any:
    if not isinstance(v, bool):
        raise _type_error(name, "true or false", v)
    return v


def _start_values(name: str, v: Any) -> Any:
    if not isinstance(v, Mapping):
        raise _type_error(name, "a table of FMU variable names and numbers ([start_values] x = 1.0)", v)
    for key, value in v.items():
        if not is_number(value):
            raise _type_error(f"{name}.{key}", "a finite number (the variable's start value)", value)
    return dict(v)


def _controller(name: str, v: Any) -> Any:
    if not isinstance(v, Mapping):
        raise _type_error(name, "a table ([controller] type = \"dixon\" ...)", v)
    check_controller(v)
    return dict(v)


#: Keys of the ``[sensors]`` table (:class:`~orchestrate.controllers.sensors.SensorConfig`'s fields).
SENSOR_KEYS = ("noise", "encoder_ticks", "delay", "controller_period", "seed", "wheel_radius", "half_axle")


def check_sensors(table: Mapping[str, Any]) -> SensorConfig:
    """The :class:`~orchestrate.controllers.sensors.SensorConfig` a ``[sensors]`` table describes.

    ``noise = [SIGMA_POS, SIGMA_HEADING]`` (m, rad, >= 0), ``encoder_ticks`` (a positive integer),
    ``delay`` and ``controller_period`` (s; whole numbers of steps, checked by the run), ``seed``
    (a non-negative integer), ``wheel_radius`` and ``half_axle`` (m, positive); unknown keys are
    refused with the closest known one, booleans are not numbers.
    """
    for key, value in table.items():
        name = f"sensors.{key}"
        if key not in SENSOR_KEYS:
            raise ScenarioError(f"[sensors]: {unknown_key_message(key, SENSOR_KEYS)}")
        if key == "noise":
            if not isinstance(value, (list, tuple)) or len(value) != 2 or not all(is_number(x) for x in value):
                raise _type_error(name, "two finite numbers [SIGMA_POS, SIGMA_HEADING] (m, rad)", value)
        elif key in ("encoder_ticks", "seed"):
            if isinstance(value, bool) or not isinstance(value, int):
                raise _type_error(name, "a whole number", value)
        elif not is_number(value):
            raise _type_error(name, "a finite number", value)
    try:
        return SensorConfig(**{k: tuple(v) if k == "noise" else v for k, v in table.items()})
    except SensorError as exc:
        raise ScenarioError(str(exc).replace("sensor ", "sensors.", 1)) from None


def _sensors(name: str, v: Any) -> Any:
    if not isinstance(v, Mapping):
        raise _type_error(name, "a table ([sensors] noise = [0.001, 0.001] ...)", v)
    check_sensors(v)
    return {k: list(x) if isinstance(x, tuple) else x for k, x in v.items()}


#: Keys of the ``[record]`` table.
RECORD_KEYS = ("names",)


def _record(name: str, v: Any) -> Any:
    """``[record] names = ["wheelR.w", ...]``: plant variables recorded beside the roles (checked against the
    FMU when the run opens it: :func:`orchestrate.plant.record.recording_interface`)."""
    if not isinstance(v, Mapping):
        raise _type_error(name, 'a table ([record] names = ["wheelR.w"])', v)
    for key in v:
        if key not in RECORD_KEYS:
            raise ScenarioError(f"[record]: {unknown_key_message(key, RECORD_KEYS)}")
    names = v.get("names", [])
    if not isinstance(names, (list, tuple)) or not all(isinstance(n, str) and n.strip() for n in names):
        raise _type_error(f"{name}.names", "a list of FMU variable names", names)
    return {"names": list(names)} if names else {}
#: Keys of the ``[limits]`` table: the largest forward speed [m/s] and turn rate [rad/s] the robot can take.
LIMIT_KEYS = ("v_max", "omega_max")

#: Command limits of a scenario that names none: a small differential-drive robot (Pioneer 3-DX class,
#: wheels of ~0.1 m radius). Its top speed is ~1.2 m/s and ~5 rad/s on the spot, and
#: both cannot be had at once (the wheel speeds ``(v +- omega L/2)/r`` share one motor limit), so
#: 1 m/s and 3 rad/s are what such a robot gives while it also does the other. A run whose peak
#: command exceeds them asks for a robot this class is not; it is a warning, not a clip (the law's
#: guarantee holds only for the commands it computes).
DEFAULT_LIMITS = {"v_max": 1.0, "omega_max": 3.0}


def command_limits(table: Mapping[str, Any]) -> dict[str, float]:
    """The ``[limits]`` table checked and completed by :data:`DEFAULT_LIMITS`.

    Parameters
    ----------
    table : mapping
        ``v_max`` [m/s] and/or ``omega_max`` [rad/s], positive finite numbers; a key left out takes
        its default.

    Returns
    -------
    dict
        ``{"v_max": ..., "omega_max": ...}`` as floats.

    Raises
    ------
    ScenarioError
        An unknown key (with the closest known one), a value that is not a positive finite number.
    """
    if not isinstance(table, Mapping):
        raise _type_error("limits", "a table ([limits] v_max = 1.0  omega_max = 3.0)", table)
    for key, value in table.items():
        if key not in LIMIT_KEYS:
            raise ScenarioError(f"[limits]: {unknown_key_message(key, LIMIT_KEYS)}")
        if not is_number(value):
            raise _type_error(f"limits.{key}", "a positive finite number", value)
        if value <= 0:
            raise ScenarioError(f"'limits.{key}' must be a positive number, got {value!r}")
    return {k: float(table.get(k, d)) for k, d in DEFAULT_LIMITS.items()}


def _limits(name: str, v: Any) -> Any:
    command_limits(v)
    return dict(v)


#: Top-level scenario keys -> rule ``(name, value) -> value`` (raises :class:`ScenarioError`).
TOP_LEVEL: dict[str, Callable[[str, Any], Any]] = {
    "plant": _path,
    "interface": _optional_path,
    "initial": _pose,
    "setpoint": _pose,
    "stop_time": _positive_seconds,
    "step": _positive_seconds,
    "mode": _choice,
    "solver": _optional_choice,
    "relative_tolerance": _tolerance,
    "engine": _choice,
    "loop": _choice,
    "out": _path,
    "animate": _boolean,
    "controller": _controller,
    "start_values": _start_values,
    "sensors": _sensors,
    "record": _record,
    "limits": _limits,
}


def check_value(name: str, value: Any) -> Any:
    """``value`` checked by the rule of the top-level key ``name`` (poses become tuples)."""
    return TOP_LEVEL[name](name, value)


def check_rows(stop_time: float, step: float) -> None:
    """Refuse a step larger than the run or a run of more than :data:`MAX_ROWS` rows."""
    if step > stop_time:
        raise ScenarioError(f"step {step} s exceeds stop_time {stop_time} s")
    rows = stop_time / step + 1
    if rows > MAX_ROWS:
        raise ScenarioError(f"stop_time / step = {stop_time:g} / {step:g} s asks for {rows:.3g} rows "
                            f"(at most {MAX_ROWS:g}): a larger step or a shorter run")


def check_top_level(data: Mapping[str, Any], where: str) -> dict[str, Any]:
    """The top-level table ``data`` of a scenario file with every key checked (poses as tuples).

    Parameters
    ----------
    data : mapping
        The parsed TOML table.
    where : str
        What to name in a message (the file).

    Returns
    -------
    dict
        The same keys, each value checked by its rule in :data:`TOP_LEVEL`.

    Raises
    ------
    ScenarioError
        ``<where>: <cause>`` for an unknown key (with the closest known key), a wrong type or a
        value out of range.
    """
    out = {}
    if "integrator" in data:       # the key's former name (rk4 or dop853)
        if "solver" in data:
            raise ScenarioError(f"{where}: 'integrator' is the former name of 'solver': give one of them")
        data = {("solver" if k == "integrator" else k): v for k, v in data.items()}
    for key, value in data.items():
        if key not in TOP_LEVEL:
            raise ScenarioError(f"{where}: {unknown_key_message(key, TOP_LEVEL)}")
        try:
            out[key] = check_value(key, value)
        except ScenarioError as exc:
            raise type(exc)(f"{where}: {exc}") from None
    return out


def check_controller(table: Mapping[str, Any]) -> None:
    """Check the types of a ``[controller]`` table's values (see the module docstring)."""
    for key, value in table.items():
        name = f"controller.{key}"
        if key == "type":
            if not isinstance(value, str) or not value:
                raise _type_error(name, "a controller name (a string)", value)
        elif key in ("compiled", "emf_feedforward", "anti_windup"):
            _boolean(name, value)
        elif key == "phase0":
            if not (is_number(value) or value == "aligned"):
                raise _type_error(name, "a finite angle in rad or \"aligned\"", value)
        elif key in ("ka", "ki"):
            if not (is_number(value) or isinstance(value, (list, tuple)) and value and all(is_number(x) for x in value)):
                raise _type_error(name, "finite numbers ([KA1, KA2])", value)
        elif key == "model":
            if not isinstance(value, Mapping) or not all(is_number(x) for x in value.values()):
                raise _type_error(name, "a table of model parameters and finite numbers", value)
        elif not is_number(value):
            raise _type_error(name, "a finite number", value)
