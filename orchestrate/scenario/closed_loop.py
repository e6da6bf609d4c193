"""The compiled engine: the Modelica closed loop ``WMR.Examples.KinematicClosedLoop`` run for a scenario.

    res = run_closed_loop_fmu(default_scenario(), variant="CS3")   # columns time + SIGNALS

Plant and regulator are one FMU (``WMR.Plants.Kinematic`` + ``WMR.Control.DixonRegulator``,
exported by the project's build). Its Model Exchange variants are integrated by scipy's DOP853
through :meth:`orchestrate.plant.adapter.Plant.derivatives` (the closed loop has no inputs),
its Co-Simulation variants stepped with ``doStep`` (their own error-controlled Dormand-Prince 5(4) inside,
at the FMU's default tolerance), from the C loop of
:func:`orchestrate.cosim.native_loop.run_fixed_inputs` when it can be built. ``run --engine
compiled`` and the toolchain comparison (:mod:`orchestrate.studies.toolchain`) both run it.
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path
from typing import Mapping

import numpy as np
from fmpy.fmi1 import FMICallException

from orchestrate.checks import whole_steps
from orchestrate.errors import WmrCosimError, first_line
from orchestrate.controllers.dixon.gains import DixonGains
from orchestrate.cosim.integrators import SolverError
from orchestrate.cosim.integrators.factory import make_integrator
from orchestrate.cosim.master import record_buffer, record_rows
from orchestrate.cosim.native_loop import native_support, run_fixed_inputs
from orchestrate.cosim.record import NonFiniteError
from orchestrate.plant.adapter import Plant
from orchestrate.plant.interface import PlantInterface, RoleMap
from orchestrate.results.result import SimulationResult
from orchestrate.scenario.project import ensure_project_fmu
from orchestrate.scenario.registry import controller_params
from orchestrate.scenario.scenario import PROJECT_FMU_DIR, Scenario
from orchestrate.scenario.schema import check_sensors

__all__ = ["ToolchainError", "SIGNALS", "CLOSED_LOOP_MODEL", "VARIANTS", "RTOL", "ATOL", "scenario_gains",
           "closed_loop_start_values", "closed_loop_fmu_path", "step_grid", "run_closed_loop_fmu", "stream_closed_loop_fmu"]

#: Signals compared: every signal the Python co-simulation of the kinematic plant records.
SIGNALS: tuple[str, ...] = ("x", "y", "theta", "v", "omega", "w", "z1", "z2", "zd1", "zd2", "delta_d", "V")

#: Short name (``fmus/<short>_<variant>.fmu``, ``DEFAULT_MODELS``) of the Modelica closed loop.
CLOSED_LOOP_MODEL = "KinematicClosedLoop"

#: Integration tolerances of both continuous-time runs (DOP853).
RTOL = 1e-10
ATOL = 1e-12

#: The closed loop's exported variants (``fmus/KinematicClosedLoop_<variant>.fmu``).
VARIANTS = ("ME3", "ME2", "CS3", "CS2")
_POSE = ("x0", "y0", "theta0")
_SETPOINT = ("x_d", "y_d", "theta_d")



class ToolchainError(WmrCosimError, ValueError):
    """The scenario cannot be run by both toolchains (wrong plant or controller, bad option): one-line cause."""


def scenario_gains(sc: Scenario):
    """The :class:`~.controllers.gains.DixonGains` of the scenario's ``[controller]`` table."""
    params = controller_params(sc)
    params.pop("compiled", None)       # the C kernel of the same law: same gains
    kind = params.pop("type", "dixon")
    if kind != "dixon":
        raise ToolchainError(f"the Modelica closed loop implements the 'dixon' controller only, "
                             f"the scenario asks for {kind!r}")
    try:
        return DixonGains(**params)
    except TypeError as exc:  # unknown gain name
        raise ToolchainError(f"controller 'dixon': {exc}") from None


