"""Plant adapter: one small object over any FMU (FMI 2.0 / 3.0, Model Exchange / Co-Simulation).

    plant = open_plant("fmus/Kinematic_ME3.fmu")
    plant.initialize({"x": -1.0, "y": -1.0})          # start values by FMU variable name
    xdot = plant.derivatives(0.0, plant.states(), u)   # Model Exchange
    plant.do_step(0.0, 1e-3, u); y = plant.outputs()   # Co-Simulation

Inputs ``u`` and outputs ``y`` are SI values ordered as the interface's roles
(:attr:`Plant.input_roles`, :attr:`Plant.output_roles`); the adapter converts units
and names through a :class:`~orchestrate.plant.interface.PlantInterface`. Knows nothing of
controllers. Buffers are allocated once, so a step allocates nothing on the Python
side beyond what ctypes needs.

Foreign FMUs (issue 13): Model Exchange events -- the event iteration after initialization and
at every event (:meth:`Plant.handle_event`), event indicators (:meth:`Plant.event_indicators`),
``nextEventTime`` (:attr:`Plant.next_event_time`), step events (:meth:`Plant.completed_step`) --
are driven by :func:`orchestrate.plant.events.step_with_events`; ``terminateSimulation`` raises
:class:`~orchestrate.plant.errors.PlantTerminated`; FMUs without states never see the state
functions; variables that are not scalar Float64 go through :mod:`orchestrate.plant.typed_io`, discrete
inputs of a Model Exchange FMU are written in event mode. An interface file, and the interface
guessed from the project's names, are checked against the FMU
(:func:`orchestrate.plant.interface.check_interface`).

Names (issue 22, :mod:`orchestrate.plant.variables`): every variable is reached under its own name
and its FMI 3 ``<Alias>`` names (one value reference); an element of an FMI 3 array under
``name[i,j]`` (1-based, row-major), the array's sizes those of its declaration (structural
parameters at their start values). String and Binary variables are not exchanged during a run:
they keep their start values or take one given before initialization (:meth:`Plant.set_values`).

fmpy's ``freeInstance()`` also unloads the shared library, so every
:meth:`Plant.initialize` creates a fresh fmpy object.

:class:`Plant` is written in three modules: this one (reading the FMU, the interface, the life cycle,
the role-ordered exchange, Co-Simulation), :mod:`orchestrate.plant.model_exchange` (its Model Exchange
base: states, derivatives, events) and :mod:`orchestrate.plant.variable_access` (its by-name base).
"""

from __future__ import annotations

import math
import shutil
import tempfile
import weakref
import zipfile
from ctypes import byref, c_double, c_uint32
from pathlib import Path
from typing import Mapping

import numpy as np
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Model, FMU2Slave, fmi2Boolean, fmi2Discard, fmi2Terminated
from fmpy.fmi3 import FMU3Model, FMU3Slave, fmi3Boolean

from orchestrate.errors import first_line
from orchestrate.plant.errors import FMICallError, PlantError, PlantTerminated
from orchestrate.plant.fmi_calls import NATIVE_CALLS, RAW_CALLS
from orchestrate.plant.interface import (InterfaceError, PlantInterface, check_interface, default_interface,
                                         load_interface)
from orchestrate.plant.model_exchange import ModelExchange, double_pointer
from orchestrate.plant.safety import check_fmu_archive
from orchestrate.plant.typed_io import FLOAT_TYPES, TypedValues, is_discrete
from orchestrate.plant.variable_access import VariableAccess
from orchestrate.plant.variables import VariableNames, dimension_parameters, element_names

__all__ = ["PlantError", "PlantTerminated", "Plant", "open_plant"]


