"""The arguments of :func:`~orchestrate.cosim.master.simulate`, checked and turned into what a run needs.

    span = check_arguments(plant, controller, mode, start_time, stop_time, step, loop=loop, keep=keep, sink=sink)
    solver = resolve_solver(solver, mode)
    relative_tolerance, rtol, atol = resolve_tolerances(relative_tolerance, mode, rtol, atol)
    lay, grid = record_layout(plant, controller), run_grid(start_time, stop_time, step)
    start = start_values_for(plant, start_values, initial_pose)

Each function here refuses what does not describe a run with :class:`SimulationConfigError` (one line
naming the cause), before any file or FMU instance exists, and computes nothing a run has not been
asked for: the mode and times, the loop and the sink, the solver and its tolerances, the communication
grid (whole steps, the last shorter when the span is not a whole number of them), the record's layout
(the plant's outputs and the controller's signals, the roles matched), and the start values (the
initial pose among them). :mod:`orchestrate.cosim.master` runs them in this order and re-exports
:class:`SimulationConfigError`, :data:`MODES`, :data:`LOOPS`, :data:`LAWS_FOR_KIND` and
:func:`pose_start_values`; the choice of loop and the run's metadata are the master's.
"""

from __future__ import annotations

import math
from typing import Sequence

from orchestrate.checks import check_members, check_numbers, is_number, shown, step_count
from orchestrate.cosim.integrators import DEFAULT_SOLVER, SolverError, resolve_tolerance, solver_name
from orchestrate.cosim.loops import Grid
from orchestrate.cosim.record import Layout, column_index
from orchestrate.errors import WmrCosimError

__all__ = ["SimulationConfigError", "MODES", "LOOPS", "POSE_ROLES", "LAWS_FOR_KIND", "check_arguments",
           "resolve_solver", "resolve_tolerances", "run_grid", "grid_steps", "record_layout", "pose_start_values",
           "start_values_for"]

MODES = ("sampled", "continuous")
LOOPS = ("auto", "python", "native")
POSE_ROLES = ("x", "y", "theta")

#: The laws whose commands each plant kind takes (class, and the scenario's ``[controller] type``).
LAWS_FOR_KIND = {
    "kinematic": "DixonRegulator (type dixon) or a baseline (aicardi, samson, ...)",
    "rigid_body": "BacksteppingController (type backstepping)",
    "motor_driven": "VoltageBacksteppingController (type backstepping-voltage) or "
                    "BacksteppingCurrentController (type backstepping-current)",
}


class SimulationConfigError(WmrCosimError, ValueError):
    """The arguments of :func:`simulate` do not describe a run (mode, times, loop, roles, initial pose)."""


def check_arguments(plant, controller, mode: str, start_time: float, stop_time: float, step: float, *,
                    loop: str, keep: bool, sink) -> float:
    """The run's span once plant, controller, mode, times, loop and sink describe a run.

    Parameters
    ----------
    plant : Plant
        An opened FMU (``kind`` and ``initialize`` are asked for).
    controller : ControllerBlock
        The block (its required members are asked for; ``sampled_only`` refuses continuous mode).
    mode : str
        One of :data:`MODES`; ``"continuous"`` needs a Model Exchange plant without discrete inputs.
    start_time, stop_time, step : float
        The run's first and last time and its communication step [s]: finite, the stop after the
        start, the step in ``(0, stop_time - start_time]``.
    loop : str
        One of :data:`LOOPS`.
    keep : bool
        Whether the result keeps every row (``False`` needs a ``sink``).
    sink : RecordSink or None
        Where the rows go while the run goes.

    Returns
    -------
    float
        ``stop_time - start_time`` [s].

    Raises
    ------
    SimulationConfigError
        The first argument that does not describe a run, named.
    """
    check_members(plant, ("kind", "initialize"), "plant",
                  "an opened FMU (orchestrate.open_plant(path))", error=SimulationConfigError)
    check_members(controller, ("measured_roles", "command_names", "initial_state"), "controller", "a controller block (e.g. orchestrate.DixonRegulator())",
                  error=SimulationConfigError)
    if mode not in MODES:
        raise SimulationConfigError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
    for value, what in ((start_time, "start time"), (stop_time, "stop time"), (step, "step")):
        if not is_number(value):        # a bool, a text, None: refused, not read as a number
            raise SimulationConfigError(f"{what} must be a number of seconds, got {shown(value)}")
    if not math.isfinite(start_time):
        raise SimulationConfigError(f"start time must be a finite number of seconds, got {start_time}")
    if not (math.isfinite(stop_time) and stop_time > start_time):
        raise SimulationConfigError(f"stop time must be a number of seconds after the start time {start_time:g}, "
                                    f"got {stop_time}")
    span = stop_time - start_time
    if not (math.isfinite(step) and 0 < step <= span):
        raise SimulationConfigError(f"step must be in (0, stop time - start time = {span:g} s], got {step}")
    if mode == "continuous" and plant.kind != "ME":
        raise SimulationConfigError("continuous mode needs a Model Exchange plant FMU (the controller runs inside its ODE)")
    if mode == "continuous" and getattr(plant, "has_discrete_inputs", False):   # before any file or instance exists
        raise SimulationConfigError("continuous mode cannot drive discrete inputs (they change only at "
                                    "events, the controller's commands continuously): use mode = sampled")
    if loop not in LOOPS:
        raise SimulationConfigError(f"loop must be one of {', '.join(LOOPS)}, got {loop!r}")
    if mode == "continuous" and getattr(controller, "sampled_only", False):
        raise SimulationConfigError(f"{type(controller).__name__} samples at the communication step (a sensor "
                                    f"between plant and controller): use mode = sampled")
    if not keep and sink is None:
        raise SimulationConfigError("keep=False needs a sink to receive the rows")
    return span