def closed_loop_start_values(sc: Scenario) -> dict[str, float]:
    """FMU start values of ``KinematicClosedLoop`` for the scenario: pose, setpoint, gains.
    A scenario with a sensor is refused: the regulator inside the FMU reads the true pose."""
    if check_sensors(sc.sensors).active:
        raise ToolchainError("the Modelica closed loop has its regulator inside the FMU, with no sensor "
                             "between: remove the scenario's [sensors] table or use engine = python")
    values = dict(zip(_POSE, map(float, sc.initial)))
    values |= dict(zip(_SETPOINT, map(float, sc.setpoint)))
    values |= {k: float(v) for k, v in asdict(scenario_gains(sc)).items()}
    return values


def closed_loop_fmu_path(variant: str = "ME3", fmu_dir: str | Path | None = None) -> Path:
    """``<fmu_dir>/KinematicClosedLoop_<variant>.fmu``; in the project's ``fmus/`` a missing one is built."""
    if variant not in VARIANTS:
        raise ToolchainError(f"variant must be one of {', '.join(VARIANTS)}, got {variant!r}")
    path = Path(fmu_dir if fmu_dir is not None else PROJECT_FMU_DIR) / f"{CLOSED_LOOP_MODEL}_{variant}.fmu"
    path = ensure_project_fmu(path)
    if not path.is_file():
        raise ToolchainError(f"closed-loop FMU not found: {path} (run `wmr-cosim build`)")
    return path


def step_grid(sc: Scenario) -> tuple[int, float]:
    return whole_steps(sc.stop_time, sc.step, "stop time", error=ToolchainError), float(sc.step)


def _closed_loop_interface():
    return PlantInterface("closed_loop", (), tuple(RoleMap(n, n) for n in SIGNALS), "orchestrate.scenario.closed_loop")


def stream_closed_loop_fmu(sc: Scenario, sink, *, variant: str = "CS3", keep: bool = False) -> SimulationResult:
    """:func:`run_closed_loop_fmu` for ``run --engine compiled``: the rows go to ``sink`` (a
    :class:`~orchestrate.cosim.master.RecordSink`) through a buffer of one chunk, so memory does not
    depend on the stop time. The Co-Simulation variants on the C loop stream; anything else runs
    :func:`run_closed_loop_fmu` and hands its rows over, as does ``keep=True``. Returns the status, meta
    and the last row (all rows with ``keep``); the rows stop before the first non-finite one (status
    ``failed: non-finite values at t = ...``)."""
    n, h = step_grid(sc)
    path = closed_loop_fmu_path(variant)
    plant = Plant(path, _closed_loop_interface(), interface_type=variant[:2])
    sv = closed_loop_start_values(sc)
    meta = _meta(sc, path, variant, sv, h, RTOL, ATOL)
    names = ("time",) + SIGNALS
    if keep or variant[:2] != "CS" or native_support(plant, None) is not None:
        plant.close()
        res = run_closed_loop_fmu(sc, variant=variant)
        bad = ~np.all(np.isfinite(res.data), axis=1)
        rows = res.data[:int(np.argmax(bad))] if bad.any() else res.data
        sink.start(names, res.meta, len(res))
        for i in range(0, len(rows), sink.chunk_rows):
            sink.write(rows[i:i + sink.chunk_rows])
        status = res.status     # an FMI error or the solver's message, as the streaming path keeps it
        if status == "completed" and bad.any():
            status = f"failed: non-finite values at t = {res.data[len(rows), 0]:.6g} s"
        return SimulationResult(names, rows if keep else rows[-1:].copy(), res.meta, status)
    data = record_buffer(sink, min(n + 1, sink.chunk_rows), len(names))
    sink.start(names, meta, n + 1)
    done = record_rows(None, data, sink)
    status = "completed"
    try:
        plant.initialize(sv)
        run_fixed_inputs(plant, data, h, n, rows_done=done.rows_done, live=done.live)
    except NonFiniteError:
        status = f"failed: non-finite values at t = {done.n * h:.6g} s"   # the C loop stops at the first such row
    except FMICallException as exc:   # an FMI error status (e.g. the FMU's RK4 overflowed): rows so far kept
        status = f"failed: {first_line(exc)}"
    finally:
        plant.close()
        done.flush()        # also on a signal: the rows so far reach the sink
    last = data[(done.n - 1) % len(data):][:1].copy() if done.n else data[:0]
    return SimulationResult(names, last, meta, status)


