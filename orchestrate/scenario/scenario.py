"""Scenarios: what one run is (plant, controller and gains, poses, timing, output), as TOML.

    sc = load_scenario("scenarios/default.toml")     # or default_scenario()
    sc = sc.with_overrides(k=3.0, stop_time=60.0)

A scenario file holds only what differs from :func:`default_scenario`::

    plant = "Kinematic_ME3.fmu"        # FMU path; relative: to the file, then the project's fmus/
    initial = [-1.0, -1.0, 0.0]        # x [m], y [m], theta [rad]
    setpoint = [0.0, 0.0, 0.0]
    stop_time = 20.0                   # s
    step = 0.01                        # communication step h [s]
    mode = "sampled"                   # sampled | continuous
    [controller]
    type = "dixon"
    k = 2.0
    alpha0 = 1.0
    alpha1 = 0.5

Every run writes the scenario it ran beside its results (``scenario.toml``).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import asdict, dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

from orchestrate.errors import WmrCosimError

__all__ = ["ScenarioError", "ScenarioTypeError", "Scenario", "load_scenario", "default_scenario", "PROJECT_FMU_DIR"]

#: The project's FMU folder (``fmus/`` at the repository root).
PROJECT_FMU_DIR = Path(__file__).resolve().parents[2] / "fmus"


class ScenarioError(WmrCosimError, ValueError):
    """A scenario file or option is malformed."""


class ScenarioTypeError(ScenarioError, TypeError):
    """A scenario value of a type TOML cannot hold (when writing the scenario)."""


@dataclass(frozen=True)
class Scenario:
    """One closed-loop run; units SI (m, rad, s)."""

    plant: str = "Kinematic_ME3.fmu"
    interface: str | None = None
    initial: tuple[float, float, float] = (-1.0, -1.0, 0.0)
    setpoint: tuple[float, float, float] = (0.0, 0.0, 0.0)
    stop_time: float = 30.0
    step: float = 0.01
    mode: str = "sampled"
    integrator: str = "rk4"
    engine: str = "python"
    loop: str = "auto"
    out: str = "results/default"
    animate: bool = False
    controller: dict[str, Any] = field(default_factory=lambda: {"type": "dixon"})
    start_values: dict[str, float] = field(default_factory=dict)
    base_dir: str = "."

    def with_overrides(self, **kw: Any) -> "Scenario":
        """A copy with top-level fields and controller parameters (``k=...``) replaced; ``None`` values are ignored."""
        top = {k: v for k, v in kw.items() if v is not None and k in _TOP_FIELDS}
        ctrl = {k: v for k, v in kw.items() if v is not None and k not in _TOP_FIELDS}
        out = replace(self, **top, controller=self.controller | ctrl)
        out.validate()
        return out

    def validate(self) -> None:
        for name in ("initial", "setpoint"):
            pose = getattr(self, name)
            if len(pose) != 3 or not all(isinstance(p, (int, float)) and math.isfinite(p) for p in pose):
                raise ScenarioError(f"scenario '{name}' must be three finite numbers [x, y, theta], got {list(pose)}")
        for name in ("stop_time", "step"):
            val = getattr(self, name)
            if not isinstance(val, (int, float)) or not math.isfinite(val) or val <= 0:
                raise ScenarioError(f"scenario '{name}' must be a positive number of seconds, got {val!r}")
        if self.step > self.stop_time:
            raise ScenarioError(f"scenario step {self.step} s exceeds stop_time {self.stop_time} s")
        if self.engine not in ("python", "compiled"):
            raise ScenarioError(f"scenario 'engine' must be python or compiled, got {self.engine!r}")
        if self.loop not in ("auto", "python", "native"):
            raise ScenarioError(f"scenario 'loop' must be auto, python or native, got {self.loop!r}")
        if self.mode not in ("sampled", "continuous"):
            raise ScenarioError(f"scenario 'mode' must be sampled or continuous, got {self.mode!r}")
        if not isinstance(self.controller, dict) or not isinstance(self.controller.get("type", "dixon"), str):
            raise ScenarioError("scenario [controller] must be a table with a string 'type'")

    def plant_path(self) -> Path:
        """Resolve :attr:`plant`: as given, then relative to the scenario's folder, then in the project's fmus/."""
        p = Path(self.plant)
        for cand in (p, Path(self.base_dir) / p, PROJECT_FMU_DIR / p):
            if cand.is_file():
                return cand
        return p if p.is_absolute() or p.parent != Path(".") else PROJECT_FMU_DIR / p

    def to_toml(self) -> str:
        """The scenario as TOML (what :func:`load_scenario` reads back)."""
        d = asdict(self)
        d.pop("base_dir")
        lines = ["# scenario written by wmr-cosim; `wmr-cosim run scenario.toml` repeats the run"]
        tables = {k: d.pop(k) for k in ("controller", "start_values")}
        lines += [f"{k} = {_toml_value(v)}" for k, v in d.items() if v is not None]
        for name, table in tables.items():
            lines.append(f"\n[{name}]")
            lines += [f"{_toml_key(k)} = {_toml_value(v)}" for k, v in table.items()]
        return "\n".join(lines) + "\n"


_TOP_FIELDS = {f for f in Scenario.__dataclass_fields__ if f != "controller"}


def _toml_key(k: str) -> str:
    return k if k.replace("_", "").isalnum() else '"' + k.replace('"', '\\"') + '"'


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(float(v)) if isinstance(v, float) else str(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise ScenarioTypeError(f"cannot write {type(v).__name__} to TOML")


def _from_dict(data: dict[str, Any], where: str, base_dir: str) -> Scenario:
    unknown = set(data) - (set(Scenario.__dataclass_fields__) - {"base_dir"})
    if unknown:
        raise ScenarioError(f"{where}: unknown key(s) {', '.join(sorted(unknown))}; "
                            f"known: {', '.join(sorted(set(Scenario.__dataclass_fields__) - {'base_dir'}))}")
    kw = dict(data)
    for pose in ("initial", "setpoint"):
        if pose in kw:
            if not isinstance(kw[pose], list):
                raise ScenarioError(f"{where}: '{pose}' must be a list [x, y, theta], got {kw[pose]!r}")
            kw[pose] = tuple(kw[pose])
    base = Scenario()
    if "controller" in kw:
        if not isinstance(kw["controller"], dict):
            raise ScenarioError(f"{where}: 'controller' must be a table")
        kw["controller"] = base.controller | kw["controller"]
    for key in ("plant", "interface", "mode", "integrator", "engine", "loop", "out"):
        if key in kw and not isinstance(kw[key], str):
            raise ScenarioError(f"{where}: '{key}' must be a string, got {kw[key]!r}")
    sc = replace(base, **kw, base_dir=base_dir)
    try:
        sc.validate()
    except ScenarioError as exc:
        raise ScenarioError(f"{where}: {exc}") from None
    return sc


def load_scenario(path: str | Path) -> Scenario:
    """Read a scenario TOML file; a missing or malformed file raises :class:`ScenarioError` (one line)."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise ScenarioError(f"scenario file not found: {path}") from None
    except (IsADirectoryError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"cannot read scenario {path}: {exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"malformed scenario {path}: {exc}") from None
    return _from_dict(data, str(path), str(path.resolve().parent))


def default_scenario() -> Scenario:
    """The shipped default scenario (``orchestrate/scenario/data/default_scenario.toml``)."""
    text = resources.files("orchestrate.scenario").joinpath("data/default_scenario.toml").read_text()
    return _from_dict(tomllib.loads(text), "default scenario", ".")