def resolve_solver(name: str | None, mode: str) -> str:
    """The canonical name of the solver a run asks for.

    Parameters
    ----------
    name : str or None
        A solver name or alias (:func:`~orchestrate.cosim.integrators.solver_name`); None: ``cvode`` in
        sampled mode, ``dop853`` in continuous mode.
    mode : str
        ``"sampled"`` or ``"continuous"`` (which integrates the joint state with ``dop853`` only).

    Returns
    -------
    str
        The canonical name.

    Raises
    ------
    SimulationConfigError
        An unknown name, or another solver than ``dop853`` in continuous mode.
    """
    if name is None:
        return "dop853" if mode == "continuous" else DEFAULT_SOLVER
    try:
        name = solver_name(name)
    except SolverError as exc:
        raise SimulationConfigError(str(exc)) from None
    if mode == "continuous" and name != "dop853":
        raise SimulationConfigError(f"continuous mode integrates the joint state of plant and controller with "
                                    f"dop853, not {name}: use solver = dop853 or mode = sampled")
    return name


def resolve_tolerances(relative_tolerance: float | None, mode: str, rtol: float, atol: float
                       ) -> tuple[float | None, float, float]:
    """The tolerances a run uses: the relative tolerance checked; in continuous mode it replaces ``rtol``
    (and ``atol`` becomes 1e-2 of it).

    Parameters
    ----------
    relative_tolerance : float or None
        ``simulate``'s ``relative_tolerance`` (None: the FMU's default, resolved later).
    mode : str
        ``"sampled"`` or ``"continuous"``.
    rtol, atol : float
        The continuous mode's tolerances as given.

    Returns
    -------
    tuple of (float or None, float, float)
        ``(relative_tolerance, rtol, atol)``.

    Raises
    ------
    SimulationConfigError
        ``relative_tolerance`` is no tolerance (:func:`~orchestrate.cosim.integrators.resolve_tolerance`).
    """
    if relative_tolerance is None:
        return None, rtol, atol
    try:
        relative_tolerance = resolve_tolerance(None, relative_tolerance)
    except SolverError as exc:
        raise SimulationConfigError(str(exc)) from None
    if mode == "continuous":
        return relative_tolerance, relative_tolerance, 1e-2 * relative_tolerance
    return relative_tolerance, rtol, atol


def run_grid(start_time: float, stop_time: float, step: float) -> Grid:
    """The communication points of a run: whole steps, the last shorter if needed.

    Parameters
    ----------
    start_time, stop_time, step : float
        The run's first and last time and its communication step [s] (checked by :func:`check_arguments`).

    Returns
    -------
    Grid
        From ``start_time`` to ``stop_time`` in :func:`grid_steps` steps.
    """
    n_steps, uniform = grid_steps(stop_time - start_time, step)
    return Grid(start_time, step, n_steps, stop_time, uniform)


def grid_steps(span: float, step: float) -> tuple[int, bool]:
    """The steps of ``step`` that cover ``span``, and whether they are whole.

    Parameters
    ----------
    span, step : float
        The run's length and its communication step [s], both positive.

    Returns
    -------
    tuple of (int, bool)
        ``(n, uniform)``: ``uniform`` when ``n`` steps make the span within 1e-9 of it, else the last of
        the ``n`` steps is shorter and ends at the span's end.
    """
    n_steps = step_count(span, step, "span of the run", error=SimulationConfigError)
    return (n_steps, True) if n_steps is not None else (math.ceil(span / step), False)


