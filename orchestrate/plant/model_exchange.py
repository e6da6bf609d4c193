"""The plant's Model Exchange side: states, derivatives, outputs at a point, step and state events.

:class:`ModelExchange` is one of the bases of :class:`orchestrate.plant.adapter.Plant` (it is not used on
its own): the per-step calls of a Model Exchange FMU through the raw ctypes functions the adapter
binds (:data:`~orchestrate.plant.fmi_calls.RAW_CALLS`; :mod:`orchestrate.plant.fmi_calls` reads their
lines back from this file to name the FMI function a crash is in), the event iteration (FMI 2.0.4
section 3.2.3, FMI 3.0 section 3.2.1), event indicators, step events and discrete inputs set in
event mode. :func:`orchestrate.plant.events.step_with_events` drives them.
"""

from __future__ import annotations

import math
from ctypes import POINTER, c_double

import numpy as np

from orchestrate.docstrings import fill_doc
from orchestrate.plant.errors import PlantError, PlantTerminated

__all__ = ["ModelExchange", "MAX_EVENT_ITERATIONS", "double_pointer"]

#: The parameters the per-point methods share (:func:`orchestrate.docstrings.fill_doc`).
_POINT_DOC = {
    "t_x": """
    t : float
        Time [s].
    x : ndarray
        The continuous states (FMU units).
""",
    "u": """
    u : ndarray
        The inputs in role order, SI units.
""",
    "out": """
    out : ndarray, optional
        The buffer to fill.
""",
}

#: Bound on the discrete-state updates of one event iteration (Model Exchange).
MAX_EVENT_ITERATIONS = 100


def double_pointer(a: np.ndarray):
    """A ctypes ``double *`` to the data of the float64 array ``a`` (kept alive by the caller)."""
    return a.ctypes.data_as(POINTER(c_double))