class Plant(ModelExchange, VariableAccess):
    """An initialized-on-demand FMU plant with role-ordered SI inputs and outputs.

    Parameters
    ----------
    path : FMU file.
    interface : role mapping; ``None`` reads ``<fmu stem>.toml`` beside the FMU if it
        exists, else guesses from the project's own variable names.
    interface_type : ``"ME"``, ``"CS"`` or ``"auto"`` (ME when the FMU has it).
    """

    def __init__(self, path: str | Path, interface: PlantInterface | str | Path | None = None,
                 interface_type: str = "auto"):
        self.path = Path(path)
        if not self.path.is_file():
            raise PlantError(f"plant FMU not found: {self.path}")
        if not zipfile.is_zipfile(self.path):
            raise PlantError(f"not an FMU (not a zip archive): {self.path}")
        check_fmu_archive(self.path, interface_type=interface_type)
        try:
            md = read_model_description(str(self.path), validate=False)
        except Exception as exc:  # fmpy raises bare Exceptions for broken archives
            msg = first_line(exc)
            if isinstance(exc, KeyError):   # fmpy looks up value references by number while it reads
                msg = (f"modelDescription.xml refers to value reference {exc.args[0]!r}, which no variable has "
                       f"(a duplicate or missing valueReference?)")
            raise PlantError(f"not a readable FMU: {self.path}: {msg}") from None
        if md.fmiVersion.startswith("3"):     # FMI 3 value references are unique (FMI 2 allows aliases)
            owner: dict[int, str] = {}
            for v in md.modelVariables:
                if getattr(v, "alias", None) is not None:
                    continue                  # an <Alias> (fmpy lists it as a copy): its variable's reference
                if v.valueReference in owner:
                    raise PlantError(f"not a readable FMU: {self.path}: variables '{owner[v.valueReference]}' and "
                                     f"'{v.name}' share value reference {v.valueReference} (FMI 3 needs unique ones)")
                owner[v.valueReference] = v.name
        self.model_description = md
        self.fmi_version = md.fmiVersion
        self._v3 = md.fmiVersion.startswith("3")
        self.kind = self._choose_kind(md, interface_type)
        self._names = VariableNames(md)
        clocks = [v.name for v in md.modelVariables if v.type == "Clock"]
        if clocks:
            raise PlantError(f"{self.path.name}: FMI 3 clocks are not supported (clock variable '{clocks[0]}')")
        #: Structural parameter -> the arrays whose size it gives (kept at its start value).
        self._dimension_params = dimension_parameters(md)
        self._check_dimensions(md)
        # The continuous states in the order of the derivatives, an array's elements row-major.
        self.state_names: tuple[str, ...] = tuple(n for d in md.derivatives for n in
                                                  element_names(d.variable.derivative)) if self.kind == "ME" else ()
        self.nx = len(self.state_names)
        self.needs_completed_step = bool(self.kind == "ME" and md.modelExchange.needsCompletedIntegratorStep)
        #: Number of event indicators (Model Exchange; state events).
        self.nz = int(md.numberOfEventIndicators or 0) if self.kind == "ME" else 0
        #: Time of the next time event the FMU announced (inf: none); set by initialize and events.
        self.next_event_time = math.inf
        #: Set when an event changed the continuous states (re-read them with :meth:`states`).
        self.states_reset = False
        self._x_buf = np.zeros(self.nx)
        self._dx_buf = np.zeros(self.nx)
        self._z_buf = np.zeros(self.nz)
        if self.kind == "ME" and self.nx == 0:     # (no per-call test on the common path)
            self._load_time_and_states, self.state_derivatives = self._load_time, self._no_state_derivatives
        self._bind_interface(self._resolve_interface(interface))
        self._fmu = None
        #: Keep the FMU instance (and its loaded library) over :meth:`close`: the next
        #: :meth:`initialize` resets it (``fmi2Reset``/``fmi3Reset``) instead of loading the library and
        #: instantiating anew -- a sweep's per-run fixed cost paid once per worker.
        self.keep_instance = False
        self._kept = None
        self._unzip_dir = tempfile.mkdtemp(prefix="wmr-plant-")
        self._finalizer = weakref.finalize(self, shutil.rmtree, self._unzip_dir, True)
        with zipfile.ZipFile(self.path) as zf:
            zf.extractall(self._unzip_dir)

    # -- construction helpers -------------------------------------------------------
    def set_interface(self, interface: PlantInterface) -> None:
        """Use ``interface`` from now on, before :meth:`initialize` (the FMU read once: the model description,
        the archive's checks and its extracted files are kept). Used as given, like a
        :class:`~orchestrate.plant.interface.PlantInterface` passed to :func:`open_plant`.

        Parameters
        ----------
        interface : PlantInterface
            The role mapping, e.g. the plant's own with recorded variables appended
            (:func:`orchestrate.plant.record.recording_interface`).

        Raises
        ------
        PlantError
            The plant is initialized, or a role names no variable of the FMU (or one of the wrong causality).
        """
        if self._fmu is not None:
            raise PlantError(f"{self.path.name}: the interface cannot change while the FMU is initialized")
        self._bind_interface(interface)

    def _bind_interface(self, interface: PlantInterface) -> None:
        """The roles' value references, unit scales, buffers and typed I/O, and the hot methods they choose."""
        self.interface = interface
        self.input_roles = self.interface.input_roles
        self.output_roles = self.interface.output_roles
        in_refs = self._variables(self.interface.inputs, "input")
        out_refs = self._variables(self.interface.outputs, "output")
        in_vars, out_vars = [v for v, _ in in_refs], [v for v, _ in out_refs]
        self._in_vr = (c_uint32 * len(in_vars))(*[v.valueReference for v in in_vars])
        self._out_vr = (c_uint32 * len(out_vars))(*[v.valueReference for v in out_vars])
        # Variables that are not scalar Float64/Real, and discrete inputs of a Model Exchange FMU (set
        # in event mode), go through TypedValues; everything else takes the float fast path.
        disc = [k for k, v in enumerate(in_vars) if self.kind == "ME" and is_discrete(v)]
        cont = [k for k in range(len(in_vars)) if k not in disc]
        self._in_typed = bool(disc) or not _scalar_floats(in_refs)
        self._in_groups = tuple((np.array(idx, dtype=int), TypedValues([in_vars[k] for k in idx], self._v3,
                                                                       [in_refs[k][1] for k in idx]))
                                for idx in (cont, disc)) if self._in_typed else ()
        self._has_discrete_inputs = bool(disc)
        self._disc_last: np.ndarray | None = None
        self._out_io = None if _scalar_floats(out_refs) else TypedValues(out_vars, self._v3, [e for _, e in out_refs])
        self._in_scale = np.array([r.scale for r in self.interface.inputs])
        self._out_scale = np.array([r.scale for r in self.interface.outputs])
        self._has_inputs = len(self.interface.inputs) > 0
        self._in_si, self._out_si = bool(np.all(self._in_scale == 1)), bool(np.all(self._out_scale == 1))
        self._in_buf = np.zeros(len(self._in_vr))
        self._out_buf = np.zeros(len(self._out_vr))
        # Outputs that are states (under any of their names) are read from the state vector, not
        # through the FMU. (By name: FMI 2 value references are unique per type only.)
        out_names = [self._names.canonical(m.name) for m in self.interface.outputs]
        self._out_state_idx = np.array([self.state_names.index(n) for n in out_names]) \
            if out_names and all(n in self.state_names for n in out_names) else None
        # The hot methods stay those of a Float64 FMU; the others are bound in their place (no per-call
        # test on the common path). A new interface first drops the previous one's choice.
        for name in ("set_inputs", "outputs"):
            self.__dict__.pop(name, None)
        if self._in_typed:
            self.set_inputs = self._set_inputs_any_type
        if self._out_io is not None:
            self.outputs = self._outputs_any_type

    def _choose_kind(self, md, interface_type: str) -> str:
        has = {"ME": md.modelExchange is not None, "CS": md.coSimulation is not None}
        if interface_type == "auto":
            return "ME" if has["ME"] else "CS"
        if interface_type not in has:
            raise PlantError(f"interface type must be ME, CS or auto, got {interface_type!r}")
        if not has[interface_type]:
            raise PlantError(f"{self.path.name} has no {interface_type} interface")
        return interface_type

    def _resolve_interface(self, interface) -> PlantInterface:
        if isinstance(interface, PlantInterface):
            return interface        # built in code: used as given (files and the guessed default are checked)
        if interface is None:
            beside = self.path.with_suffix(".toml")
            if beside.is_file():
                interface = beside
        try:
            if interface is not None:
                return check_interface(load_interface(interface), self.model_description, self.kind)
            mv = self.model_description.modelVariables
            guessed = default_interface({v.name for v in mv}, {v.name for v in mv if v.causality == "input"})
            return check_interface(guessed, self.model_description, self.kind)
        except InterfaceError as exc:
            raise PlantError(f"{self.path.name}: {exc}") from None

    def _check_dimensions(self, md) -> None:
        """Refuse array sizes the adapter cannot hold fixed: a dimension given by a variable that is
        neither a structural parameter nor a constant."""
        for v in md.modelVariables:
            for dim in getattr(v, "dimensions", None) or ():
                ref = getattr(dim, "variable", None)
                if ref is not None and ref.causality != "structuralParameter" and ref.variability != "constant":
                    raise PlantError(f"{self.path.name}: array '{v.name}' takes a size from '{ref.name}', which is "
                                     f"{ref.causality} {ref.variability}, not a structural parameter or a constant")

    # -- life cycle ---------------------------------------------------------------
    @property
    def initialized(self) -> bool:
        """Whether an FMU instance is live (between :meth:`initialize` and :meth:`close`)."""
        return self._fmu is not None

    def initialize(self, start_values: Mapping[str, float] | None = None, start_time: float = 0.0,
                   tolerance: float | None = None) -> None:
        """(Re)instantiate the FMU -- or reset the instance kept by :attr:`keep_instance` -- apply start
        values (by FMU variable name) and initialize.

        Parameters
        ----------
        start_values : by FMU variable name (FMU units).
        start_time : [s].
        tolerance : the relative tolerance handed to the FMU at initialization (``fmi2SetupExperiment`` /
            ``fmi3EnterInitializationMode``): a Co-Simulation FMU's own integrator controls its error to
            it. None: not defined (the FMU uses its own default).
        """
        self.close()
        md = self.model_description
        v3 = self.fmi_version.startswith("3")
        fmu, self._kept = self._kept, None
        if fmu is not None:
            try:
                fmu.reset()
            except Exception:  # noqa: BLE001 -- a reset the FMU refuses: a fresh instance instead
                _free(fmu)
                fmu = None
        if fmu is None:
            cls = {("ME", True): FMU3Model, ("CS", True): FMU3Slave,
                   ("ME", False): FMU2Model, ("CS", False): FMU2Slave}[(self.kind, v3)]
            ident = (md.modelExchange if self.kind == "ME" else md.coSimulation).modelIdentifier
            token = md.instantiationToken if v3 else md.guid
            try:
                fmu = cls(guid=token, unzipDirectory=self._unzip_dir, modelIdentifier=ident, instanceName="plant")
                fmu.instantiate()
            except Exception as exc:
                raise PlantError(f"{self.path.name}: cannot load or instantiate: {first_line(exc)}") from None
        self._fmu = fmu
        self._v3 = v3
        self.next_event_time, self.states_reset, self._disc_last = math.inf, False, None
        for _, io in self._in_groups:
            io.bind(fmu._functions, fmu.component)
        if self._out_io is not None:
            self._out_io.bind(fmu._functions, fmu.component)
        try:
            if not v3:
                fmu.setupExperiment(tolerance=tolerance, startTime=start_time)
            if start_values:
                self.set_values(list(start_values), list(start_values.values()))
            if v3:
                fmu.enterInitializationMode(tolerance=tolerance, startTime=start_time)
            else:
                fmu.enterInitializationMode()
            fmu.exitInitializationMode()
            if self.kind == "ME":
                self._event_iteration(start_time)
                fmu.enterContinuousTimeMode()
                self._x_ptr, self._dx_ptr = double_pointer(self._x_buf), double_pointer(self._dx_buf)
                self._get_states = fmu.fmi3GetContinuousStates if v3 else fmu.fmi2GetContinuousStates
                self._completed = fmu.completedIntegratorStep
        except FMICallException as exc:
            raise PlantError(f"{self.path.name}: initialization failed: {exc}") from None
        for _, io in self._in_groups:
            if io.partial:                  # array inputs with elements no role writes: keep their values
                io.refresh()
        self._in_ptr, self._out_ptr = double_pointer(self._in_buf), double_pointer(self._out_buf)
        self._bind_hot_calls(fmu, v3)
        self.time = start_time

    def _bind_hot_calls(self, fmu, v3: bool) -> None:
        """The per-step FMI calls as raw ctypes functions with their argument tuples built once.

        fmpy's wrappers cost ~0.2 µs per call (logging hook, dict look-up) and ~0.9 µs per
        ``doStep`` (out-parameters allocated per call); the status is checked here instead.
        """
        fn, comp = fmu._functions, fmu.component
        nin, nout = len(self._in_vr), len(self._out_vr)

        def raw(attr: str):             # the function RAW_CALLS names for it (how a crash is named)
            return fn[RAW_CALLS[attr][int(v3)]]
        self._raw_set_in = (raw("_raw_set_in"), (comp, self._in_vr, nin, self._in_ptr) + ((nin,) if v3 else ()))
        self._raw_get_out = (raw("_raw_get_out"), (comp, self._out_vr, nout, self._out_ptr) + ((nout,) if v3 else ()))
        self._t_loaded = None
        if self.kind == "ME":
            self._raw_time = raw("_raw_time")
            self._raw_set_x = (raw("_raw_set_x"), (comp, self._x_ptr, self.nx))
            self._raw_get_dx = (raw("_raw_get_dx"), (comp, self._dx_ptr, self.nx))
            self._raw_get_z = (raw("_raw_get_z"), (comp, double_pointer(self._z_buf), self.nz))
        elif v3:
            flags = [fmi3Boolean() for _ in range(3)]
            self._cs_last_time = c_double()
            self._raw_step = raw("_raw_step")
            self._cs_flags = flags
            self._raw_step_tail = (fmi3Boolean(True), *(byref(f) for f in flags), byref(self._cs_last_time))
        else:
            self._raw_step = raw("_raw_step")
            self._raw_step_tail = (fmi2Boolean(1),)
        self._comp = comp

    def native_handles(self) -> dict:
        """What a C loop needs to make the per-step FMI calls itself (:mod:`orchestrate.cosim.native_loop`):
        the instance address, the loaded FMI functions, value references, unit scales (FMU value
        times scale = SI) and, for Model Exchange, the state index of each output (None if some
        output is not a state). A function the FMU does not export is None.

        Returns
        -------
        dict
            Addresses, FMI functions, value references and scales for the C loop.
        """
        self._require()
        fn, v3 = self._fmu._functions, self._v3
        keys = ("set_inputs", "get_outputs") + (("set_time", "set_states", "get_derivatives", "completed")
                                                if self.kind == "ME" else ("do_step",))
        return {"fmi3": v3, "instance": int(getattr(self._comp, "value", self._comp) or 0),
                "functions": {k: fn.get(NATIVE_CALLS[k][int(v3)]) for k in keys},
                "in_vr": list(self._in_vr), "out_vr": list(self._out_vr),
                "in_scale": self._in_scale.tolist(), "out_scale": self._out_scale.tolist(),
                "out_state_idx": None if self._out_state_idx is None else self._out_state_idx.tolist()}

    def native_loop_done(self, t: float) -> None:
        """A C loop drove the FMU up to time ``t``: forget the cached loaded time, set :attr:`time`.

        Parameters
        ----------
        t : float
            The time the C loop reached [s].
        """
        self._t_loaded = None
        self.time = t

    def _fail(self, function: str, status: int):
        raise FMICallError(function=function, status=status)

    def close(self) -> None:
        """Terminate and free the FMU instance (safe to call twice); with :attr:`keep_instance` the
        terminated instance is kept for the next :meth:`initialize` (:meth:`release` frees it)."""
        fmu, self._fmu = self._fmu, None
        if fmu is not None:
            try:
                fmu.terminate()
            except Exception:
                pass
            if self.keep_instance:
                self._kept = fmu
            else:
                fmu.freeInstance()

    def release(self) -> None:
        """Close, free an instance kept by :attr:`keep_instance` and remove the extracted FMU folder
        (the plant cannot be initialized again)."""
        self.close()
        fmu, self._kept = self._kept, None
        if fmu is not None:
            _free(fmu)
        self._finalizer()

    # -- signal exchange ------------------------------------------------------------
    def _require(self) -> None:
        if self._fmu is None:
            raise PlantError(f"{self.path.name}: plant used before initialize()")

    def set_inputs(self, u: np.ndarray) -> None:
        """Write role-ordered SI inputs (nothing to do for a plant without inputs, e.g. a closed loop).

        Parameters
        ----------
        u : ndarray
            The inputs in role order, SI units.
        """
        if not self._has_inputs:
            return
        if self._in_si:
            self._in_buf[:] = u
        else:
            np.divide(u, self._in_scale, out=self._in_buf)
        f, args = self._raw_set_in
        if status := f(*args):
            if status > 1:
                self._fail("SetFloat64/SetReal (inputs)", status)

    def _set_inputs_any_type(self, u: np.ndarray) -> None:
        """:meth:`set_inputs` of a plant with inputs that are not all continuous Float64 (bound in its place)."""
        values = np.asarray(u, dtype=float) if self._in_si else np.divide(u, self._in_scale)
        self._in_buf[:] = values
        self._set_inputs_typed(values)

    def outputs(self, out: np.ndarray | None = None) -> np.ndarray:
        """Read role-ordered SI outputs at the FMU's current point.

        Parameters
        ----------
        out : ndarray, optional
            The buffer to fill (a new one when None).

        Returns
        -------
        ndarray
            The outputs in role order, SI units.
        """
        f, args = self._raw_get_out
        if status := f(*args):
            if status > 1:
                self._fail("GetFloat64/GetReal (outputs)", status)
        if out is None:
            out = np.empty(len(self._out_vr))
        if self._out_si:
            out[:] = self._out_buf
        else:
            np.multiply(self._out_buf, self._out_scale, out=out)
        return out

    def _outputs_any_type(self, out: np.ndarray | None = None) -> np.ndarray:
        """:meth:`outputs` of a plant with outputs that are not all Float64 (bound in its place)."""
        self._out_io.read(self._out_buf)
        out = np.empty(len(self._out_vr)) if out is None else out
        return np.multiply(self._out_buf, self._out_scale, out=out)

    def input_snapshot(self) -> np.ndarray:
        """A copy of the input values last written (FMU units, role order): an integrator compares two
        snapshots to see whether the held inputs changed.

        Returns
        -------
        ndarray
        """
        return self._in_buf.copy()

    def native_blocker(self) -> str | None:
        """Why the C master loop cannot drive this plant (it does no event handling and exchanges
        Float64 only), or None. A requested ``completedIntegratorStep`` alone does not block it: the C
        loop calls it and stops with an error if the FMU then asks for event mode.

        Returns
        -------
        str or None
        """
        if self.kind == "ME" and (self.nz or self._has_discrete_inputs or math.isfinite(self.next_event_time)):
            return "the FMU has events (the native loop does not handle them)"
        if self._in_typed or self._out_io is not None:
            return "the FMU exchanges variables that are not Float64 (the native loop does not)"
        return None

    # -- Co-Simulation ----------------------------------------------------------------
    def do_step(self, t: float, h: float, u: np.ndarray) -> None:
        """Hold ``u`` and advance a Co-Simulation FMU from ``t`` to ``t + h``.

        Parameters
        ----------
        t : float
            The communication point [s].
        h : float
            The step [s].
        u : ndarray
            The inputs in role order, SI units, held over the step.
        """
        self.set_inputs(u)
        if status := self._raw_step(self._comp, t, h, *self._raw_step_tail):
            if status == fmi2Discard and not self._v3 and self._fmu.getBooleanStatus(fmi2Terminated):
                raise PlantTerminated(self.path.name, self._fmu.getRealStatus(2))   # fmi2LastSuccessfulTime
            if status > 1:
                self._fail("DoStep", status)
        if self._v3 and self._cs_flags[1].value:
            raise PlantTerminated(self.path.name, self._cs_last_time.value)
        self.time = t + h


def _scalar_floats(refs) -> bool:
    """Whether every ``(variable, element)`` is a scalar Float64/Real (the adapter's fast path)."""
    return all(v.type in FLOAT_TYPES and e is None for v, e in refs)


def _free(fmu) -> None:
    try:
        fmu.freeInstance()
    except Exception:  # noqa: BLE001 -- freeing a broken instance: nothing more to do
        pass


def open_plant(path: str | Path, interface: PlantInterface | str | Path | None = None,
               interface_type: str = "auto") -> Plant:
    """Open a plant FMU (see :class:`Plant`); raises :class:`PlantError` with a one-line cause.

    Parameters
    ----------
    path : str or Path
        The FMU file.
    interface : PlantInterface, str, Path or None
        The role mapping, or an interface TOML file; ``None`` reads ``<fmu stem>.toml`` beside the FMU
        if it exists, else takes the project's own variable names.
    interface_type : str
        ``"ME"``, ``"CS"`` or ``"auto"`` (ME when the FMU has it).

    Returns
    -------
    Plant
        The opened plant (instantiated on first use; close it with ``close()``).
    """
    return Plant(path, interface, interface_type)
