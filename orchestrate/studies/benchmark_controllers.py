"""Run every controller (Dixon + the baselines) on the same scenarios; write a comparison table and plots.

    table = benchmark_controllers("fmus/Kinematic_ME3.fmu", out_dir="results/benchmark-controllers")
    print(table.to_markdown())

    wmr-cosim benchmark-controllers [--plant FMU] [--scenarios FILE] [--out DIR] [--controllers NAME ...]
                                    [--limits V_MAX OMEGA_MAX] [--tune]   (tuning: :mod:`orchestrate.studies.tuning`)

Per run (one scenario, one controller) the table holds: the settling time to 1 cm and 1°
(:func:`~orchestrate.results.result.settling_time`), peak ``|v|`` and ``|omega|``, the control energy
``int (v^2 + omega^2) dt`` (exact for the zero-order hold: ``sum (v_i^2 + omega_i^2) h``),
the path length (sum of the chord lengths between samples), the final position and
heading errors, and the fitted convergence rate (:func:`~orchestrate.results.result.fitted_rate` of
``max(|x~|, |y~|, |theta~|)`` over the samples above ``1e-9``, or ``10 delta_min`` for Dixon's
floored law), the gains the law ran with (``gains``, JSON in the CSV), ``limited`` (its commands were
clipped to the actuator limits by :class:`~orchestrate.controllers.saturation.SaturatedBlock`) and
``within_limits`` (peak ``|v|`` and ``|omega|`` within the ``limits`` given, empty without limits).
Heading errors are wrapped into ``(-pi, pi]`` here: the polar and circle
laws steer ``theta`` to ``theta_d`` modulo ``2 pi``, which is the same pose.

Outputs in ``out_dir``: ``benchmark.csv``, ``benchmark.md``, ``paths.png`` (x-y paths,
one panel per scenario), ``errors.png`` (position and heading errors against time) and
``runs/<scenario>/<controller>.csv`` (every run's samples).

A scenarios file is TOML with a list of ``[[scenario]]`` tables::

    [[scenario]]
    name = "lateral"               # optional
    initial = [0.0, 1.0, 0.0]      # x [m], y [m], theta [rad]
    setpoint = [0.0, 0.0, 0.0]     # optional, default the origin
    stop_time = 60.0               # optional [s], default default_stop_time()
    step = 0.01                    # optional [s], communication step
"""

from __future__ import annotations

import csv
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from orchestrate.errors import WmrCosimError
from orchestrate.controllers.block import describe
from orchestrate.controllers.dixon.gains import DixonGains
from orchestrate.controllers.saturation import check_limits, SaturatedBlock
from orchestrate.checks import check_number, check_numbers, whole_steps
from orchestrate.docstrings import fill_doc
from orchestrate.cosim.master import check_kept_rows, simulate, SimulationConfigError, SimulationError
from orchestrate.plant.adapter import open_plant, PlantError
from orchestrate.results.result import (fitted_rate, SETTLING_HEADING, SETTLING_POSITION, settling_time,
                                        SimulationResult)
from orchestrate.scenario.run import ensure_project_fmu, make_controller
from orchestrate.scenario.scenario import PROJECT_FMU_DIR
from orchestrate.textfile import atomic_write_text
from orchestrate.results.signal_plot import agg_pyplot, save_figure

__all__ = [
    "BenchmarkError",
    "errors_figure",
    "paths_figure",
    "ERROR_FLOOR",
    "RowNotFoundError",
    "BenchmarkScenario",
    "BenchmarkTable",
    "CONTROLLER_TYPES",
    "TABLE_COLUMNS",
    "DEFAULT_STEP",
    "benchmark_controllers",
    "default_scenarios",
    "default_stop_time",
    "dixon_settling_estimate",
    "load_benchmark_scenarios",
    "make_controller_block",
    "make_law",
    "check_controllers",
    "resolve_plant",
    "within_limits",
    "run_metrics",
    "wrapped_heading_error",
]

#: Controllers benchmarked by default, in table order.
CONTROLLER_TYPES: tuple[str, ...] = ("dixon", "aicardi", "canudas_sordalen", "mcloskey_murray", "teel", "samson")

