"""Scenarios: what one run is (plant, controller and gains, poses, timing, output), as TOML.

    sc = load_scenario("scenarios/default.toml")     # or default_scenario()
    sc = sc.with_overrides(k=3.0, stop_time=60.0)

A scenario file holds only what differs from :func:`default_scenario`::

    plant = "Kinematic_ME3.fmu"        # FMU path; relative: to the file, then the project's fmus/
    # interface = "MyRobot.toml"       # relative: to the file
    # out = "results/mine"             # relative: to the file
    initial = [-1.0, -1.0, 0.0]        # x [m], y [m], theta [rad]
    setpoint = [0.0, 0.0, 0.0]
    stop_time = 20.0                   # s
    step = 0.01                        # communication step h [s]
    mode = "sampled"                   # sampled | continuous
    solver = "cvode"                   # ME plant in sampled mode: cvode (default) | dop853 | rk4 | euler
    relative_tolerance = 1e-8          # of cvode/dop853 and a CS FMU's own integrator (default: the FMU's)
    [sensors]                          # optional: what the controller sees (orchestrate.controllers.sensors)
    noise = [0.001, 0.001]             # sigma_pos [m], sigma_heading [rad]
    seed = 1
    [record]                           # optional: plant variables recorded beside the roles (FMU units)
    names = ["wheelR.w"]
    [limits]                           # optional: what the robot can do; a peak above is warned about
    v_max = 1.0                        # m/s
    omega_max = 3.0                    # rad/s
    [controller]
    type = "dixon"
    k = 2.0
    alpha0 = 1.0
    alpha1 = 0.5

**One rule for paths**: a relative ``plant``, ``interface`` or ``out`` in a file is relative to
the file's folder (a bare FMU name not found there is looked up in the project's ``fmus/``); the
default scenario, which has no file, is relative to the current folder. Every value is checked
by the schema of :mod:`orchestrate.scenario.schema` (types, ranges, unknown keys).

Every run writes the scenario it ran beside its results (``scenario.toml``, by :mod:`tomli_w`)
with absolute ``plant`` and ``interface`` paths and ``out = "."`` (the folder it is in), so
``wmr-cosim run results/x/scenario.toml`` repeats the run from any folder.
"""

from __future__ import annotations

import tomllib
from dataclasses import asdict, dataclass, field, fields, replace
from importlib import resources
from pathlib import Path
from collections.abc import Mapping
from typing import Any

import tomli_w

from orchestrate.controllers.sensors import SensorConfig, SensorError
from orchestrate.scenario.schema import (MAX_SCENARIO_BYTES, ScenarioError, ScenarioTypeError, check_rows,
                                         check_sensors, check_top_level, check_value, command_limits)
from orchestrate.textfile import read_text_file

__all__ = ["ScenarioError", "ScenarioTypeError", "Scenario", "load_scenario", "default_scenario", "PROJECT_FMU_DIR",
           "as_scenario"]

#: The project's FMU folder (``fmus/`` at the repository root).
PROJECT_FMU_DIR = Path(__file__).resolve().parents[2] / "fmus"


