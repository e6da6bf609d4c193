"""SUNDIALS CVode over a Model Exchange plant: BDF with Newton iterations (dense direct linear solver,
difference-quotient Jacobian), error control to a relative tolerance, root finding on the FMU's
event indicators, a restart after every event and every change of the held inputs.

    cv = CVodeIntegrator(plant, rtol=1e-8)
    x = cv.advance(t, h, x)          # the plant's inputs written before; events handled inside

The SUNDIALS libraries are the ones fmpy ships (``fmpy.sundials``, SUNDIALS 7); the functions fmpy
does not bind (stop time, one-step mode, statistics) are bound here from the same libraries. The
absolute tolerance of each state is ``rtol`` times its nominal value (``GetNominalsOfContinuousStates``),
fmpy's rule. Over a communication step ``[t, t + h]`` (inputs held):

* the solver stops exactly at ``t + h`` and at the FMU's ``nextEventTime`` (``CVodeSetStopTime``);
* a sign change of an event indicator is a root of CVode's root function, located by CVode to about
  100 units of roundoff in ``t``; the solver returns at the root (the indicator changed sign there);
* for an FMU that needs ``completedIntegratorStep`` the solver runs in one-step mode and the FMU is
  told after every internal step (a step event ends it there);
* at any event the FMU enters event mode (:meth:`~orchestrate.plant.adapter.Plant.handle_event`), and
  CVode restarts from the states after the event (``CVodeReInit``: the BDF history is not valid across
  a discontinuity). A change of the inputs between communication steps restarts it too.

The right-hand side and the root function hand the FMU CVode's own vectors
(``Plant.state_derivatives_into``, ``Plant.event_indicators_into``: the FMU reads the states there and
writes the derivatives or the indicators there), the same FMI calls as the adapter's copying methods
make, about 1 µs a call less (``benchmarks/bench_adapter_step.py``). A Python exception inside a
callback (an FMI error status, Ctrl-C) makes the callback return a failure; CVode then returns and the
exception is raised again here.
"""

from __future__ import annotations

import math
from ctypes import CFUNCTYPE, POINTER, byref, c_double, c_int, c_long, c_void_p, cast

import numpy as np

from orchestrate.cosim.integrators.base import IndicatorsAtEnd, NoProgressError, SolverError
from orchestrate.plant.errors import PlantError
from orchestrate.plant.events import input_event

__all__ = ["CVodeIntegrator", "CVodeError"]

# SUNDIALS 7 constants (cvode.h)
_CV_BDF = 2
_CV_NORMAL, _CV_ONE_STEP = 1, 2
_CV_TSTOP_RETURN, _CV_ROOT_RETURN = 1, 2
_CV_TOO_MUCH_WORK = -1
_FLAGS = {-1: "too much work (the step limit was reached before the stop time)",
          -2: "too much accuracy requested", -3: "error test failed repeatedly or with |h| = hmin",
          -4: "the corrector failed to converge repeatedly or with |h| = hmin",
          -5: "the linear solver failed to initialize", -6: "the linear solver setup failed",
          -7: "the linear solve failed", -8: "the right-hand side failed",
          -9: "the right-hand side failed at the first call", -10: "the right-hand side failed repeatedly",
          -11: "the right-hand side failed unrecoverably", -12: "the root function failed",
          -27: "the output time is too close to the start time"}


class CVodeError(SolverError):
    """CVode could not advance the plant (its flag and message are in the text)."""


def _bind(lib, name, argtypes, restype=c_int):
    fn = getattr(lib, name)
    fn.argtypes, fn.restype = argtypes, restype
    return fn


class _Sundials:
    """The SUNDIALS functions this module calls, from fmpy's libraries (imported on first use)."""

    _loaded = None

    def __init__(self):
        from fmpy import sundials as sd     # loads SUNDIALS' shared libraries: only runs that use CVode pay
        from fmpy.sundials.libraries import sundials_core, sundials_cvode

        self.sd = sd
        mem = c_void_p
        self.SetStopTime = _bind(sundials_cvode, "CVodeSetStopTime", [mem, c_double])
        self.GetNumSteps = _bind(sundials_cvode, "CVodeGetNumSteps", [mem, POINTER(c_long)])
        self.GetNumRhsEvals = _bind(sundials_cvode, "CVodeGetNumRhsEvals", [mem, POINTER(c_long)])
        self.GetLastStep = _bind(sundials_cvode, "CVodeGetLastStep", [mem, POINTER(c_double)])
        self.SetMaxStep = _bind(sundials_cvode, "CVodeSetMaxStep", [mem, c_double])
        self.Free = _bind(sundials_cvode, "CVodeFree", [POINTER(c_void_p)], None)
        self.ContextFree = _bind(sundials_core, "SUNContext_Free", [POINTER(c_void_p)])
        self.ClearErrHandlers = _bind(sundials_core, "SUNContext_ClearErrHandlers", [c_void_p])
        self.NVDestroy = sd.N_VDestroy_Serial
        self.MatDestroy = _bind(sundials_core, "SUNMatDestroy", [c_void_p], None)
        self.LinSolFree = _bind(sundials_core, "SUNLinSolFree", [c_void_p])

    @classmethod
    def get(cls) -> "_Sundials":
        if cls._loaded is None:
            cls._loaded = cls()
        return cls._loaded


