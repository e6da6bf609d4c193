r"""The master's sampled loop in C: FMI calls, the compiled Dixon kernel and the record in one C call.

    from orchestrate.cosim.master import simulate
    res = simulate(plant, CompiledDixonRegulator(gains), stop_time=30, step=1e-3, loop="native")

What :func:`orchestrate.cosim.master.simulate` does per communication step in Python -- read the plant
outputs, evaluate the controller, write the record row, check it for NaN/Inf, write the inputs,
``doStep`` (Co-Simulation) or four RK4 stages (Model Exchange), advance the oscillator phase --
done by a small C loop (``c/native_loop.c``, package data next to this module, linked with the
Dixon kernel's ``dixon_kernel.c``) over the FMU's own FMI functions (the addresses fmpy loaded) for a chunk of
rows per Python call (500 rows: Ctrl-C and the progress bar are served between chunks). The C is a
transcription of the Python loop, the same FMI calls in the same order and the same arithmetic
(RK4 stages, unit scaling, :mod:`~orchestrate.controllers.dixon.compiled`'s kernel, compiled
without fused multiply-adds), so the record is bit-identical to ``loop="python"`` (tested).

What runs natively: a :class:`~orchestrate.controllers.dixon.compiled.CompiledDixonRegulator`
(or no controller at all: fixed inputs, e.g. a closed-loop FMU without inputs -- ``run --engine
compiled``) on FMI 2 and FMI 3 plants, Co-Simulation or Model Exchange with the master's RK4, up
to :data:`MAX_VARS` inputs, outputs and states. Everything else (other controllers, DOP853,
continuous mode) stays on the Python loop; :func:`native_support` says why in one line.

Failures give the Python loop's exceptions and messages (the master keeps the rows computed so
far): ``FMICallError`` (fmpy's ``FMICallException``) for an FMI status above warning,
``PlantError`` when a Co-Simulation FMU asks to terminate, ``NonFiniteError`` naming the columns,
``MeasurementError`` for a non-finite pose, ``OverflowError`` from the kernel.
"""

from __future__ import annotations

import ctypes
import threading
from typing import Callable

import numpy as np

from orchestrate.controllers.dixon.compiled import kernel_sources
from orchestrate.controllers.dixon.regulator import MeasurementError
from orchestrate.cosim.record import NonFiniteError, check_row as _check_row
from orchestrate.plant.errors import FMICallError, PlantError, PlantTerminated
from orchestrate.plant.fmi_calls import NATIVE_CALLS
from orchestrate.native_build import (NativeBuildError, library_path, load_extension, python_extension_flags,
                                       python_include, read_c_source)

__all__ = ["MAX_VARS", "CHUNK_ROWS", "LIVE_SLOTS", "native_support", "ensure_built", "run_native",
           "run_fixed_inputs", "native_call_name", "NativeBuildError"]

MAX_VARS = 64
CHUNK_ROWS = 500

#: The loop's C file (package data, ``c/native_loop.c``), linked with the Dixon kernel's files.
LOOP_FILE = "native_loop.c"

_WHAT = "the native master loop"
_MODULE = "_wmr_native_loop"
R_OK, R_FMI, R_ROW, R_MEAS, R_CTRL, R_STATE, R_TERMINATE, R_STEP_EVENT = range(8)
_FMI_NAMES = ("SetFloat64/SetReal (inputs)", "GetFloat64/GetReal (outputs)", "DoStep", "SetTime",
              "SetContinuousStates", "GetContinuousStateDerivatives", "CompletedIntegratorStep")
_FUNCTIONS = ("set_inputs", "get_outputs", "do_step", "set_time", "set_states", "get_derivatives", "completed")
#: The live slots the C loop keeps (int64, ``live`` of :func:`run_native`): rows complete, and 1 + the
#: index in ``_FUNCTIONS`` of the FMI function it is calling (0: none) -- ``LIVE_ROWS``/``LIVE_CALL`` of the C.
LIVE_SLOTS = 2

_lock = threading.Lock()
_module: list = []


def ensure_built():
    """The extension module (compiled at first use, loaded once per process); NativeBuildError if not."""
    return _load()