def record_layout(plant, controller) -> Layout:
    """The record's columns, and where the controller's measured roles and commands are in the plant's.

    Parameters
    ----------
    plant : Plant
        The plant (its ``output_roles``, ``input_roles`` and interface kind).
    controller : ControllerBlock
        The block (its ``measured_roles``, ``command_names`` and ``signal_names``).

    Returns
    -------
    Layout
        ``time``, the plant's outputs, then the controller's signals (``<name>_cmd`` where a signal has
        an output's name).

    Raises
    ------
    SimulationConfigError
        The plant has no output for a measured role, or the commands are not the plant's inputs
        (naming the laws a plant of its kind takes, :data:`LAWS_FOR_KIND`).
    """
    out_roles = tuple(plant.output_roles)
    missing = [r for r in controller.measured_roles if r not in out_roles]
    if missing:
        raise SimulationConfigError(f"plant {plant.path.name} has no output for role(s) {', '.join(missing)} "
                                    f"that the controller measures")
    cmds = tuple(controller.command_names)
    if set(cmds) != set(plant.input_roles):
        raise SimulationConfigError(f"controller commands ({', '.join(cmds)}) do not match the plant's inputs "
                                    f"({', '.join(plant.input_roles)}): a {plant.interface.kind} plant takes "
                                    f"{LAWS_FOR_KIND.get(plant.interface.kind, 'a law with those commands')}")
    sig = tuple(s if s not in out_roles else f"{s}_cmd" for s in controller.signal_names)
    return Layout(
        names=("time",) + out_roles + sig,
        meas_idx=column_index([out_roles.index(r) for r in controller.measured_roles]),
        cmd_perm=column_index([cmds.index(r) for r in plant.input_roles]),
        n_out=len(out_roles),
        n_sig=len(sig),
    )


def pose_start_values(plant, pose: Sequence[float] | None) -> dict[str, float]:
    """The start values that put the plant at ``pose``.

    Parameters
    ----------
    plant : Plant
        The plant (the variables of its ``x``, ``y``, ``theta`` outputs and their scales).
    pose : sequence of float or None
        ``(x, y, theta)`` in m, m, rad.

    Returns
    -------
    dict
        ``{variable name: start value}`` in the FMU's units; empty for no pose.

    Raises
    ------
    SimulationConfigError
        The pose is not three finite numbers, or a pose variable is calculated by the FMU (it cannot be set).
    """
    if pose is None:
        return {}
    pose = check_numbers(pose, "initial pose (x y theta)", n=3, error=SimulationConfigError)
    maps = {m.role: m for m in plant.interface.outputs}
    variable = getattr(plant, "variable", None)
    for r in POSE_ROLES:
        var = variable(maps[r].name) if variable is not None else None
        # FMI 2.0.4 / 3.0: an output without 'initial' is calculated; a calculated variable cannot be set
        initial = getattr(var, "initial", None) or ("calculated" if getattr(var, "causality", None) == "output" else None)
        if initial == "calculated":
            raise SimulationConfigError(f"{plant.path.name}: the initial pose cannot be set: variable '{var.name}' "
                                        f"(role {r}) is calculated by the FMU (initial=\"calculated\"); set the "
                                        f"FMU's own start-pose parameters through start values instead")
    return {maps[r].name: p / maps[r].scale for r, p in zip(POSE_ROLES, pose)}


def start_values_for(plant, start_values: dict[str, float] | None, pose: Sequence[float] | None) -> dict[str, float]:
    """The start values of a run by variable name, the pose's among them; the independent variable refused.

    Parameters
    ----------
    plant : Plant
        The plant (``find`` looks a name up, when it has one).
    start_values : dict or None
        ``simulate``'s ``start_values``.
    pose : sequence of float or None
        ``simulate``'s ``initial_pose`` (:func:`pose_start_values`; its values win).

    Returns
    -------
    dict
        ``{variable name: start value}``.

    Raises
    ------
    SimulationConfigError
        A name is the independent variable (time), refused before the run, not as a failure of it.
    """
    sv = dict(start_values or {}) | pose_start_values(plant, pose)
    find = getattr(plant, "find", None)
    for name in sv if find is not None else ():     # refused before the run, not as a failure of it
        if (found := find(name)) is not None and found[0].causality == "independent":
            raise SimulationConfigError(f"{plant.path.name}: '{name}' is the independent variable (time) and "
                                        f"takes no value: give the start time instead (start_time, --start-time)")
    return sv