#: CVRhsFn / CVRootFn (cvode.h): int f(sunrealtype t, N_Vector y, N_Vector ydot, void *user_data)
_RHS = CFUNCTYPE(c_int, c_double, c_void_p, c_void_p, c_void_p)
_ROOT = CFUNCTYPE(c_int, c_double, c_void_p, POINTER(c_double), c_void_p)


class CVodeIntegrator:
    """CVode advancing a Model Exchange ``plant`` over communication steps (see the module docstring).

    Parameters
    ----------
    plant : an initialized :class:`~orchestrate.plant.adapter.Plant` (Model Exchange).
    rtol : relative tolerance (> 0).
    atol : absolute tolerance of every state; default ``rtol`` times each state's nominal value.
    max_steps : internal steps CVode may take to reach one stop time before the run ends as making
        no progress.
    max_events : events within one communication step before the model is reported as chattering.
    """

    name = "cvode"
    error_controlled = True

    def __init__(self, plant, rtol: float, atol: float | None = None, *, max_steps: int = 5000,
                 max_events: int = 1000):
        if not (math.isfinite(rtol) and rtol > 0):
            raise CVodeError(f"the relative tolerance must be a positive number, got {rtol}")
        self.plant, self.rtol, self.max_steps, self.max_events = plant, float(rtol), int(max_steps), max_events
        self._sun = S = _Sundials.get()
        sd = S.sd
        self.nx = plant.nx
        self._n = max(self.nx, 1)            # CVode needs a state: a model without states gets a dummy one
        self.nz = plant.nz
        self._ctx = c_void_p()
        self._mem = None
        self._y = self._abstol = self._A = self._LS = None
        self._exc: BaseException | None = None
        self._error_info = None
        self._vectors: dict[int, tuple[np.ndarray, object]] = {}
        self._no_states = np.zeros(0)           # a model without states: its indicators read no states
        if sd.SUNContext_Create(sd.SUN_COMM_NULL, byref(self._ctx)) != 0:
            raise CVodeError("CVode: cannot create a SUNDIALS context")
        try:
            self._y = sd.N_VNew_Serial(self._n, self._ctx)
            self._abstol = sd.N_VNew_Serial(self._n, self._ctx)
            self._yv = np.ctypeslib.as_array(sd.NV_DATA_S(self._y), (self._n,))
            tol = np.ctypeslib.as_array(sd.NV_DATA_S(self._abstol), (self._n,))
            tol[:] = (np.full(self._n, float(atol)) if atol is not None else
                      self.rtol * (np.abs(plant.state_nominals()) if self.nx else np.ones(1)))
            self._yv[:] = plant.states() if self.nx else 0.0
            self._mem = c_void_p(sd.CVodeCreate(_CV_BDF, self._ctx))
            self._rhs_cb, self._root_cb = _RHS(self._rhs), _ROOT(self._roots)
            self._err_cb = sd.SUNErrHandlerFn(self._on_error)
            S.ClearErrHandlers(self._ctx)       # SUNDIALS' own handler prints to stderr: the message is ours to give
            sd.SUNContext_PushErrHandler(self._ctx, self._err_cb, None)
            self._check(sd.CVodeInit(self._mem, cast(self._rhs_cb, sd.CVRhsFn), float(plant.time), self._y), "CVodeInit")
            self._check(sd.CVodeSVtolerances(self._mem, self.rtol, self._abstol), "CVodeSVtolerances")
            if self.nz:
                self._check(sd.CVodeRootInit(self._mem, self.nz, cast(self._root_cb, sd.CVRootFn)), "CVodeRootInit")
                self._check(sd.CVodeSetNoInactiveRootWarn(self._mem), "CVodeSetNoInactiveRootWarn")
            self._A = sd.SUNDenseMatrix(self._n, self._n, self._ctx)
            self._LS = sd.SUNLinSol_Dense(self._y, self._A, self._ctx)
            self._check(sd.CVodeSetLinearSolver(self._mem, self._LS, self._A), "CVodeSetLinearSolver")
            self._check(sd.CVodeSetMaxNumSteps(self._mem, self.max_steps), "CVodeSetMaxNumSteps")
        except BaseException:
            self.free()
            raise
        self._mode = _CV_ONE_STEP if plant.needs_completed_step else _CV_NORMAL
        self._tret = c_double()
        self._t = float(plant.time)
        self._x_last: np.ndarray | None = None        # the array advance returned last (CVode is at it)
        self._u_last = plant.input_snapshot()
        self.restarts = 0
        self._steps = self._rhs_evals = 0
        self._end = IndicatorsAtEnd(plant)

    # -- callbacks (run inside CVode: they must not raise) ---------------------------------------
    def _vector(self, address: int) -> tuple[np.ndarray, object]:
        """``(NumPy view, double *)`` of the data of the N_Vector at ``address`` (cached: CVode works on a
        few vectors): the view for Python, the pointer for the FMU."""
        vector = self._vectors.get(address)
        if vector is None:
            sd = self._sun.sd
            data = sd.NV_DATA_S(cast(c_void_p(address), sd.N_Vector))
            vector = self._vectors[address] = (np.ctypeslib.as_array(data, (self._n,)), data)
        return vector

    def _rhs(self, t, y, ydot, _):
        try:
            vectors = self._vectors
            dx = vectors.get(ydot) or self._vector(ydot)
            if self.nx:             # the FMU reads CVode's y and writes its ydot: no copies
                self.plant.state_derivatives_into(t, (vectors.get(y) or self._vector(y))[1], dx[1])
            else:
                dx[0][0] = 0.0
            return 0 if math.isfinite(sum(dx[0].tolist())) else 1     # 1: recoverable, CVode retries a smaller step
        except BaseException as exc:  # noqa: BLE001 -- re-raised after CVode returns
            self._exc = self._exc or exc
            return -1

    def _roots(self, t, y, gout, _):
        try:
            if self.nx:             # the FMU reads CVode's y and writes CVode's gout: no copies
                self.plant.event_indicators_into(t, (self._vectors.get(y) or self._vector(y))[1], gout)
                return 0
            z = self.plant.event_indicators(t, self._no_states)
            for k in range(self.nz):
                gout[k] = z[k]
            return 0
        except BaseException as exc:  # noqa: BLE001 -- re-raised after CVode returns
            self._exc = self._exc or exc
            return -1

    def _on_error(self, line, func, file, msg, code, err_user_data, ctx):
        self._error_info = (code, (func or b"").decode(errors="replace"), (msg or b"").decode(errors="replace"))

    # -- the step --------------------------------------------------------------------------
    def _check(self, flag: int, what: str) -> None:
        if flag < 0:
            raise CVodeError(f"CVode: {what} failed (flag {flag})")

    def _counters(self) -> tuple[int, int]:
        """CVode's step and right-hand-side counts since its last (re)initialization."""
        n, f = c_long(), c_long()
        self._sun.GetNumSteps(self._mem, byref(n))
        self._sun.GetNumRhsEvals(self._mem, byref(f))
        return n.value, f.value

    def _restart(self, t: float, x: np.ndarray) -> None:
        steps, rhs = self._counters()          # CVodeReInit sets them to zero: keep the totals
        self._steps += steps
        self._rhs_evals += rhs
        self._yv[:] = x if self.nx else 0.0
        self._check(self._sun.sd.CVodeReInit(self._mem, t, self._y), "CVodeReInit")
        self._t = t
        self.restarts += 1

    def _raise(self, flag: int, t: float):
        exc, self._exc = self._exc, None
        if exc is not None:
            raise exc
        info = self._error_info
        text = _FLAGS.get(flag, f"flag {flag}")
        detail = f": {info[2]}" if info and info[2] else ""
        if flag == _CV_TOO_MUCH_WORK:
            raise NoProgressError(f"no progress: CVode took {self.max_steps} steps without reaching the next stop "
                             f"from t = {t:.6g} s{detail}")
        raise CVodeError(f"CVode failed at t = {t:.6g} s: {text}{detail}")

    def inputs_written(self, t: float, x: np.ndarray) -> np.ndarray:
        """The states at ``t`` after the event the inputs just written cause, if they cause one (a relation
        of the inputs changed sign): call it before reading outputs that must show the new inputs."""
        x_new = self._end.consumed(t, input_event(self.plant, t, x, self._end.before(t)))
        if x_new is not x:
            self._x_last = None       # the states changed at t: the next advance restarts from them
        return x_new

    def advance(self, t: float, h: float, x: np.ndarray) -> np.ndarray:
        """The plant's continuous states at ``t + h`` from ``x`` at ``t``, the inputs held, through its events.

        Parameters
        ----------
        t : start of the step [s].
        h : length of the step [s] (> 0).
        x : the states at ``t`` (FMU units).

        Returns
        -------
        numpy.ndarray
            The states at ``t + h`` (after any event there).
        """
        plant, sun = self.plant, self._sun
        t_end = t + h
        eps = 1e-12 * max(1.0, abs(t_end))
        u = plant.input_snapshot()
        if x is not self._x_last or abs(t - self._t) > eps or not np.array_equal(u, self._u_last):
            x = input_event(plant, t, x, self._end.before(t))     # a relation of the inputs may have moved
            self._restart(t, x)        # new inputs (a discontinuity of the right-hand side) or new states
            self._u_last = u
        events = stalled = 0
        while True:
            due = plant.next_event_time <= t_end + eps      # a time event in this step (or at its end)
            t_stop = max(min(t_end, plant.next_event_time), self._t) if due else t_end
            state_event = False
            t_now = t_stop
            if t_stop > self._t:
                self._check(sun.SetStopTime(self._mem, t_stop), "CVodeSetStopTime")
                flag = sun.sd.CVode(self._mem, t_stop, self._y, byref(self._tret), self._mode)
                if flag < 0 or self._exc is not None:
                    self._raise(flag, self._t)
                state_event = flag == _CV_ROOT_RETURN
                if state_event or self._tret.value < t_stop - eps:   # a root, or one internal step (one-step mode)
                    t_now = self._tret.value
            stalled = stalled + 1 if t_now <= self._t else 0
            if stalled > self.max_events:     # e.g. a time event announced again at the time it was handled
                raise PlantError(f"{plant.path.name}: no progress at t = {t_now:.6g} s: the FMU asks to stop "
                                 f"there again and again (next event time {plant.next_event_time:.6g} s)")
            x_now = self._yv[:self.nx].copy()
            time_event = due and not state_event and t_now == t_stop
            step_event = plant.needs_completed_step and plant.completed_step(t_now, x_now)
            self._t = t_now
            if state_event or time_event or step_event:
                events += 1
                if events > self.max_events:
                    raise PlantError(f"{plant.path.name}: more than {self.max_events} events between "
                                     f"t = {t:.6g} s and {t_end:.6g} s (a chattering model?)")
                x_now = plant.handle_event(t_now, x_now)
                self._restart(t_now, x_now)
            if t_now >= t_end - eps:
                self._t = t_end
                self._x_last = x_now
                self._end.record(t_end, x_now)
                return x_now

    def statistics(self) -> dict[str, int | float]:
        """CVode's totals since the start: internal steps, right-hand-side evaluations (without the difference-quotient
        Jacobian's included), restarts, and the last internal step [s]."""
        if self._mem is None:
            return {"steps": self._steps, "rhs_evaluations": self._rhs_evals, "restarts": self.restarts}
        steps, rhs = self._counters()
        hl = c_double()
        self._sun.GetLastStep(self._mem, byref(hl))
        return {"steps": self._steps + steps, "rhs_evaluations": self._rhs_evals + rhs, "restarts": self.restarts,
                "last_step": hl.value}

    def free(self) -> None:
        """Release CVode's memory (safe to call twice)."""
        S = self._sun
        if self._mem is not None and self._mem.value:
            S.Free(byref(self._mem))
        self._mem = None
        if self._LS is not None:
            S.LinSolFree(self._LS)
            self._LS = None
        if self._A is not None:
            S.MatDestroy(self._A)
            self._A = None
        for name in ("_y", "_abstol"):
            v = getattr(self, name)
            if v is not None:
                S.NVDestroy(v)
                setattr(self, name, None)
        if self._ctx.value:
            S.ContextFree(byref(self._ctx))
            self._ctx = c_void_p()

    def __del__(self):
        try:
            self.free()
        except Exception:  # noqa: BLE001 -- at interpreter exit the libraries may be gone
            pass
