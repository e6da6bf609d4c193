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
"""

from __future__ import annotations

import math
import shutil
import tempfile
import weakref
import zipfile
from ctypes import POINTER, byref, c_double, c_uint32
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
from orchestrate.plant.safety import check_fmu_archive
from orchestrate.plant.typed_io import (FLOAT_TYPES, TEXT_TYPES, TypedValues, is_discrete, start_number,
                                        start_numbers, unsupported, value_numbers)
from orchestrate.plant.variables import (VariableNameError, VariableNames, base_variable, dimension_parameters,
                                         element_names, shape, size)

__all__ = ["PlantError", "PlantTerminated", "Plant", "open_plant"]


#: Bound on the discrete-state updates of the initial event iteration (Model Exchange).
_MAX_EVENT_ITERATIONS = 100


def _as_ptr(a: np.ndarray):
    return a.ctypes.data_as(POINTER(c_double))


class Plant:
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

    def find(self, name: str):
        """``(variable, element)`` for ``name`` (:class:`~orchestrate.plant.variables.VariableNames`), None if absent.

        Parameters
        ----------
        name : str
            A variable name (an FMI 3 alias, an array element ``name[i,j]``).

        Returns
        -------
        tuple or None
            ``(variable, element)``, None if the FMU has no such variable.
        """
        try:
            return self._names.find(name)
        except VariableNameError as exc:
            raise PlantError(f"{self.path.name}: {exc}") from None

    def _variables(self, maps, direction: str) -> list:
        """``(variable, element)`` per role of ``maps``; one line naming the role for what cannot play it."""
        out = []
        for m in maps:
            found = self.find(m.name)
            if found is None:
                raise PlantError(f"{self.path.name} lacks variable '{m.name}' needed for {direction} role '{m.role}'")
            var, element = found
            why = unsupported(var, self._v3)
            if why and direction == "output" and var.type in TEXT_TYPES:
                why = f"is of type {var.type}: the record holds numbers, so {var.type} outputs are left out"
            if why is None and shape(var) and element is None:
                why = (f"is an array of {size(var)} elements (shape {'x'.join(map(str, shape(var)))}): map the "
                       f"role to one element, e.g. '{element_names(var)[0]}'")
            if why:
                raise PlantError(f"{self.path.name}: variable '{m.name}' for {direction} role '{m.role}' {why}")
            out.append((var, element))
        return out

    # -- life cycle ---------------------------------------------------------------
    def variable(self, name: str):
        """The fmpy ``ModelVariable`` called ``name`` -- also an FMI 3 alias name, and an array's element
        name ``name[i,j]`` (its array) -- PlantError if absent.

        Parameters
        ----------
        name : str
            A variable name (an FMI 3 alias, an array element ``name[i,j]``).

        Returns
        -------
        fmpy.model_description.ScalarVariable
        """
        return self.resolve(name)[0]

    def resolve(self, name: str):
        """``(variable, element)`` for ``name``: ``element`` the row-major index of an array element
        named ``name[i,j]``, None for a scalar or a whole array (PlantError if absent).

        Parameters
        ----------
        name : str
            A variable name (an FMI 3 alias, an array element ``name[i,j]``).

        Returns
        -------
        tuple
            ``(variable, element)``; ``element`` None for a scalar or a whole array.
        """
        found = self.find(name)
        if found is None:
            raise PlantError(f"{self.path.name} lacks variable '{name}'")
        return found

    @property
    def initialized(self) -> bool:
        """Whether an FMU instance is live (between :meth:`initialize` and :meth:`close`)."""
        return self._fmu is not None

    def start_value(self, name: str) -> float:
        """The start value the FMU declares for variable ``name`` (a parameter's default, a state's initial value).

        Parameters
        ----------
        name : str
            The variable.

        Returns
        -------
        float
        """
        var, element = self.resolve(name)
        if shape(var) and element is None:
            raise PlantError(f"{self.path.name}: variable '{name}' is an array: name one element, e.g. "
                             f"'{element_names(var)[0]}'")
        value = start_number(var, element)
        if value is None:
            raise PlantError(f"{self.path.name}: variable '{name}' has no start value")
        return value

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
                self._x_ptr, self._dx_ptr = _as_ptr(self._x_buf), _as_ptr(self._dx_buf)
                self._get_states = fmu.fmi3GetContinuousStates if v3 else fmu.fmi2GetContinuousStates
                self._completed = fmu.completedIntegratorStep
        except FMICallException as exc:
            raise PlantError(f"{self.path.name}: initialization failed: {exc}") from None
        for _, io in self._in_groups:
            if io.partial:                  # array inputs with elements no role writes: keep their values
                io.refresh()
        self._in_ptr, self._out_ptr = _as_ptr(self._in_buf), _as_ptr(self._out_buf)
        self._bind_hot_calls(fmu, v3)
        self.time = start_time

    def _event_iteration(self, t: float) -> bool:
        """Update the discrete states until the FMU needs no further update (event mode, FMI 2 and 3).

        Sets :attr:`next_event_time`; returns whether the continuous states' values changed;
        raises :class:`PlantTerminated` when the FMU asks to terminate.
        """
        update = self._fmu.updateDiscreteStates if self._v3 else self._fmu.newDiscreteStates
        changed = False
        for _ in range(_MAX_EVENT_ITERATIONS):
            need, terminate, _, values_changed, time_defined, next_time = update()
            changed = changed or bool(values_changed)
            if terminate:
                raise PlantTerminated(self.path.name, t)
            if not need:
                break
        else:
            raise PlantError(f"{self.path.name}: the event iteration did not end after "
                             f"{_MAX_EVENT_ITERATIONS} discrete-state updates (t = {t:.6g} s)")
        self.next_event_time = float(next_time) if time_defined else math.inf
        return changed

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
            self._raw_get_z = (raw("_raw_get_z"), (comp, _as_ptr(self._z_buf), self.nz))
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

    def _typed(self, refs) -> TypedValues:
        """A bound :class:`TypedValues` over ``(variable, element)`` pairs."""
        io = TypedValues([v for v, _ in refs], self._v3, [e for _, e in refs])
        io.bind(self._fmu._functions, self._fmu.component)
        return io

    def _scalar(self, name: str):
        """``(variable, element)`` of a name that must stand for one number (an element of an array)."""
        var, element = self.resolve(name)
        if why := unsupported(var, self._v3):
            raise PlantError(f"{self.path.name}: variable '{name}' {why}")
        if shape(var) and element is None:
            raise PlantError(f"{self.path.name}: variable '{name}' is an array: name its elements, e.g. "
                             f"'{element_names(var)[0]}'")
        return var, element

    def set_values(self, names: list[str], values) -> None:
        """Write FMU variables by name, each with its own type's FMI function: start values before
        initialization, parameters, inputs outside a run.

        A value is a number in FMU units (booleans 0/1 or ``true``/``false``); an FMI 3 array takes all
        its elements, row-major, as a sequence or as one text of numbers separated by spaces (fmpy's
        form; not by element name); a String its text; a Binary its bytes or their hex digits (fmpy's
        form). Two names of one variable (an alias) given different values, an element name, and a
        structural parameter away from its start value (it sizes arrays) are refused in one line.

        Parameters
        ----------
        names : list of str
            Variable names.
        values : sequence
            One value per name (an array as a sequence, a String as text, a Binary as bytes).
        """
        names, values = list(names), list(values)
        refs, numbers, texts, given = [], [], [], {}
        for name, value in zip(names, values):
            var, element = self.resolve(name)
            base = base_variable(var)
            if var.causality == "independent":       # FMI 3's time: no FMU takes it as a value
                raise PlantError(f"{self.path.name}: '{name}' is the independent variable (time) and takes no "
                                 f"value: give the start time instead (start_time, --start-time)")
            if element is not None:
                raise PlantError(f"{self.path.name}: '{name}' is an element of the array '{var.name}': give the "
                                 f"whole array ({size(var)} values, row-major, as fmpy takes them)")
            if var.type in TEXT_TYPES:
                vals = [value if isinstance(value, (bytes, bytearray)) else str(value)]
            elif why := unsupported(var, self._v3):
                raise PlantError(f"{self.path.name}: variable '{name}' {why}")
            else:
                try:
                    vals = value_numbers(var, value)
                except ValueError as exc:
                    raise PlantError(f"{self.path.name}: value of '{name}': {exc}") from None
            key = (base.type, base.valueReference)
            if key in given and given[key][1] != vals:
                first, _, first_value, first_base = given[key]
                raise PlantError(f"{self.path.name}: '{first}' and '{name}' name one variable ('{first_base}') "
                                 f"but are given different values ({first_value!r}, {value!r})")
            given.setdefault(key, (name, vals, value, base.name))
            if var.type in TEXT_TYPES:
                texts.append((name, var, value))
            elif base.name in self._dimension_params:
                if vals != start_numbers(base):
                    raise PlantError(f"{self.path.name}: '{name}' is a structural parameter that sizes "
                                     f"{', '.join(repr(a) for a in self._dimension_params[base.name])}; it stays at "
                                     f"its start value {base.start} (changing array sizes is not supported)")
            else:
                refs += [(var, k if shape(var) else None) for k in range(len(vals))]
                numbers += vals
        if refs:
            self._typed(refs).write(np.array(numbers, dtype=float))
        for name, var, value in texts:
            self._set_text(name, var, value)

    def _set_text(self, name: str, var, value) -> None:
        """Set a String (text) or Binary (bytes, or their hex digits) variable through fmpy."""
        try:
            if var.type == "String":
                self._fmu.setString([var.valueReference], [str(value)])
            else:
                data = bytes(value) if isinstance(value, (bytes, bytearray)) else bytes.fromhex(str(value))
                self._fmu.setBinary([var.valueReference], [data])
        except ValueError:
            raise PlantError(f"{self.path.name}: value of Binary '{name}': {value!r} is not hex digits "
                             f"(fmpy's form, e.g. '0a0b0c')") from None
        except FMICallException as exc:
            raise PlantError(f"{self.path.name}: setting {var.type} '{name}' failed: {exc}") from None

    def get_values(self, names: list[str]) -> np.ndarray:
        """Raw values of FMU variables by name (FMU units; booleans 0/1; array elements by
        ``name[i,j]``), e.g. parameters after initialization.

        Parameters
        ----------
        names : list of str
            Variable names.

        Returns
        -------
        ndarray
            One value per name, FMU units.
        """
        out = np.empty(len(names))
        self._typed([self._scalar(n) for n in names]).read(out)
        return out

    @property
    def provides_directional_derivatives(self) -> bool:
        """The interface's ``providesDirectionalDerivatives`` (FMI 3) / ``providesDirectionalDerivative``
        (FMI 2) flag, read from the XML.

        fmpy 0.3.32 parses only FMI 2's spelling ``providesDirectionalDerivative``.
        """
        import xml.etree.ElementTree as ET

        root = ET.fromstring(zipfile.ZipFile(self.path).read("modelDescription.xml"))
        elem = root.find("ModelExchange" if self.kind == "ME" else "CoSimulation")
        flag = elem.get("providesDirectionalDerivatives", elem.get("providesDirectionalDerivative", "false"))
        return flag == "true"

    def directional_derivative(self, unknowns: list[str], knowns: list[str], seed: np.ndarray) -> np.ndarray:
        """``fmi3GetDirectionalDerivative`` / ``fmi2GetDirectionalDerivative`` at the FMU's current
        point: d(unknowns)/d(knowns) · seed.

        Names are FMU variable names (for states' derivatives use the derivative
        variable's name, e.g. ``der(x)``). Raw FMU units.

        Parameters
        ----------
        unknowns : list of str
            Output or derivative variables.
        knowns : list of str
            State, input or parameter variables.
        seed : ndarray
            One entry per known.

        Returns
        -------
        ndarray
            One entry per unknown.
        """
        self._require()
        if not self.provides_directional_derivatives:
            raise PlantError(f"{self.path.name} does not provide directional derivatives")
        vr_u = [self._scalar_vr(n) for n in unknowns]
        vr_k = [self._scalar_vr(n) for n in knowns]
        return np.array(self._fmu.getDirectionalDerivative(vr_u, vr_k, list(map(float, seed))))

    def _scalar_vr(self, name: str) -> int:
        var, element = self._scalar(name)
        if element is not None:
            raise PlantError(f"{self.path.name}: directional derivatives of array elements ('{name}') are not supported")
        return var.valueReference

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

    # -- Model Exchange ---------------------------------------------------------------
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
        status = self._fmu.getNominalsOfContinuousStates(_as_ptr(nominals), self.nx) or 0
        if status > 1:
            self._fail("GetNominalsOfContinuousStates", status)
        nominals[~(np.isfinite(nominals) & (nominals > 0))] = 1.0
        return nominals

    def input_snapshot(self) -> np.ndarray:
        """A copy of the input values last written (FMU units, role order): an integrator compares two
        snapshots to see whether the held inputs changed.

        Returns
        -------
        ndarray
        """
        return self._in_buf.copy()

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
        if t != self._t_loaded:         # RK4's k2 and k3 share a time: one SetTime fewer per step
            if status := self._raw_time(self._comp, t):
                if status > 1:
                    self._fail("SetTime", status)
            self._t_loaded = t
        self._x_buf[:] = x
        f, args = self._raw_set_x
        if status := f(*args):
            if status > 1:
                self._fail("SetContinuousStates", status)

    def _load_time(self, t: float, x: np.ndarray) -> None:
        """:meth:`_load_time_and_states` of an FMU without states (bound in its place): the time only."""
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

    def derivatives(self, t: float, x: np.ndarray, u: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """``xdot = f(t, x, u)`` of a Model Exchange FMU.

        Parameters
        ----------
        t : float
            Time [s].
        x : ndarray
            The continuous states (FMU units).
        u : ndarray
            The inputs in role order, SI units.
        out : ndarray, optional
            The buffer to fill.

        Returns
        -------
        ndarray
            ``xdot``.
        """
        self.set_inputs(u)
        return self.state_derivatives(t, x, out)

    def state_derivatives(self, t: float, x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """``xdot = f(t, x, u)`` with the inputs last written by :meth:`set_inputs` (3 FMU calls).

        Parameters
        ----------
        t : float
            Time [s].
        x : ndarray
            The continuous states (FMU units).
        out : ndarray, optional
            The buffer to fill.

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

    def outputs_at(self, t: float, x: np.ndarray, u: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Role-ordered SI outputs ``y = g(t, x, u)`` of a Model Exchange FMU.

        When every output role is a state, the outputs are taken from ``x`` (no FMU call).

        Parameters
        ----------
        t : float
            Time [s].
        x : ndarray
            The continuous states (FMU units).
        u : ndarray
            The inputs in role order, SI units.
        out : ndarray, optional
            The buffer to fill.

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

    def completed_step(self, t: float, x: np.ndarray) -> bool:
        """Tell a Model Exchange FMU an integrator step to ``(t, x)`` is complete; return whether it asks
        for event mode (a step event). Raises :class:`PlantTerminated` if it asks to terminate.

        Parameters
        ----------
        t : float
            Time [s].
        x : ndarray
            The continuous states (FMU units).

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

    # -- events (Model Exchange) ---------------------------------------------------------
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

    def event_indicators(self, t: float, x: np.ndarray) -> np.ndarray:
        """The event indicators ``z(t, x)`` with the inputs last written (a copy).

        Parameters
        ----------
        t : float
            Time [s].
        x : ndarray
            The continuous states (FMU units).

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

    def handle_event(self, t: float, x: np.ndarray) -> np.ndarray:
        """Event mode at ``(t, x)``: the event iteration until no discrete state changes, back to
        continuous-time mode; returns the states after the event (``x`` itself when unchanged).

        Parameters
        ----------
        t : float
            Time [s].
        x : ndarray
            The continuous states (FMU units).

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