@dataclass(frozen=True)
class Scenario:
    """One closed-loop run; units SI (m, rad, s).

    ``base_dir`` is the folder relative paths (``plant``, ``interface``, ``out``) are relative to:
    the scenario file's folder, ``"."`` (the current folder) for the default scenario.

    Attributes
    ----------
    plant : str
        The plant FMU (relative to ``base_dir``, then the project's ``fmus/``).
    interface : str or None
        An interface TOML file (None: the plant's own variable names).
    initial, setpoint : tuple of float
        ``(x, y, theta)`` [m, m, rad].
    stop_time, step : float
        The run's end and communication step [s].
    mode : str
        ``"sampled"`` or ``"continuous"``.
    solver : str or None
        The Model Exchange integrator (None: the default, cvode).
    relative_tolerance : float or None
        Its tolerance (None: the FMU's default experiment's).
    engine : str
        ``"python"`` or ``"compiled"`` (the Modelica closed loop).
    loop : str
        ``"auto"``, ``"python"`` or ``"native"``.
    out : str
        The output folder.
    animate : bool
        Also write ``animation.gif``.
    controller : dict
        The ``[controller]`` table: ``type`` and its parameters.
    start_values : dict
        FMU start values by variable name.
    sensors : dict
        The ``[sensors]`` table (noise, delay, encoder, controller period, seed).
    record : dict
        The ``[record]`` table: ``names`` of plant variables recorded beside the roles.
    limits : dict
        The ``[limits]`` table: ``v_max`` [m/s], ``omega_max`` [rad/s] (defaults filled by
        :meth:`command_limits`).
    base_dir : str
        The folder relative paths are relative to.
    """

    plant: str = "Kinematic_ME3.fmu"
    interface: str | None = None
    initial: tuple[float, float, float] = (-1.0, -1.0, 1.5707963267948966)
    setpoint: tuple[float, float, float] = (0.0, 0.0, 0.0)
    stop_time: float = 30.0
    step: float = 0.01
    mode: str = "sampled"
    solver: str | None = None
    relative_tolerance: float | None = None
    engine: str = "python"
    loop: str = "auto"
    out: str = "results/default"
    animate: bool = False
    controller: dict[str, Any] = field(default_factory=lambda: {"type": "dixon"})
    start_values: dict[str, float] = field(default_factory=dict)
    sensors: dict[str, Any] = field(default_factory=dict)
    record: dict[str, Any] = field(default_factory=dict)
    limits: dict[str, float] = field(default_factory=dict)
    base_dir: str = "."

    def with_overrides(self, **kw: Any) -> "Scenario":
        """A copy with top-level fields and controller parameters (``k=...``, or ``controller={"k": ...}``)
        replaced; ``None`` values are ignored.

        The solver and its tolerance belong to the plant and mode they were chosen for: a new ``plant``,
        or ``mode = "continuous"``, without a ``solver`` of its own goes back to the default solver (the
        shipped default scenario's fixed-step rk4 is its kinematic plant's; another plant gets cvode).

        Parameters
        ----------
        **kw
            Fields of the scenario, ``controller={...}`` (entries of its table), or controller
            parameters by name.

        Returns
        -------
        Scenario
            The new scenario, checked.
        """
        table = kw.pop("controller", None)          # controller={...}: the [controller] table's entries
        if table is not None and not isinstance(table, Mapping):
            raise ScenarioTypeError(f"with_overrides(controller=...) takes a table of controller parameters, got {table!r}")
        top = {k: v for k, v in kw.items() if v is not None and k in _TOP_FIELDS}
        ctrl = {k: v for k, v in (dict(table or {}) | kw).items() if v is not None and k not in _TOP_FIELDS}
        new_plant = "plant" in top and top["plant"] != self.plant
        new_mode = self.mode != "continuous" and top.get("mode") == "continuous"
        if (new_plant or new_mode) and "solver" not in top:
            top["solver"] = None
            top.setdefault("relative_tolerance", None if new_plant else self.relative_tolerance)
        out = replace(self, **top, controller=self.controller | ctrl)
        out.validate()
        return out

    def validate(self) -> None:
        """Check every field by the schema (:data:`orchestrate.scenario.schema.TOP_LEVEL`); raise :class:`ScenarioError`."""
        for f in fields(self):
            if f.name != "base_dir":
                try:
                    check_value(f.name, getattr(self, f.name))
                except ScenarioError as exc:
                    raise type(exc)(f"scenario {exc}") from None
        check_rows(self.stop_time, self.step)
        if self.mode == "continuous" and self.solver not in (None, "dop853"):
            raise ScenarioError(f"scenario mode = continuous integrates the joint state of plant and controller "
                                f"with dop853, not solver = {self.solver!r}: leave solver out or use mode = sampled")
        self.sensor_config()
        if self.record_names and self.engine != "python":
            raise ScenarioError("scenario [record] needs engine = python: the compiled closed loop records its own "
                                "signals only")

    @property
    def record_names(self) -> tuple[str, ...]:
        """The ``[record]`` table's ``names``: plant variables recorded beside the roles."""
        return tuple(self.record.get("names", ()))

    def command_limits(self) -> dict[str, float]:
        """The ``[limits]`` table completed by the defaults (:data:`orchestrate.scenario.schema.DEFAULT_LIMITS`).

        Returns
        -------
        dict
            ``{"v_max": ..., "omega_max": ...}`` [m/s, rad/s].
        """
        return command_limits(self.limits)

    def sensor_config(self) -> SensorConfig | None:
        """The ``[sensors]`` table as a :class:`~orchestrate.controllers.sensors.SensorConfig`, or None when
        it asks for nothing; :class:`ScenarioError` if it does not fit the run (delay or controller period
        not a whole number of steps, continuous mode, the compiled engine).

        Returns
        -------
        SensorConfig or None
        """
        cfg = check_sensors(self.sensors)
        if not cfg.active:
            return None
        try:
            cfg.sample_counts(self.step)
        except SensorError as exc:
            raise ScenarioError(f"scenario {str(exc).replace('sensor ', 'sensors.', 1)}") from None
        if self.mode != "sampled":
            raise ScenarioError(f"scenario [sensors] needs mode = sampled (a sensor samples the pose at the "
                                f"communication step), not {self.mode!r}")
        if self.engine != "python":
            raise ScenarioError("scenario [sensors] needs engine = python: the compiled closed loop has its "
                                "regulator inside the FMU, with no sensor between")
        return cfg

    def _resolve(self, path: str) -> Path:
        p = Path(path).expanduser()
        return p if p.is_absolute() else Path(self.base_dir) / p

    def plant_path(self) -> Path:
        """Resolve :attr:`plant`: relative to :attr:`base_dir`, else (a name not found there) in the project's fmus/.

        Returns
        -------
        Path
        """
        p = self._resolve(self.plant)
        if p.is_file() or Path(self.plant).is_absolute():
            return p
        project = PROJECT_FMU_DIR / self.plant
        return project if project.is_file() or Path(self.plant).parent == Path(".") else p

    def interface_path(self) -> Path | None:
        """:attr:`interface` relative to :attr:`base_dir` (``None``: the plant's default names).

        Returns
        -------
        Path or None
        """
        return None if self.interface is None else self._resolve(self.interface)

    def out_path(self) -> Path:
        """:attr:`out` relative to :attr:`base_dir`: the folder the run writes into.

        Returns
        -------
        Path
        """
        return self._resolve(self.out)

    def to_toml(self) -> str:
        """The scenario as TOML (what :func:`load_scenario` reads back), written by :mod:`tomli_w`.

        ``plant`` and ``interface`` are written as absolute paths and ``out`` as ``"."`` (the
        folder the file is written to), so the written file repeats the run from any folder.

        Returns
        -------
        str
            The TOML text.
        """
        d = asdict(self)
        d.pop("base_dir")
        if not d["sensors"]:
            d.pop("sensors")      # no sensor: the file a run writes stays what it was before sensors existed
        if not d["record"]:
            d.pop("record")       # likewise without recorded variables
        if not d["limits"]:
            d.pop("limits")       # the default limits: likewise
        d["plant"] = str(self.plant_path().resolve())
        if self.interface is not None:
            d["interface"] = str(self.interface_path().resolve())
        d["out"] = "."
        d = {k: list(v) if isinstance(v, tuple) else v for k, v in d.items() if v is not None}
        try:
            text = tomli_w.dumps(d)
        except (TypeError, ValueError) as exc:
            raise ScenarioTypeError(f"scenario cannot be written as TOML: {exc}") from None
        return "# scenario written by wmr-cosim; `wmr-cosim run scenario.toml` repeats the run\n" + text