#: Default communication step of a benchmark run [s].
DEFAULT_STEP = 0.01

#: Columns of the table, in order (units in the names).
TABLE_COLUMNS: tuple[str, ...] = (
    "scenario", "controller", "status", "settling_time_s", "peak_abs_v_m_s", "peak_abs_omega_rad_s",
    "control_energy", "path_length_m", "final_position_error_m", "final_heading_error_rad", "fitted_rate_1_s",
    "gains", "limited", "within_limits",
)


class BenchmarkError(WmrCosimError, ValueError):
    """A benchmark scenario file or option is malformed."""


class RowNotFoundError(WmrCosimError, KeyError):
    """The benchmark table has no row for that scenario and controller (a ``KeyError``, as for a mapping)."""


# --------------------------------------------------------------------------------------------
# Controllers and timing
# --------------------------------------------------------------------------------------------
def make_controller_block(name: str, params: dict[str, Any] | None = None, setpoint: Sequence[float] = (0.0, 0.0, 0.0)):
    """The controller block ``name`` (one of :data:`CONTROLLER_TYPES`) with gains ``params``.

    Built by :func:`orchestrate.scenario.run.make_controller`, the same path a scenario takes.
    """

    if name not in CONTROLLER_TYPES:
        raise BenchmarkError(f"unknown controller {name!r}; known: {', '.join(CONTROLLER_TYPES)}")
    return make_controller({"type": name, **(params or {})}, setpoint)


def check_controllers(controllers: Sequence[str]) -> list[str]:
    """``controllers`` as a list, each one of :data:`CONTROLLER_TYPES`, else :class:`BenchmarkError` naming the others."""
    controllers = list(controllers)
    unknown = [c for c in controllers if c not in CONTROLLER_TYPES]
    if unknown or not controllers:
        raise BenchmarkError(f"unknown controller(s) {', '.join(unknown) or '(none given)'}; "
                             f"known: {', '.join(CONTROLLER_TYPES)}")
    return controllers


def resolve_plant(plant_path: str | Path | None) -> Path:
    """The plant FMU (default: the project's ``Kinematic_ME3.fmu``, built on first use), which must exist."""
    path = Path(plant_path) if plant_path is not None else PROJECT_FMU_DIR / "Kinematic_ME3.fmu"
    path = ensure_project_fmu(path)
    if not path.is_file():
        raise PlantError(f"plant FMU not found: {path}")
    return path


def make_law(name: str, params: dict[str, Any] | None, setpoint: Sequence[float], *, compiled: bool = False,
             limits: Sequence[float] | None = None):
    """:func:`make_controller_block`, Dixon's law as its C kernel when ``compiled``, clipped to ``limits`` if given."""
    params = dict(params or {}) | ({"compiled": True} if compiled and name == "dixon" else {})
    block = make_controller_block(name, params, setpoint)
    return block if limits is None else SaturatedBlock(block, *limits)


def dixon_settling_estimate(gains=None, band: float = min(SETTLING_POSITION, SETTLING_HEADING)) -> float:
    """Time [s] at which Dixon's oscillator radius ``delta_d`` (17, with the floor) falls to ``band``.

    Near the end of a run the pose error is set by ``|z_d| = delta_d`` (21), (37): ``|theta~| <= delta_d``
    and ``|(x~, y~)| ~ delta_d``, so this is when the 1 cm / 1° band is reached once the transient
    ``exp(-k t)`` of (33) has died out. ``inf`` when ``delta_min >= band``. Reads the gains (default:
    :class:`~orchestrate.controllers.dixon.gains.DixonGains`) at call time.
    """

    g = DixonGains() if gains is None else gains
    if g.delta_min >= band:
        return math.inf
    return math.log(g.alpha0 ** 2 / (band ** 2 - g.delta_min ** 2)) / (2.0 * g.alpha1) if g.alpha0 > band else 0.0


