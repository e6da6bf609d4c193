"""Reading and writing FMU variables of any type but String and Binary with their own FMI functions.

    io = TypedValues(variables, fmi3=True, elements=None)   # fmpy ModelVariables in role order
    io.bind(fmu._functions, fmu.component)
    io.read(out)                                     # float64 array, role order
    io.write(values)                                 # float64 array, role order

Integer, Enumeration and Boolean variables (FMI 2), and Float32, Int8 ... UInt64, Boolean and
Enumeration variables (FMI 3) are exchanged through ``fmi2GetInteger``/``fmi3GetInt32``/... with
buffers of their own C type; the values reach the caller as float64 (booleans as 0/1; integers
are exact below 2**53). A float written to an integer variable is rounded to the nearest
integer, to a boolean it is ``value != 0``. FMI 3 arrays: a role is one element (``elements[k]``,
row-major, see :mod:`orchestrate.plant.variables`); each array is read and written whole, one value
reference with ``nValues`` counting its elements, the elements no role names keeping the values
they had (:meth:`TypedValues.refresh`, called by the plant after initialization). Variables named
twice (an alias and its variable) are read once. String and Binary variables are not numbers: they
keep their start values or are set once, before initialization, through fmpy
(:meth:`orchestrate.plant.adapter.Plant.set_values`); clocks are refused (:func:`unsupported`).
Used by :class:`orchestrate.plant.adapter.Plant` for every variable that is not a scalar
Float64/Real (those take the adapter's faster path).
"""

from __future__ import annotations

from ctypes import POINTER, c_uint32

import numpy as np

from orchestrate.errors import WmrCosimError
from orchestrate.plant.errors import FMICallError, PlantError
from orchestrate.plant.variables import shape, size

__all__ = ["FLOAT_TYPES", "TEXT_TYPES", "ValueFormError", "TypedValues", "unsupported", "is_discrete", "as_number",
           "value_numbers", "start_number", "start_numbers"]

#: The types the adapter's float fast path reads and writes.
FLOAT_TYPES = ("Real", "Float64")

#: Types whose values are not numbers: kept at their start values (or set before initialization).
TEXT_TYPES = ("String", "Binary")

#: fmpy's type name -> (FMI function suffix, numpy dtype of the C buffer).
_FMI2 = {"Real": ("Real", np.float64), "Integer": ("Integer", np.int32),
         "Enumeration": ("Integer", np.int32), "Boolean": ("Boolean", np.int32)}
_FMI3 = {"Float64": ("Float64", np.float64), "Float32": ("Float32", np.float32),
         "Int8": ("Int8", np.int8), "UInt8": ("UInt8", np.uint8), "Int16": ("Int16", np.int16),
         "UInt16": ("UInt16", np.uint16), "Int32": ("Int32", np.int32), "UInt32": ("UInt32", np.uint32),
         "Int64": ("Int64", np.int64), "UInt64": ("UInt64", np.uint64), "Boolean": ("Boolean", np.bool_),
         "Enumeration": ("Int64", np.int64)}


class ValueFormError(WmrCosimError, ValueError):
    """A value given for a variable is not of its form (not a number, or not an array's count)."""


def unsupported(var, fmi3: bool) -> str | None:
    """Why the adapter cannot exchange ``var`` (an fmpy ModelVariable) as a number, or None."""
    table = _FMI3 if fmi3 else _FMI2
    if var.type == "Clock":
        return "is an FMI 3 clock (clocks are not supported)"
    if var.type in TEXT_TYPES:
        return (f"is of type {var.type} (not a number: it keeps its start value, or takes one given "
                f"before the run)")
    if var.type not in table:
        return f"is of type {var.type} (supported: {', '.join(table)})"
    return None


def is_discrete(var) -> bool:
    """Whether ``var`` changes only at events: discrete variability or a non-float type."""
    return var.variability in ("discrete", "fixed", "tunable", "constant") or var.type not in FLOAT_TYPES + ("Float32",)


def as_number(value) -> float:
    """``value`` (a number, or text: a number, ``true`` or ``false``) as a float; ValueError if it is none."""
    if isinstance(value, str):
        low = value.strip().lower()
        if low in ("true", "false"):
            return float(low == "true")
    return float(value)


def value_numbers(var, value) -> list[float]:
    """The numbers a value given for ``var`` stands for: one for a scalar; for an array its ``size``
    elements in row-major order, as a sequence or as one text of numbers separated by spaces (fmpy's
    form for array start values). Raises :class:`ValueFormError` naming what is wrong."""
    if not shape(var):
        try:
            return [as_number(value)]
        except (TypeError, ValueError):
            raise ValueFormError(f"'{value}' is not a number") from None
    words = value.split() if isinstance(value, str) else list(np.ravel(np.asarray(value, dtype=object)))
    if len(words) != size(var):
        raise ValueFormError(f"'{var.name}' is an array of {size(var)} elements (shape {'x'.join(map(str, shape(var)))}): "
                             f"give {size(var)} values in row-major order, got {len(words)}")
    try:
        return [as_number(w) for w in words]
    except (TypeError, ValueError):
        raise ValueFormError(f"'{value}' is not {size(var)} numbers") from None