_TOP_FIELDS = {f for f in Scenario.__dataclass_fields__ if f != "controller"}


def _from_dict(data: dict[str, Any], where: str, base_dir: str) -> Scenario:
    kw = check_top_level(data, where)
    base = Scenario()
    if "controller" in kw:
        kw["controller"] = base.controller | kw["controller"]
    sc = replace(base, **kw, base_dir=base_dir)
    try:
        sc.validate()
    except ScenarioError as exc:
        raise type(exc)(f"{where}: {exc}") from None
    return sc


def load_scenario(path: str | Path) -> Scenario:
    """Read a scenario TOML file; a missing or malformed file raises :class:`ScenarioError` (one line).

    Parameters
    ----------
    path : str or Path
        The TOML file (relative paths inside it are relative to its folder).

    Returns
    -------
    Scenario
        The default scenario with the file's entries applied, every key checked.
    """
    path = Path(path)
    text = read_text_file(path, "scenario", ScenarioError, MAX_SCENARIO_BYTES)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"malformed scenario {path}: {exc}") from None
    return _from_dict(data, str(path), str(path.resolve().parent))


def default_scenario() -> Scenario:
    """The shipped default scenario (``orchestrate/scenario/data/default_scenario.toml``).

    Returns
    -------
    Scenario
        What ``wmr-cosim run`` runs without arguments.
    """
    text = resources.files("orchestrate.scenario").joinpath("data/default_scenario.toml").read_text()
    return _from_dict(tomllib.loads(text), "default scenario", ".")


def as_scenario(scenario: Scenario | str | Path | None) -> Scenario:
    """The scenario: a :class:`Scenario` (validated), a TOML path, or None for the shipped default.

    Parameters
    ----------
    scenario : Scenario, str, Path or None
        What the caller gave.

    Returns
    -------
    Scenario
        The validated scenario.
    """
    if scenario is None:
        return default_scenario()
    if isinstance(scenario, Scenario):
        scenario.validate()
        return scenario
    return load_scenario(scenario)