def default_stop_time(gains=None, margin: float = 1.5, quantum: float = 5.0) -> float:
    """``margin`` times :func:`dixon_settling_estimate`, rounded up to a multiple of ``quantum`` [s]."""
    est = dixon_settling_estimate(gains)
    if not math.isfinite(est):
        raise BenchmarkError("Dixon's delta_min is not below the 1 cm settling band: give an explicit stop time")
    return max(quantum, math.ceil(margin * est / quantum) * quantum)


# --------------------------------------------------------------------------------------------
# Scenarios
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class BenchmarkScenario:
    """One start pose for every controller: ``initial``, ``setpoint`` (m, m, rad), ``stop_time``, ``step`` (s)."""

    name: str
    initial: tuple[float, float, float]
    setpoint: tuple[float, float, float] = (0.0, 0.0, 0.0)
    stop_time: float = field(default_factory=default_stop_time)
    step: float = DEFAULT_STEP

    def __post_init__(self) -> None:
        where = f"scenario {self.name!r}"
        for key in ("initial", "setpoint"):
            pose = getattr(self, key)
            if not isinstance(pose, (list, tuple)):
                raise BenchmarkError(f"{where}: '{key}' must be three finite numbers [x, y, theta], got {pose!r}")
            object.__setattr__(self, key, check_numbers(pose, f"{where}: '{key}' [x, y, theta]", n=3,
                                                        error=BenchmarkError))
        for key in ("stop_time", "step"):
            object.__setattr__(self, key, check_number(getattr(self, key), f"{where}: '{key}' [s]", low=0,
                                                       low_open=True, error=BenchmarkError))
        try:
            check_kept_rows(self.stop_time, self.step, "a larger step or a shorter stop_time")
        except SimulationConfigError as exc:
            raise BenchmarkError(f"{where}: {exc}") from None
        whole_steps(self.stop_time, self.step, f"{where}: stop_time", error=BenchmarkError)   # > 0: one step or more


def default_scenarios() -> list[BenchmarkScenario]:
    """The hard cases of the setpoint problem and a generic pose, all to the origin.

    ``lateral``: a pure sideways offset (the direction the robot cannot move in; z1 = z2 = 0 in (5)-(6),
    only ``w`` is non-zero). ``heading_pi``: on the goal's x axis, facing away from it (heading error pi).
    ``far``: 3.6 m away, where laws whose commands grow with the distance peak. ``generic``: the default
    scenario's start. ``at_setpoint``: at the goal position with a heading error (pi/2) only -- the robot
    must turn on the spot, and a law that moves it away first pays for it.

    Stop time from :func:`default_stop_time` (long enough for Dixon's law with its current
    default gains to reach the 1 cm / 1° band).
    """
    return [
        BenchmarkScenario("lateral", (0.0, 1.0, 0.0)),
        BenchmarkScenario("heading_pi", (1.0, 0.0, math.pi)),
        BenchmarkScenario("far", (-3.0, 2.0, 0.5)),
        BenchmarkScenario("generic", (-1.0, -1.0, 0.5 * math.pi)),
        BenchmarkScenario("at_setpoint", (0.0, 0.0, 0.5 * math.pi)),
    ]


_SCENARIO_KEYS = {"name", "initial", "setpoint", "stop_time", "step"}