def _load():
    """The extension module (compiled at first use, loaded once per process)."""
    with _lock:
        if not _module:
            if python_include() is None:
                raise NativeBuildError(f"cannot build {_WHAT}: Python.h not found (install the Python "
                                       "development headers, or use loop='python')")
            extra, tag = python_extension_flags()
            files = kernel_sources() | {LOOP_FILE: read_c_source(__package__, LOOP_FILE)}
            path = library_path(files, "native_loop", extra=extra, tag=tag, what=_WHAT)
            _module.append(load_extension(_MODULE, path, what=_WHAT))
        return _module[0]


def native_support(plant, controller, integrator: str = "rk4", mode: str = "sampled") -> str | None:
    """None when :func:`run_native` can run this plant and controller, else the reason (one line)."""
    if mode != "sampled":
        return f"the native loop runs the sampled mode only, not {mode!r}"
    if controller is not None:
        # the block says what it needs (orchestrate.controllers.block): its own loop note, else whether
        # it is the compiled Dixon kernel (kernel_parameters), the one law the C loop evaluates
        if (note := getattr(controller, "loop_note", None)):
            return note
        if not callable(getattr(controller, "kernel_parameters", None)):
            return f"the native loop runs the compiled Dixon regulator only (--compiled), not {type(controller).__name__}"
    blocker = getattr(plant, "native_blocker", None)
    if blocker is not None and (reason := blocker()) is not None:
        return reason
    if plant.kind == "ME" and integrator != "rk4":
        return f"the native loop integrates Model Exchange plants with rk4 only, not {integrator}"
    if max(len(plant.input_roles), len(plant.output_roles), plant.nx) > MAX_VARS:
        return f"the native loop handles at most {MAX_VARS} inputs, outputs and states"
    if python_include() is None:
        return "the native loop needs the Python development headers (Python.h) to compile"
    return None


def _address(fn) -> int:
    return ctypes.cast(fn, ctypes.c_void_p).value or 0


def native_call_name(slot: int, fmi3: bool) -> str | None:
    """The FMI function the live call slot ``slot`` names (``"fmi2DoStep"``, ...), None for 0 (no call)."""
    if not 0 < slot <= len(_FUNCTIONS):
        return None
    return NATIVE_CALLS[_FUNCTIONS[slot - 1]][int(fmi3)]


def _live_address(live) -> int:
    """The address of the writable buffer ``live`` (:data:`LIVE_SLOTS` int64 slots), 0 for None."""
    if live is None:
        return 0
    # from_buffer refuses a read-only buffer (TypeError) and a short one (ValueError)
    return ctypes.addressof((ctypes.c_int64 * LIVE_SLOTS).from_buffer(memoryview(live).cast("B")))


def _new_loop(plant, controller, lay, h: float, ncol: int, u0, live=None):
    """The C loop context for an initialized ``plant`` (its FMU functions, buffers and layout)."""
    mod = _load()
    h_ = plant.native_handles()
    fns = [_address(h_["functions"].get(k)) for k in _FUNCTIONS]
    needed = ("set_inputs", "get_outputs") + (("set_time", "set_states", "get_derivatives")
                                              + (("completed",) if plant.needs_completed_step else ())
                                              if plant.kind == "ME" else ("do_step",))
    missing = [k for k, a in zip(_FUNCTIONS, fns) if k in needed and not a]
    if missing:
        raise PlantError(f"{plant.path.name}: the native loop found no FMI function for {', '.join(missing)}")
    ctrl = None
    if controller is not None:
        meas = np.arange(lay.n_out)[lay.meas_idx].tolist()
        perm = np.arange(len(plant.input_roles))[lay.cmd_perm].tolist()
        ctrl = (controller.kernel_parameters(), float(controller.initial_state()[0]), meas, perm)
    x0 = plant.states().tolist() if plant.kind == "ME" else []
    return mod, mod.new_loop(int(plant.kind == "ME"), int(h_["fmi3"]), h_["instance"], fns, h_["in_vr"],
                             h_["out_vr"], h_["in_scale"], h_["out_scale"], h_["out_state_idx"],
                             int(plant.needs_completed_step), x0, list(u0), ctrl, float(h), ncol,
                             _live_address(live))