def start_numbers(var) -> list[float] | None:
    """Every start value of ``var`` as floats (an array's in row-major order, booleans 0/1), None if
    it declares none; raises :class:`PlantError` if an array's start has the wrong count."""
    start = var.start
    if start is None:
        return None
    if shape(var) and isinstance(start, str) and len(start.split()) == 1:
        start = " ".join([start] * size(var))       # one start value for every element
    try:
        return value_numbers(var, start)
    except ValueError as exc:
        raise PlantError(f"variable '{var.name}': start value {exc}") from None


def start_number(var, element: int | None = None) -> float | None:
    """The start value of ``var`` (of its element ``element``, row-major, for an array) as a float
    (booleans 0/1), None if it declares none."""
    values = start_numbers(var)
    return None if values is None else values[element or 0]


class TypedValues:
    """A set of variables (role order) grouped by FMI type, each group with its own C buffer.

    Parameters
    ----------
    variables : fmpy ``ModelVariable`` per role (an array's for each of its elements' roles).
    fmi3 : FMI 3 functions (with ``nValues``) instead of FMI 2 ones.
    elements : per role, the element of an array variable (row-major), None for a scalar.
    """

    def __init__(self, variables, fmi3: bool, elements=None):
        table = _FMI3 if fmi3 else _FMI2
        elements = list(elements) if elements is not None else [None] * len(variables)
        self.fmi3 = fmi3
        self.n = len(variables)
        groups: dict[str, list[int]] = {}
        for k, var in enumerate(variables):
            groups.setdefault(table[var.type][0], []).append(k)
        self._groups = []
        self.partial = False
        for suffix, idx in groups.items():
            dtype = next(d for s, d in table.values() if s == suffix)
            first: dict[int, int] = {}          # value reference -> its first element's buffer position
            owners = []
            for k in idx:
                var = variables[k]
                if var.valueReference not in first:
                    first[var.valueReference] = sum(size(v) for v in owners)
                    owners.append(var)
            pos = np.array([first[variables[k].valueReference] + (elements[k] or 0) for k in idx], dtype=np.intp)
            buf = np.zeros(sum(size(v) for v in owners), dtype=dtype)
            self.partial = self.partial or len(set(pos.tolist())) < len(buf)
            vr = (c_uint32 * len(owners))(*first)
            self._groups.append((suffix, np.array(idx, dtype=np.intp), vr, buf, pos))
        self._is_int = [np.issubdtype(buf.dtype, np.integer) for _, _, _, buf, _ in self._groups]
        self._get = self._set = ()

    def bind(self, functions, component) -> None:
        """Bind the FMI getters and setters of an instantiated FMU (fmpy's ``_functions``)."""
        pre = "fmi3" if self.fmi3 else "fmi2"
        get, put = [], []
        for (suffix, idx, vr, buf, _) in self._groups:
            ptr = buf.ctypes.data_as(POINTER(np.ctypeslib.as_ctypes_type(buf.dtype)))
            tail = (len(buf),) if self.fmi3 else ()
            for name, out in ((f"{pre}Get{suffix}", get), (f"{pre}Set{suffix}", put)):
                out.append((name, functions[name], (component, vr, len(vr), ptr) + tail))
        self._get, self._set = tuple(get), tuple(put)

    def refresh(self) -> None:
        """Read the FMU's values into the buffers, so that the array elements no role names keep
        them when the arrays are written whole (after initialization)."""
        for name, fn, args in self._get:
            if (status := fn(*args)) > 1:
                raise FMICallError(function=name, status=status)

    def read(self, out: np.ndarray) -> None:
        """Read every variable into ``out`` (float64, role order)."""
        for (name, fn, args), (_, idx, _, buf, pos) in zip(self._get, self._groups):
            if (status := fn(*args)) > 1:
                raise FMICallError(function=name, status=status)
            out[idx] = buf[pos]

    def write(self, values: np.ndarray) -> None:
        """Write ``values`` (float64, role order) to every variable."""
        for (name, fn, args), (_, idx, _, buf, pos), is_int in zip(self._set, self._groups, self._is_int):
            v = values[idx]
            if is_int:
                buf[pos] = np.rint(v)
            elif buf.dtype == np.bool_:
                buf[pos] = v != 0
            else:
                buf[pos] = v
            if (status := fn(*args)) > 1:
                raise FMICallError(function=name, status=status)