def load_benchmark_scenarios(path: str | Path) -> list[BenchmarkScenario]:
    """Read a TOML file with ``[[scenario]]`` tables (see the module docstring); :class:`BenchmarkError` on bad input."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise BenchmarkError(f"scenarios file not found: {path}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise BenchmarkError(f"cannot read scenarios file {path}: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise BenchmarkError(f"malformed scenarios file {path}: {exc}") from None
    tables = data.get("scenario")
    extra = set(data) - {"scenario"}
    if extra:
        raise BenchmarkError(f"{path}: unknown top-level key(s) {', '.join(sorted(extra))}; expected [[scenario]] tables")
    if not isinstance(tables, list) or not tables or not all(isinstance(t, dict) for t in tables):
        raise BenchmarkError(f"{path}: expected a non-empty list of [[scenario]] tables")
    out = []
    for i, table in enumerate(tables, 1):
        unknown = set(table) - _SCENARIO_KEYS
        if unknown:
            raise BenchmarkError(f"{path}: scenario {i}: unknown key(s) {', '.join(sorted(unknown))}; "
                                 f"known: {', '.join(sorted(_SCENARIO_KEYS))}")
        if "initial" not in table:
            raise BenchmarkError(f"{path}: scenario {i} has no 'initial' pose")
        kw = dict(table)
        name = kw.pop("name", f"scenario{i}")
        if not isinstance(name, str) or not name or any(c in name for c in "/\\"):
            raise BenchmarkError(f"{path}: scenario {i}: 'name' must be a non-empty string without slashes, got {name!r}")
        try:
            out.append(BenchmarkScenario(name, **kw))
        except BenchmarkError as exc:
            raise BenchmarkError(f"{path}: {exc}") from None
    names = [s.name for s in out]
    if len(set(names)) != len(names):
        raise BenchmarkError(f"{path}: scenario names must be unique, got {names}")
    return out


# --------------------------------------------------------------------------------------------
# Metrics of one run
# --------------------------------------------------------------------------------------------
def wrapped_heading_error(theta: np.ndarray, theta_d: float) -> np.ndarray:
    """``theta - theta_d`` wrapped into ``[-pi, pi]`` [rad]."""
    return np.remainder(np.asarray(theta, dtype=float) - theta_d + np.pi, 2.0 * np.pi) - np.pi


def run_metrics(res: SimulationResult, setpoint: Sequence[float] | None = None) -> dict[str, Any]:
    """The table's figures for one run (see the module docstring); ``None`` where undefined."""
    sp = np.asarray(res.setpoint if setpoint is None else setpoint, dtype=float)
    out: dict[str, Any] = {"status": res.status}
    if len(res) == 0:
        return out | {k: None for k in ("settling_time_s", "peak_abs_v_m_s", "peak_abs_omega_rad_s", "control_energy",
                                        "path_length_m", "final_position_error_m", "final_heading_error_rad",
                                        "fitted_rate_1_s")}
    t = res.time
    ex, ey = res["x"] - sp[0], res["y"] - sp[1]
    eth = wrapped_heading_error(res["theta"], sp[2])
    pos = np.hypot(ex, ey)
    v, om = res["v"], res["omega"]
    if res.meta.get("mode", "sampled") == "continuous":
        energy = float(np.trapezoid(v * v + om * om, t)) if len(t) > 1 else 0.0
    else:  # zero-order hold: the command of row i acts over [t_i, t_{i+1})
        energy = float(np.sum((v[:-1] ** 2 + om[:-1] ** 2) * np.diff(t)))
    worst = np.maximum(np.maximum(np.abs(ex), np.abs(ey)), np.abs(eth))
    floor = max(1e-9, 10.0 * float(res.meta.get("delta_min", 0.0) or 0.0))
    return out | {
        "settling_time_s": settling_time(t, pos, eth),
        "peak_abs_v_m_s": float(np.max(np.abs(v))),
        "peak_abs_omega_rad_s": float(np.max(np.abs(om))),
        "control_energy": energy,
        "path_length_m": float(np.sum(np.hypot(np.diff(res["x"]), np.diff(res["y"])))),
        "final_position_error_m": float(pos[-1]),
        "final_heading_error_rad": float(abs(eth[-1])),
        "fitted_rate_1_s": fitted_rate(t, worst, floor=floor),
    }