def _raise(code: int, detail: int, status: int, rows: int, plant, controller, lay, data, h: float) -> None:
    """The Python loop's exception for a C result code; ``rows`` rows are complete."""
    if code == R_FMI:
        name = _FMI_NAMES[detail]
        if name == "CompletedIntegratorStep":   # the Python loop calls it through fmpy, which names it so
            name = ("fmi3" if plant.fmi_version.startswith("3") else "fmi2") + name
        raise FMICallError(function=name, status=status)
    if code == R_ROW:
        _check_row(data[rows % len(data)], lay.names, rows * h)
        raise NonFiniteError(f"non-finite value at t = {rows * h:.6g} s")   # the row sum check would not name it
    if code == R_MEAS:
        y = data[rows % len(data), 1:1 + lay.n_out]
        # the block's own check of its measurement raises the Python loop's MeasurementError
        controller.signals(rows * h, y[lay.meas_idx], np.asarray(controller.initial_state(), dtype=float))
        raise MeasurementError(f"measured pose is not finite at t={rows * h!r}")   # a block that did not check
    if code == R_CTRL:
        raise OverflowError("math range error")
    t1 = rows * h    # the step from row rows-1 failed: its end time
    if code == R_STATE:
        raise NonFiniteError(f"non-finite plant state at t = {t1:.6g} s")
    if code == R_TERMINATE:
        raise PlantTerminated(plant.path.name, t1)
    if code == R_STEP_EVENT:
        raise PlantError(f"{plant.path.name}: the FMU asked for event mode after the integrator step to "
                         f"t = {t1:.6g} s, which the native loop does not handle: use loop = python")
    raise RuntimeError(f"native loop: unknown result code {code}")


def run_native(plant, controller, lay, data: np.ndarray, h: float, n_steps: int,
               rows_done: Callable[[int, float], None], u0=None,
               on_terminate: Callable[[int, float, np.ndarray], None] | None = None, live=None) -> None:
    """Fill the record as the master's sampled loop does: row ``i`` of ``lay.names`` into
    ``data[i % len(data)]`` (``data`` holds all ``n_steps + 1`` rows, or is a ring of chunks that
    ``rows_done`` empties when it is full).

    ``controller``: a ``CompiledDixonRegulator`` or None (inputs held at ``u0``, role order,
    default zeros). ``rows_done(n, t)`` is called after every chunk with the rows complete.
    ``on_terminate(rows, t, xc)``: when the FMU ends the simulation at ``t`` after ``rows`` rows, with
    the controller's state ``xc`` at the last row (the master writes the row at ``t``, as its Python loop
    does). ``live``: a writable buffer of :data:`LIVE_SLOTS` int64 values (e.g. shared with another
    process, :mod:`orchestrate.cosim.isolated`) that the C loop keeps at the rows complete and the FMI
    function it is calling, row by row and call by call. Raises the Python loop's exceptions; the rows
    before the failure are complete.
    """
    if u0 is None:
        u0 = np.zeros(len(plant.input_roles))
    mod, ctx = _new_loop(plant, controller, lay, h, data.shape[1], u0, live)
    rows, cap = 0, len(data)
    try:
        while rows < n_steps + 1:
            base = rows - rows % cap                     # the ring's row 0 is record row base
            end = min(rows + CHUNK_ROWS, n_steps + 1, base + cap)
            rows, code, detail, status, phi = mod.run(ctx, data, rows, end, n_steps, base)
            if rows:
                rows_done(rows, (rows - 1) * h)
            if code == R_TERMINATE and on_terminate is not None and rows:
                on_terminate(rows, rows * h, np.array([phi]) if controller is not None else np.zeros(0))
            if code != R_OK:
                _raise(code, detail, status, rows, plant, controller, lay, data, h)
    finally:
        plant.native_loop_done((rows - 1) * h if rows else 0.0)


def run_fixed_inputs(plant, data: np.ndarray, h: float, n_steps: int, u0=None,
                     rows_done: Callable[[int, float], None] | None = None, live=None) -> int:
    """Step an initialized plant with inputs held at ``u0`` (e.g. a closed-loop FMU without inputs),
    recording ``time`` + outputs in ``data``; returns the rows complete (raises and keeps ``live`` as
    :func:`run_native`)."""
    from types import SimpleNamespace

    lay = SimpleNamespace(names=("time",) + tuple(plant.output_roles), n_out=len(plant.output_roles),
                          meas_idx=None, cmd_perm=None)
    done: list[int] = [0]

    def tick(n: int, t: float) -> None:
        done[0] = n
        if rows_done is not None:
            rows_done(n, t)
    run_native(plant, None, lay, data, h, n_steps, tick, u0, live=live)
    return done[0]