def _meta(sc: Scenario, path: Path, variant: str, sv: dict, h: float, rtol: float, atol: float) -> dict:
    return {"plant": str(path), "toolchain": f"Modelica closed loop {variant}", "start_values": sv,
            "setpoint": [float(v) for v in sc.setpoint], "initial": list(sc.initial),
            "delta_min": sv["delta_min"], "step": h, "stop_time": float(sc.stop_time),
            "integrator": f"DOP853 rtol={rtol:g} atol={atol:g}" if variant[:2] == "ME" else "doStep (Dormand-Prince 5(4) inside, the FMU's default tolerance)"}


def run_closed_loop_fmu(sc: Scenario, *, variant: str = "ME3", fmu: str | Path | None = None,
                        start_values: Mapping[str, float] | None = None, rtol: float = RTOL,
                        atol: float = ATOL) -> SimulationResult:
    """Simulate ``KinematicClosedLoop`` for the scenario; columns ``time`` + :data:`SIGNALS`.

    ``variant="ME3"`` or ``"ME2"``: DOP853 (:mod:`orchestrate.cosim.integrators`, ``rtol``, ``atol``)
    from one communication point to the next, ``t_i = i * step``. ``"CS3"``/``"CS2"``: ``doStep`` of
    ``step`` seconds (the FMU's own error-controlled integrator inside), from the C loop of
    :func:`~orchestrate.cosim.native_loop.run_fixed_inputs` when it can be built. ``start_values`` override
    the ones :func:`closed_loop_start_values` derives from the scenario.
    """
    n, h = step_grid(sc)
    path = Path(fmu) if fmu is not None else closed_loop_fmu_path(variant)
    kind = variant[:2]
    plant = Plant(path, _closed_loop_interface(), interface_type=kind)
    sv = closed_loop_start_values(sc) | dict(start_values or {})
    grid = np.arange(n + 1) * h
    data = np.full((n + 1, 1 + len(SIGNALS)), np.nan)
    data[:, 0] = grid
    status = "completed"
    no_u = np.zeros(0)
    try:
        plant.initialize(sv)
        if kind == "ME":
            x = plant.states()
            integ = make_integrator("dop853", plant, rtol, atol)
            plant.outputs_at(0.0, x, no_u, out=data[0, 1:])
            try:
                for i in range(n):
                    x = integ.advance(grid[i], h, x)
                    plant.outputs_at(grid[i + 1], x, no_u, out=data[i + 1, 1:])
            except SolverError as exc:
                status = f"failed: {first_line(exc)}"
        else:
            try:
                if native_support(plant, None) is None:   # the same doStep/GetFloat64 loop in C, bit-identical
                    run_fixed_inputs(plant, data, h, n)
                else:
                    plant.outputs(out=data[0, 1:])
                    for i in range(n):
                        plant.do_step(grid[i], h, no_u)
                        plant.outputs(out=data[i + 1, 1:])
            except NonFiniteError:
                pass   # it stops at the first non-finite row, like the rows the caller checks for
            except FMICallException as exc:   # an FMI error status (e.g. the FMU's RK4 overflowed): rows so far kept
                status = f"failed: {first_line(exc)}"
    finally:
        plant.close()
    meta = _meta(sc, path, variant, sv, h, rtol, atol)
    return SimulationResult(("time",) + SIGNALS, data, meta, status)