# --------------------------------------------------------------------------------------------
# The table
# --------------------------------------------------------------------------------------------
@dataclass
class BenchmarkTable:
    """Rows (dicts keyed by :data:`TABLE_COLUMNS`), the runs' results and the files written."""

    rows: list[dict[str, Any]]
    results: dict[tuple[str, str], SimulationResult] = field(default_factory=dict, repr=False)
    files: dict[str, Path] = field(default_factory=dict)

    def row(self, scenario: str, controller: str) -> dict[str, Any]:
        for r in self.rows:
            if r["scenario"] == scenario and r["controller"] == controller:
                return r
        raise RowNotFoundError(f"no row for scenario {scenario!r}, controller {controller!r}")

    def to_csv(self, path: str | Path) -> Path:
        """Write the rows (``gains`` as JSON, empty cells for ``None``) via a temporary name and a rename."""
        def write(f) -> None:
            w = csv.writer(f)
            w.writerow(TABLE_COLUMNS)
            for r in self.rows:
                w.writerow([_csv_cell(r.get(c)) for c in TABLE_COLUMNS])
        return atomic_write_text(path, write)

    def to_markdown(self) -> str:
        head = ["scenario", "controller", "settling [s]", "peak abs v [m/s]", "peak abs omega [rad/s]",
                "int(v^2+omega^2)dt", "path [m]", "final pos err [m]", "final heading err [rad]", "rate [1/s]", "status",
                "limited", "gains"]
        keys = ["scenario", "controller", "settling_time_s", "peak_abs_v_m_s", "peak_abs_omega_rad_s", "control_energy",
                "path_length_m", "final_position_error_m", "final_heading_error_rad", "fitted_rate_1_s", "status",
                "limited", "gains"]
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for r in self.rows:
            cells = []
            for k in keys:
                v = r.get(k)
                if k == "settling_time_s" and v is None:
                    cells.append("not settled")
                elif k == "gains":
                    cells.append(", ".join(f"{n}={g:.3g}" for n, g in (v or {}).items()))
                elif k == "limited":
                    cells.append("clipped" if v else "")
                elif isinstance(v, float):
                    cells.append("nan" if not math.isfinite(v) else f"{v:.3g}")
                else:
                    cells.append("" if v is None else str(v))
            lines.append("| " + " | ".join(cells) + " |")
        return "\n".join(lines) + "\n"


def _csv_cell(value: Any) -> Any:
    if value is None:
        return ""
    if isinstance(value, dict):
        return json.dumps(value, sort_keys=False)
    return repr(value) if isinstance(value, float) else value


def within_limits(row: dict[str, Any], limits: Sequence[float] | None, tol: float = 0.0) -> bool | None:
    """Whether the row's peak ``|v|`` and ``|omega|`` are within ``limits = (v_max, omega_max)`` times ``1 + tol``."""
    if limits is None or row.get("peak_abs_v_m_s") is None:
        return None
    return bool(row["peak_abs_v_m_s"] <= limits[0] * (1 + tol) and row["peak_abs_omega_rad_s"] <= limits[1] * (1 + tol))


def benchmark_controllers(
    plant_path: str | Path | None = None,
    scenarios: Sequence[BenchmarkScenario] | None = None,
    out_dir: str | Path | None = "results/benchmark-controllers",
    *,
    controllers: Sequence[str] = CONTROLLER_TYPES,
    gains: dict[str, dict[str, Any]] | None = None,
    mode: str = "sampled",
    plots: bool = True,
    progress=None,
    limits: Sequence[float] | None = None,
    clipped: Sequence[str] = (),
    compiled: bool = False,
    report: str = "",
) -> BenchmarkTable:
    """Run each controller of ``controllers`` on each scenario with the plant FMU ``plant_path``.

    The comparison with the laws Remark 6 names (M'Closkey-Murray, Samson, Teel et al.; plus Aicardi
    and Canudas de Wit-Sordalen), made on the project's plants.

    Implements: Remark 6

    ``scenarios`` default to :func:`default_scenarios`; ``gains`` maps a controller name to
    gain overrides. A fresh plant instance is opened per run. Writes the files listed in
    the module docstring when ``out_dir`` is given. A run that fails keeps its partial
    rows (its ``status`` says why). Returns the :class:`BenchmarkTable`.

    ``limits = (v_max, omega_max)`` [m/s, rad/s] fills the ``within_limits`` column; the controllers
    named in ``clipped`` run inside a :class:`~orchestrate.controllers.saturation.SaturatedBlock` with
    those limits (``limited`` true in their rows). ``compiled``: Dixon's law as its C kernel, which
    the master runs on its native loop (the same record). ``report``: text put before the table in
    ``benchmark.md``.
    """

    path = resolve_plant(plant_path)
    scenarios = list(default_scenarios() if scenarios is None else scenarios)
    controllers = check_controllers(controllers)
    gains = gains or {}
    if limits is not None:
        limits = check_limits(*limits)
    elif clipped:
        raise BenchmarkError("clipping needs the limits (v_max, omega_max)")
    table = BenchmarkTable(rows=[])
    out = Path(out_dir) if out_dir is not None else None
    for sc in scenarios:
        for name in controllers:
            ctrl = make_law(name, gains.get(name), sc.setpoint, compiled=compiled,
                            limits=limits if name in clipped else None)
            try:
                res = simulate(open_plant(path), ctrl, stop_time=sc.stop_time, step=sc.step, mode=mode,
                               initial_pose=sc.initial, meta={"initial": list(sc.initial), "scenario": sc.name})
            except SimulationError as exc:
                res = exc.result
            table.results[(sc.name, name)] = res
            row = {"scenario": sc.name, "controller": name} | run_metrics(res, sc.setpoint)
            row |= {"gains": describe(ctrl).get("gains", {}), "limited": name in clipped}
            table.rows.append(row | {"within_limits": within_limits(row, limits)})
            if out is not None:
                res.to_csv(out / "runs" / sc.name / f"{name}.csv")
            if progress is not None:
                progress(f"{sc.name} / {name}: {res.status}")
    if out is not None:
        table.files["csv"] = table.to_csv(out / "benchmark.csv")
        md = atomic_write_text(out / "benchmark.md", _markdown_report(table, scenarios, path, limits, report))
        table.files["markdown"] = md
        if plots:
            table.files |= _plot_overlays(table, scenarios, controllers, out)
    return table