class ModelExchange:
    """The Model Exchange methods of :class:`~orchestrate.plant.adapter.Plant` (a base class of it)."""

    def _event_iteration(self, t: float) -> bool:
        """Update the discrete states until the FMU needs no further update (event mode, FMI 2 and 3).

        Sets :attr:`next_event_time`; returns whether the continuous states' values changed;
        raises :class:`PlantTerminated` when the FMU asks to terminate.
        """
        update = self._fmu.updateDiscreteStates if self._v3 else self._fmu.newDiscreteStates
        changed = False
        for _ in range(MAX_EVENT_ITERATIONS):
            need, terminate, _, values_changed, time_defined, next_time = update()
            changed = changed or bool(values_changed)
            if terminate:
                raise PlantTerminated(self.path.name, t)
            if not need:
                break
        else:
            raise PlantError(f"{self.path.name}: the event iteration did not end after "
                             f"{MAX_EVENT_ITERATIONS} discrete-state updates (t = {t:.6g} s)")
        self.next_event_time = float(next_time) if time_defined else math.inf
        return changed

    def _set_inputs_typed(self, values: np.ndarray) -> None:
        """Inputs of other types than Float64, or discrete: continuous ones written directly; discrete
        ones of a Model Exchange FMU only when they change, in event mode, followed by the event
        iteration (FMI 2.0.4 section 3.2.3, FMI 3.0 section 3.2.1)."""
        (cidx, cio), (didx, dio) = self._in_groups
        if cio.n:
            cio.write(values[cidx])
        if not dio.n:
            return
        d = values[didx]
        if self._disc_last is not None and np.array_equal(d, self._disc_last):
            return
        self._disc_last = d.copy()
        t = self.time if self._t_loaded is None else self._t_loaded
        self._fmu.enterEventMode()
        dio.write(d)
        if self._event_iteration(t):
            self.states_reset = True
        self._fmu.enterContinuousTimeMode()

    def state_nominals(self) -> np.ndarray:
        """The nominal values of the continuous states (``GetNominalsOfContinuousStates``; ME only): the
        scale of each state's absolute tolerance. A nominal that is not a positive finite number is 1.

        Returns
        -------
        ndarray
            One nominal per state.
        """
        self._require()
        if self.nx == 0:
            return np.zeros(0)
        nominals = np.ones(self.nx)
        status = self._fmu.getNominalsOfContinuousStates(double_pointer(nominals), self.nx) or 0
        if status > 1:
            self._fail("GetNominalsOfContinuousStates", status)
        nominals[~(np.isfinite(nominals) & (nominals > 0))] = 1.0
        return nominals

    def states(self) -> np.ndarray:
        """The FMU's continuous state vector (ME only; FMU units, order of :attr:`state_names`).

        Returns
        -------
        ndarray
        """
        self.states_reset = False
        if self.nx == 0:
            return np.zeros(0)          # an FMU without states: fmi2GetContinuousStates(nx = 0) is not called
        if (status := self._get_states(self._fmu.component, self._x_ptr, self.nx) or 0) > 1:
            self._fail("GetContinuousStates", status)
        return self._x_buf.copy()

    def _load_time_and_states(self, t: float, x: np.ndarray) -> None:
        self._load_time(t, x)
        self._x_buf[:] = x
        f, args = self._raw_set_x
        if status := f(*args):
            if status > 1:
                self._fail("SetContinuousStates", status)

    def _load_time(self, t: float, x) -> None:
        """SetTime, when ``t`` moved (RK4's k2 and k3 share a time: one SetTime fewer per step); ``x`` is
        not read. Also :meth:`_load_time_and_states` of an FMU without states (bound in its place)."""
        if t != self._t_loaded:
            if status := self._raw_time(self._comp, t):
                if status > 1:
                    self._fail("SetTime", status)
            self._t_loaded = t

    def _no_state_derivatives(self, t: float, x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """:meth:`state_derivatives` of an FMU without states (bound in its place): loads the time."""
        self._load_time(t, x)
        return self._dx_buf.copy() if out is None else out

    def _load(self, t: float, x: np.ndarray, u: np.ndarray) -> None:
        self._load_time_and_states(t, x)
        self.set_inputs(u)

    @fill_doc(_POINT_DOC)
    def derivatives(self, t: float, x: np.ndarray, u: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """``xdot = f(t, x, u)`` of a Model Exchange FMU.

        Parameters
        ----------
        %(t_x)s
        %(u)s
        %(out)s

        Returns
        -------
        ndarray
            ``xdot``.
        """
        self.set_inputs(u)
        return self.state_derivatives(t, x, out)

    @fill_doc(_POINT_DOC)
    def state_derivatives(self, t: float, x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """``xdot = f(t, x, u)`` with the inputs last written by :meth:`set_inputs` (3 FMU calls).

        Parameters
        ----------
        %(t_x)s
        %(out)s

        Returns
        -------
        ndarray
            ``xdot``.
        """
        self._load_time_and_states(t, x)
        f, args = self._raw_get_dx
        if status := f(*args):
            if status > 1:
                self._fail("GetContinuousStateDerivatives", status)
        if out is None:
            return self._dx_buf.copy()
        out[:] = self._dx_buf
        return out

    def state_derivatives_into(self, t: float, x, dx) -> None:
        """:meth:`state_derivatives` between two C arrays of :attr:`nx` doubles (the same 3 FMU calls):
        the FMU reads ``x`` and writes ``dx`` itself, without the two copies through the adapter's buffers.
        CVode's right-hand side (:mod:`orchestrate.cosim.integrators.cvode`), on its own vectors.

        Parameters
        ----------
        t : float
            The time [s].
        x, dx : ctypes pointer to double
            The states (FMU units, order of :attr:`state_names`) and where ``xdot`` goes.
        """
        self._load_at(t, x)
        get_dx = self._raw_get_dx[0]
        if status := get_dx(self._comp, dx, self.nx):
            if status > 1:
                self._fail("GetContinuousStateDerivatives", status)

    def event_indicators_into(self, t: float, x, z) -> None:
        """:meth:`event_indicators` from and into C arrays (``x``: :attr:`nx` doubles, ``z``: :attr:`nz`),
        an FMU with states (CVode's root function, on its own vectors).

        Parameters
        ----------
        t : float
            The time [s].
        x, z : ctypes pointer to double
            The states (FMU units) and where the indicators go.
        """
        self._load_at(t, x)
        get_z = self._raw_get_z[0]
        if (status := get_z(self._comp, z, self.nz)) > 1:
            self._fail("GetEventIndicators", status)

    def _load_at(self, t: float, x) -> None:
        """SetTime (when ``t`` moved, :meth:`_load_time`) and SetContinuousStates from the C array ``x``."""
        self._load_time(t, x)
        set_x = self._raw_set_x[0]
        if status := set_x(self._comp, x, self.nx):
            if status > 1:
                self._fail("SetContinuousStates", status)

    @fill_doc(_POINT_DOC)
    def outputs_at(self, t: float, x: np.ndarray, u: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Role-ordered SI outputs ``y = g(t, x, u)`` of a Model Exchange FMU.

        When every output role is a state, the outputs are taken from ``x`` (no FMU call).

        Parameters
        ----------
        %(t_x)s
        %(u)s
        %(out)s

        Returns
        -------
        ndarray
            The outputs in role order, SI units.
        """
        if self._out_state_idx is not None:
            if out is None:
                out = np.empty(len(self._out_state_idx))
            np.take(x, self._out_state_idx, out=out)
            if not self._out_si:
                out *= self._out_scale
            return out
        self._load(t, x, u)
        return self.outputs(out)

    @fill_doc(_POINT_DOC)
    def completed_step(self, t: float, x: np.ndarray) -> bool:
        """Tell a Model Exchange FMU an integrator step to ``(t, x)`` is complete; return whether it asks
        for event mode (a step event). Raises :class:`PlantTerminated` if it asks to terminate.

        Parameters
        ----------
        %(t_x)s

        Returns
        -------
        bool
            Whether the FMU asks for event mode.
        """
        self._load_time_and_states(t, x)
        enter, terminate = self._completed()
        if terminate:
            raise PlantTerminated(self.path.name, t)
        return bool(enter)

    @property
    def has_discrete_inputs(self) -> bool:
        """Whether some input of a Model Exchange FMU is discrete (set in event mode only)."""
        return self._has_discrete_inputs

    @property
    def has_events(self) -> bool:
        """Whether a Model Exchange FMU can have events: event indicators, discrete inputs, a
        requested ``completedIntegratorStep`` or an announced time event (known after :meth:`initialize`)."""
        return self.kind == "ME" and bool(self.nz or self._has_discrete_inputs or self.needs_completed_step
                                          or math.isfinite(self.next_event_time))

    @fill_doc(_POINT_DOC)
    def event_indicators(self, t: float, x: np.ndarray) -> np.ndarray:
        """The event indicators ``z(t, x)`` with the inputs last written (a copy).

        Parameters
        ----------
        %(t_x)s

        Returns
        -------
        ndarray
        """
        self._load_time_and_states(t, x)
        if self.nz:
            f, args = self._raw_get_z
            if (status := f(*args)) > 1:
                self._fail("GetEventIndicators", status)
        return self._z_buf.copy()

    @fill_doc(_POINT_DOC)
    def handle_event(self, t: float, x: np.ndarray) -> np.ndarray:
        """Event mode at ``(t, x)``: the event iteration until no discrete state changes, back to
        continuous-time mode; returns the states after the event (``x`` itself when unchanged).

        Parameters
        ----------
        %(t_x)s

        Returns
        -------
        ndarray
            The states after the event.
        """
        self._load_time_and_states(t, x)
        self._fmu.enterEventMode()
        changed = self._event_iteration(t)
        self._fmu.enterContinuousTimeMode()
        self._t_loaded = None
        self.time = t
        return self.states() if changed else x
