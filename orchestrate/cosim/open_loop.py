"""Run any FMU open loop through the project's adapter and master: how a user checks a foreign
plant before swapping it in (``wmr-cosim simulate``).

    res = simulate_fmu("Robot.fmu", stop_time=5.0, input={"cmd.lin": ([0, 1], [0.0, 0.5])})
    res["pose.x_mm"], res.time                     # FMU units, columns under the FMU's names

fmpy's ``simulate_fmu`` idiom and defaults: the FMU's default experiment (start and stop time, its
``stepSize`` as output interval, else (stop - start) / 500), the FMU's outputs when no variables are
named, start values by variable name. The plant is a :class:`~orchestrate.plant.adapter.Plant`
with a ``"generic"`` interface (one role per variable, named after it, no unit conversion), driven
by :func:`~orchestrate.cosim.master.simulate` in sampled mode: a Model Exchange FMU integrated by
CVode (fmpy's solver: BDF with error control to the relative tolerance, root finding on the event
indicators; :mod:`orchestrate.cosim.integrators`) or another ``solver``; a Co-Simulation FMU stepped
with ``doStep`` (the relative tolerance, when given, handed to it at initialization). An output
interval that does not divide the span ends with a shorter last step (a row at the stop time, as
fmpy); when the FMU terminates the simulation the last row is at that time. Inputs come from a
table (:class:`InputTable`): a continuous Real input is interpolated linearly and sampled at each
communication point, a discrete one (Integer, Boolean, enumeration, discrete Real) is the last
table value at or before the communication point; both are held over the step (zero-order hold).

Names (issue 22): an FMI 3 alias is read and written under its own name (an input column under an
alias drives its variable; two columns for one variable are refused); an FMI 3 array is a column per
element ``name[i,j]`` (1-based, row-major) in the record and in the input table, where fmpy's form
-- one column under the array's name, each cell the elements separated by spaces -- is taken too; a
start value of an array is all its elements (fmpy's form). String and Binary variables keep their
start values (or take one from ``start_values``): a String or Binary input is no command of the
run, a table column for one is refused in one line, and String and Binary outputs are left out of
the default record (``meta["left_out"]``), as fmpy's ``Recorder`` leaves them out.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np

from orchestrate.checks import shown
from orchestrate.cosim.isolated import simulate_isolated
from orchestrate.cosim.master import SimulationConfigError, check_kept_rows, simulate
from orchestrate.plant.adapter import Plant
from orchestrate.plant.interface import PlantInterface, RoleMap, fmu_unit
from orchestrate.plant.typed_io import TEXT_TYPES, as_number, is_discrete, start_number, value_numbers
from orchestrate.plant.variables import VariableNames, element_names, same_value, shape, size
from orchestrate.results.result import SimulationResult

__all__ = ["InputTable", "simulate_fmu", "default_experiment", "generic_plant", "default_outputs"]

#: fmpy's limit on the number of output intervals of a default run (it doubles the interval above it).
MAX_DEFAULT_INTERVALS = 1000


class InputTable:
    """A controller block (see :class:`~orchestrate.cosim.master.ControllerBlock`) without state or
    measurements whose commands are table columns.

    Parameters
    ----------
    names : the input variables, in command order.
    table : ``name -> (times, values)``; a name missing from it keeps its start value ``starts[name]``.
    discrete : per name, whether it is held from the last table time (else interpolated linearly).
    starts : value of each input without a table column.
    """

    measured_roles: tuple[str, ...] = ()
    n_states = 0

    def __init__(self, names: Sequence[str], table: Mapping[str, tuple[Sequence[float], Sequence[float]]],
                 discrete: Mapping[str, bool], starts: Mapping[str, float]):
        self.command_names = self.signal_names = tuple(names)
        self._cols = []
        for name in names:
            if name in table:
                t, v = (np.asarray(a, dtype=float) for a in table[name])
                if t.ndim != 1 or t.shape != v.shape or t.size == 0 or np.any(np.diff(t) < 0):
                    raise SimulationConfigError(f"input '{name}': times must be non-decreasing and as many as values")
                self._cols.append((t, v, bool(discrete.get(name, False))))
            else:
                self._cols.append((np.zeros(1), np.array([float(starts.get(name, 0.0))]), True))

    def initial_state(self) -> np.ndarray:
        return np.zeros(0)

    def signals(self, t: float, measured: np.ndarray, xc: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        out = np.empty(len(self._cols)) if out is None else out
        for k, (times, values, held) in enumerate(self._cols):
            if held:
                out[k] = values[max(int(np.searchsorted(times, t, side="right")) - 1, 0)]
            else:
                out[k] = np.interp(t, times, values)
        return out

    def derivative(self, t: float, measured: np.ndarray, xc: np.ndarray) -> np.ndarray:
        return np.zeros(0)

    def advance(self, t: float, h: float, measured: np.ndarray, xc: np.ndarray) -> np.ndarray:
        return xc


def default_experiment(model_description, start_time: float | None, stop_time: float | None,
                       output_interval: float | None) -> tuple[float, float, float]:
    """``(start, stop, interval)`` with fmpy's defaults for what is None: the default experiment,
    else 0 and 1 s; the interval is the experiment's ``stepSize``, else ``(stop - start) / 500``,
    doubled while the run would have more than :data:`MAX_DEFAULT_INTERVALS` intervals."""
    ex = model_description.defaultExperiment
    if start_time is None:
        start_time = float(ex.startTime) if ex is not None and ex.startTime is not None else 0.0
    if stop_time is None:
        stop_time = float(ex.stopTime) if ex is not None and ex.stopTime is not None else start_time + 1.0
    if output_interval is None:
        if ex is not None and ex.stepSize is not None:
            output_interval = float(ex.stepSize)
            if not (math.isfinite(output_interval) and output_interval > 0):
                raise SimulationConfigError(f"the FMU's default experiment has stepSize=\"{ex.stepSize}\", which is "
                                            f"no output interval: give one (--output-interval)")
            while (stop_time - start_time) / output_interval > MAX_DEFAULT_INTERVALS:
                output_interval *= 2
        else:
            output_interval = (stop_time - start_time) / 500
    for label, value in (("start time", start_time), ("stop time", stop_time), ("output interval", output_interval)):
        if not math.isfinite(value):
            raise SimulationConfigError(f"{label} must be finite, got {value}")
    return start_time, stop_time, output_interval


def default_outputs(model_description) -> tuple[list[str], list[str]]:
    """``(recorded, left_out)``: the names fmpy's ``simulate_fmu`` records by default -- every
    ``causality="output"`` variable, FMI 3 aliases included, an array as its elements -- and the
    String and Binary outputs left out of them (the record holds numbers)."""
    recorded, left_out = [], []
    for v in model_description.modelVariables:
        if v.causality != "output" or v.type == "Clock":
            continue
        if v.type in TEXT_TYPES:
            left_out.append(v.name)
        else:
            recorded += element_names(v)
    return recorded, left_out


def _expand(md, names: Sequence[str]) -> list[str]:
    """``names`` with every whole array replaced by its elements (fmpy records an array under its name)."""
    table, out = VariableNames(md), []
    for name in names:
        found = table.get(name) if "[" not in name else None
        out += element_names(found) if found is not None and shape(found) else [name]
    return out


def _input_variables(md) -> list:
    """The inputs the run drives: every ``causality="input"`` variable but Strings and Binaries (they
    keep their start values), one name per value (an alias of a listed input is left out)."""
    out: list = []
    for v in md.modelVariables:
        if v.causality == "input" and v.type not in TEXT_TYPES and not any(same_value(v, w) for w in out):
            out.append(v)
    return out


def generic_plant(path: str | Path, output_variables: Sequence[str] | None = None, fmi_type: str | None = None) -> Plant:
    """A :class:`Plant` whose roles are the FMU's own variables: every input (an array as its
    elements; not String or Binary inputs, which keep their start values), and ``output_variables``
    (default: :func:`default_outputs`), each role named after its variable, in FMU units."""
    kind = {None: "auto", "ModelExchange": "ME", "CoSimulation": "CS"}.get(fmi_type)
    if kind is None:
        raise SimulationConfigError(f"FMI type must be ModelExchange or CoSimulation, got {fmi_type!r}")
    plant = Plant(path, PlantInterface("generic", (), ()), kind)     # read, checked and extracted once
    try:
        md = plant.model_description
        inputs = [n for v in _input_variables(md) for n in element_names(v)]
        names = _expand(md, output_variables) if output_variables else default_outputs(md)[0]
        plant.set_interface(PlantInterface("generic", tuple(RoleMap(n, n) for n in inputs),
                                           tuple(RoleMap(n, n) for n in names), source="simulate"))
    except BaseException:
        plant.release()               # its extracted folder goes now, not when collected
        raise
    return plant


def _input_role(plant: Plant, name: str) -> str | None:
    """The input role (variable or element name) that ``name`` -- a role, an alias of one, or the
    same element under an alias -- drives; None if it names no input the run drives."""
    var, element = plant.resolve(name)
    for role in plant.input_roles:
        rv, re_ = plant.resolve(role)
        if re_ == element and same_value(rv, var):
            return role
    return None


def _as_columns(plant: Plant, name: str, times, values) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """One input-table column as ``role -> (times, values)``: a scalar's, or an array's in fmpy's
    form (per time all elements, a sequence or a text of numbers separated by spaces) split by element."""
    var, element = plant.resolve(name)
    if var.causality != "input":
        raise SimulationConfigError(f"{plant.path.name}: '{name}' is not an input of the FMU "
                                    f"(inputs: {', '.join(plant.input_roles) or 'none'})")
    if var.type in TEXT_TYPES:
        raise SimulationConfigError(f"{plant.path.name}: input column '{name}': {var.type} inputs cannot be driven from "
                                    f"a table (it keeps its start value {var.start!r}; give another with a start value)")
    where = f"{plant.path.name}: input column '{name}'"
    try:
        times = np.asarray(times, dtype=float)
    except (TypeError, ValueError):
        raise SimulationConfigError(f"{where}: the times must be numbers, got {shown(times)}") from None
    cells = list(values)
    if times.ndim != 1 or len(times) != len(cells) or not len(cells):
        raise SimulationConfigError(f"{where}: times must be non-decreasing and as many as values ({times.size} "
                                    f"times for {len(cells)} values, at least one)")
    if not np.all(np.isfinite(times)):
        k = int(np.flatnonzero(~np.isfinite(times))[0])
        raise SimulationConfigError(f"{where}: time {k} is {times[k]}, not a finite number")
    if np.any(np.diff(times) < 0):
        k = int(np.flatnonzero(np.diff(times) < 0)[0]) + 1
        raise SimulationConfigError(f"{where}: times must be non-decreasing and as many as values (time {k} "
                                    f"({times[k]:g}) is before time {k - 1} ({times[k - 1]:g}))")
    whole = bool(shape(var)) and element is None
    rows = []
    for cell in cells:
        try:
            rows.append(value_numbers(var, cell) if whole else [as_number(cell)])
        except (TypeError, ValueError) as exc:
            why = exc if whole else f"'{cell}' is not a number"
            raise SimulationConfigError(f"{plant.path.name}: input column '{name}': {why}") from None
    data = np.array(rows, dtype=float).reshape(len(cells), size(var) if whole else 1)
    if not np.all(np.isfinite(data)):
        k = int(np.flatnonzero(~np.all(np.isfinite(data), axis=1))[0])
        raise SimulationConfigError(f"{where}: value {k} (at t = {times[k]:g}) is not finite: {shown(cells[k])}")
    targets = element_names(var) if whole else [name]
    out = {}
    for j, target in enumerate(targets):
        role = _input_role(plant, target)
        if role is None:
            raise SimulationConfigError(f"{plant.path.name}: '{name}' is not an input of the FMU "
                                        f"(inputs: {', '.join(plant.input_roles) or 'none'})")
        out[role] = (times, data[:, j])
    return out


def _input_table(plant: Plant, table: Mapping[str, tuple[Sequence[float], Sequence]]) -> dict:
    """The input table by role; a column for no input, for a String or Binary input, with a cell that
    is no number, or for a variable another column already drives is refused in one line."""
    out: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    source: dict[str, str] = {}
    for name, (times, values) in table.items():
        if plant.find(name) is None:
            raise SimulationConfigError(f"{plant.path.name}: '{name}' is not an input of the FMU "
                                        f"(inputs: {', '.join(plant.input_roles) or 'none'})")
        for role, column in _as_columns(plant, name, times, values).items():
            if role in out:
                raise SimulationConfigError(f"{plant.path.name}: input columns '{source[role]}' and '{name}' both "
                                            f"drive '{role}'")
            out[role], source[role] = column, name
    return out


def _input_starts(plant: Plant, start_values: Mapping[str, object]) -> dict[str, float]:
    """Each input role's value when the table has no column for it: its start value given by any
    of its names (an array's as a whole), else the FMU's declared start, else 0."""
    starts: dict[str, float] = {}
    for name, value in start_values.items():
        var, element = plant.resolve(name)
        if var.causality != "input" or var.type in TEXT_TYPES or element is not None:
            continue                  # not a command (the plant sets it, or refuses an element name)
        try:
            vals = value_numbers(var, value)
        except ValueError:
            continue                  # the plant refuses it, naming it, when it sets the start values
        for target, v in zip(element_names(var), vals):
            if (role := _input_role(plant, target)) is not None:
                starts[role] = v
    for role in plant.input_roles:
        if role not in starts:
            var, element = plant.resolve(role)
            starts[role] = start_number(var, element) or 0.0
    return starts


def simulate_fmu(path: str | Path, *, fmi_type: str | None = None, start_time: float | None = None,
                 stop_time: float | None = None, output_interval: float | None = None,
                 start_values: Mapping[str, float] | None = None,
                 input: Mapping[str, tuple[Sequence[float], Sequence[float]]] | None = None,
                 output: Sequence[str] | None = None, solver: str = "cvode",
                 relative_tolerance: float | None = None, integrator: str | None = None,
                 isolate: bool = False, progress: bool | Callable[[float], None] = False) -> SimulationResult:
    """Simulate an FMU open loop (fmpy's ``simulate_fmu`` arguments and defaults, the project's adapter).

    Parameters
    ----------
    path : the FMU.
    fmi_type : ``"ModelExchange"`` or ``"CoSimulation"``; default ME when the FMU has it.
    start_time, stop_time, output_interval : [s]; defaults from the FMU's default experiment.
    start_values : by variable name or alias (parameters, states, inputs without a table column); an
        array's as all its elements (a sequence, or one text of numbers separated by spaces), a
        String's as text, a Binary's as hex digits (fmpy's forms).
    input : ``name -> (times, values)`` of input variables (FMU units): a variable, an alias, an
        array element ``name[i,j]``, or a whole array (each value all its elements, row-major).
    output : variables to record (default: the FMU's outputs, String and Binary ones left out); a
        whole array is recorded as its elements.
    solver : the integrator of a Model Exchange FMU: ``"cvode"`` (default, fmpy's ``"CVode"`` too),
        ``"dop853"``, or the fixed-step ``"rk4"`` / ``"euler"`` (one step per output interval).
    relative_tolerance : of CVode and DOP853, and handed to the FMU at initialization; default the
        FMU's default-experiment tolerance, else 1e-5 (fmpy's default).
    integrator : the former name of ``solver``.
    isolate : run the simulation in a child process (:mod:`orchestrate.cosim.isolated`; ``wmr-cosim
        simulate`` does): a signal ends a run stuck inside an FMU call, and a crash or an ``exit()``
        inside the FMU is a :class:`~orchestrate.cosim.master.SimulationError` naming the FMI function.
    progress : the master's progress bar (``True``) or a callable given the simulated time (see
        :func:`~orchestrate.cosim.master.simulate`).

    Returns
    -------
    A :class:`~orchestrate.results.result.SimulationResult` with ``time`` and one column per variable
    (FMU units, booleans 0/1); ``status`` says whether the FMU terminated the run early;
    ``meta["output_units"]`` the unit each recorded variable declares (the plot's axes).
    """
    plant = generic_plant(path, output, fmi_type)
    start, stop, interval = default_experiment(plant.model_description, start_time, stop_time, output_interval)
    if stop > start and interval > 0:       # else simulate names the bad time or interval
        check_kept_rows(stop - start, interval, "a larger output interval or a shorter run")
    table = _input_table(plant, dict(input or {}))
    sv = dict(start_values or {})
    starts = _input_starts(plant, sv)
    discrete = {n: is_discrete(plant.variable(n)) for n in plant.input_roles}
    block = InputTable(plant.input_roles, table, discrete, starts)
    left_out = [] if output else default_outputs(plant.model_description)[1]
    return (simulate_isolated if isolate else simulate)(
                    plant, block, stop_time=stop, step=interval, start_time=start, start_values=sv,
                    solver=integrator if integrator is not None else solver,
                    relative_tolerance=relative_tolerance, loop="python", progress=progress,
                    meta={"controller": "open loop (inputs from a table)", "fmi_type": plant.kind,
                          "outputs": list(plant.output_roles), "left_out": left_out,
                          "output_units": {n: u for n in plant.output_roles if (u := fmu_unit(plant.variable(n)))},
                          "variable_types": {n: plant.variable(n).type
                                             for n in plant.output_roles + plant.input_roles}})