def _markdown_report(table: BenchmarkTable, scenarios: Sequence[BenchmarkScenario], plant: Path,
                     limits: Sequence[float] | None = None, report: str = "") -> str:
    lines = [f"# Controller benchmark on {plant.name}", ""]
    if report:
        lines += [report.rstrip(), ""]
    if limits is not None:
        over = [f"{r['scenario']}/{r['controller']}" for r in table.rows if r.get("within_limits") is False]
        lines += [f"Limits: |v| <= {limits[0]:g} m/s, |omega| <= {limits[1]:g} rad/s; "
                  + (f"exceeded by {', '.join(over)}." if over else "every run within them."), ""]
    for sc in scenarios:
        lines.append(f"- **{sc.name}**: initial {list(sc.initial)} -> setpoint {list(sc.setpoint)}, "
                     f"stop time {sc.stop_time:g} s, step {sc.step:g} s")
    lines += ["", "Settling: position error <= 1 cm and heading error <= 1 deg to the end of the run "
              "(heading errors wrapped into (-pi, pi]). Energy: int (v^2 + omega^2) dt under the zero-order hold. "
              "Rate: least-squares decay rate of max(|x~|, |y~|, |theta~|) above 1e-9 (10 delta_min for Dixon).", "",
              table.to_markdown()]
    return "\n".join(lines)


#: Lower end of errors.png's log axes [m, rad].
ERROR_FLOOR = 1e-10


#: The interface the overlay figures share (:func:`orchestrate.docstrings.fill_doc`).
_FIGURE_DOC = {"figure_sections": """
    Parameters
    ----------
    table : BenchmarkTable
        The runs (``table.results[(scenario, law)]``) and their rows.
    scenarios, controllers : sequence
        The scenarios and the laws drawn: each scenario its panels (as the summary line says), each law
        one curve (colour ``C<i>``, in this order).

    Returns
    -------
    matplotlib.figure.Figure
"""}


def _plot_overlays(table: BenchmarkTable, scenarios, controllers, out: Path) -> dict[str, Path]:
    """``paths.png`` and ``errors.png`` in ``out`` (temp name + rename); their paths."""
    files = {}
    for name, figure in (("paths", paths_figure), ("errors", errors_figure)):
        fig = figure(table, scenarios, controllers)
        files[name] = out / f"{name}.png"
        save_figure(fig, files[name])
    return files


@fill_doc(_FIGURE_DOC)
def paths_figure(table: BenchmarkTable, scenarios, controllers):
    """``paths.png``'s figure: per scenario each law's x-y path (its legend entry says when the run did not
    settle), the start pose (black) and the setpoint pose (red), each with its heading arrow.

    The arrows take their angle from ``(cos theta, sin theta)`` on equal axes (``angles="uv"``): matplotlib's
    ``angles="xy"`` divides by the data's extent and draws heading 0 for a scenario that never moves
    (a turn on the spot at the goal position).

    %(figure_sections)s
    """
    plt = agg_pyplot()

    n = len(scenarios)
    cols = min(n, 2)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(6.5 * cols, 5.5 * rows), squeeze=False)
    for ax, sc in zip(axes.flat, scenarios):
        for i, name in enumerate(controllers):
            res = table.results[(sc.name, name)]
            if len(res):
                settled = table.row(sc.name, name).get("settling_time_s") is not None
                ax.plot(res["x"], res["y"], color=f"C{i}", lw=1.3, label=name + ("" if settled else " (not settled)"))
        for pose, color, what in ((sc.initial, "k", "start"), (sc.setpoint, "C3", "setpoint")):
            ax.plot(*pose[:2], "o" if what == "start" else "*", color=color, ms=5 if what == "start" else 12)
            ax.quiver([pose[0]], [pose[1]], [math.cos(pose[2])], [math.sin(pose[2])], color=color, angles="uv",
                      width=0.006, label=f"{what} pose, θ = {pose[2]:.3g} rad")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(f"{sc.name}: start {tuple(round(v, 2) for v in sc.initial)}")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    fig.tight_layout()
    return fig


@fill_doc(_FIGURE_DOC)
def errors_figure(table: BenchmarkTable, scenarios, controllers):
    """``errors.png``'s figure: per scenario, each law's position error [m] (upper row) and heading error
    [rad] (lower row) against time on log axes from :data:`ERROR_FLOOR`, the settling band dotted; a law
    whose error stays below the floor the whole run (a start at the setpoint's position) is named on
    its panel instead of leaving it blank.

    %(figure_sections)s
    """
    plt = agg_pyplot()

    n = len(scenarios)
    fig, axes = plt.subplots(2, n, figsize=(4.8 * n, 7), squeeze=False)
    for j, sc in enumerate(scenarios):
        below: tuple[list[str], list[str]] = ([], [])
        for i, name in enumerate(controllers):
            res = table.results[(sc.name, name)]
            if not len(res):
                continue
            t = res.time
            pos = np.hypot(res["x"] - sc.setpoint[0], res["y"] - sc.setpoint[1])
            head = np.abs(wrapped_heading_error(res["theta"], sc.setpoint[2]))
            for row, err in enumerate((pos, head)):
                # the axis starts at ERROR_FLOOR: a law whose error never reaches it has no curve to see
                if not np.any(err >= ERROR_FLOOR):
                    below[row].append(name)
                axes[row, j].semilogy(t, np.maximum(err, 1e-16), color=f"C{i}", lw=1.2, label=name)
        axes[0, j].axhline(SETTLING_POSITION, color="gray", ls=":", lw=1, label="settling band")
        axes[1, j].axhline(SETTLING_HEADING, color="gray", ls=":", lw=1, label="settling band")
        axes[0, j].set_title(f"{sc.name}: position error")
        axes[1, j].set_title(f"{sc.name}: heading error")
        axes[0, j].set_ylabel("position error |p − p*| [m]")
        axes[1, j].set_ylabel("|heading error| [rad]")
        for row, ax in enumerate(axes[:, j]):
            ax.set_xlabel("time [s]")
            ax.set_ylim(ERROR_FLOOR, None)
            ax.grid(True, which="both", alpha=0.3)
            if below[row]:
                ax.text(0.5, 0.5, f"below {ERROR_FLOOR:g} {'m' if row == 0 else 'rad'} throughout"
                        f" (the run starts there):\n{', '.join(below[row])}", transform=ax.transAxes,
                        ha="center", va="center", fontsize=8, color="0.3")
        axes[0, j].legend(fontsize=7)
    fig.tight_layout()
    return fig


# --------------------------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------------------------
