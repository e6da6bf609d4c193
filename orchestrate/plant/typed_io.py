"""Reading and writing FMU variables of any scalar type with their own FMI functions.

    io = TypedValues(variables, fmi3=True)          # fmpy ModelVariables in role order
    io.bind(fmu._functions, fmu.component)
    io.read(out)                                     # float64 array, role order
    io.write(values)                                 # float64 array, role order

Integer, Enumeration and Boolean variables (FMI 2), and Float32, Int8 ... UInt64, Boolean and
Enumeration variables (FMI 3) are exchanged through ``fmi2GetInteger``/``fmi3GetInt32``/... with
buffers of their own C type; the values reach the caller as float64 (booleans as 0/1; integers
are exact below 2**53). A float written to an integer variable is rounded to the nearest
integer, to a boolean it is ``value != 0``. Strings, binaries, clocks and arrays are refused
(:func:`unsupported`). Used by :class:`orchestrate.plant.adapter.Plant` for every variable that is
not a Float64/Real (those take the adapter's faster path).
"""

from __future__ import annotations

from ctypes import POINTER, c_uint32

import numpy as np

from orchestrate.plant.errors import FMICallError

__all__ = ["FLOAT_TYPES", "TypedValues", "unsupported", "is_discrete", "start_number"]

#: The types the adapter's float fast path reads and writes.
FLOAT_TYPES = ("Real", "Float64")

#: fmpy's type name -> (FMI function suffix, numpy dtype of the C buffer).
_FMI2 = {"Real": ("Real", np.float64), "Integer": ("Integer", np.int32),
         "Enumeration": ("Integer", np.int32), "Boolean": ("Boolean", np.int32)}
_FMI3 = {"Float64": ("Float64", np.float64), "Float32": ("Float32", np.float32),
         "Int8": ("Int8", np.int8), "UInt8": ("UInt8", np.uint8), "Int16": ("Int16", np.int16),
         "UInt16": ("UInt16", np.uint16), "Int32": ("Int32", np.int32), "UInt32": ("UInt32", np.uint32),
         "Int64": ("Int64", np.int64), "UInt64": ("UInt64", np.uint64), "Boolean": ("Boolean", np.bool_),
         "Enumeration": ("Int64", np.int64)}


def unsupported(var, fmi3: bool) -> str | None:
    """Why the adapter cannot exchange ``var`` (an fmpy ModelVariable), or None."""
    table = _FMI3 if fmi3 else _FMI2
    if var.type == "Clock":
        return "is an FMI 3 clock (clocks are not supported)"
    if var.type not in table:
        return f"is of type {var.type} (supported: {', '.join(table)})"
    if getattr(var, "dimensions", None):
        return "is an array (arrays are not supported)"
    return None


def is_discrete(var) -> bool:
    """Whether ``var`` changes only at events: discrete variability or a non-float type."""
    return var.variability in ("discrete", "fixed", "tunable", "constant") or var.type not in FLOAT_TYPES + ("Float32",)


def start_number(var) -> float | None:
    """The start value of ``var`` as a float (booleans 0/1), None if it declares none."""
    start = var.start
    if start is None:
        return None
    if isinstance(start, str):
        low = start.strip().lower()
        if low in ("true", "false"):
            return float(low == "true")
        return float(start)
    return float(start)


class TypedValues:
    """A set of variables (role order) grouped by FMI type, each group with its own C buffer."""

    def __init__(self, variables, fmi3: bool):
        table = _FMI3 if fmi3 else _FMI2
        self.fmi3 = fmi3
        self.n = len(variables)
        groups: dict[str, list[int]] = {}
        for k, var in enumerate(variables):
            groups.setdefault(table[var.type][0], []).append(k)
        self._groups = []
        for suffix, idx in groups.items():
            dtype = next(d for s, d in table.values() if s == suffix)
            vr = (c_uint32 * len(idx))(*[variables[k].valueReference for k in idx])
            buf = np.zeros(len(idx), dtype=dtype)
            self._groups.append((suffix, np.array(idx), vr, buf))
        self._is_int = [np.issubdtype(buf.dtype, np.integer) for _, _, _, buf in self._groups]
        self._get = self._set = ()

    def bind(self, functions, component) -> None:
        """Bind the FMI getters and setters of an instantiated FMU (fmpy's ``_functions``)."""
        pre = "fmi3" if self.fmi3 else "fmi2"
        get, put = [], []
        for (suffix, idx, vr, buf) in self._groups:
            ptr = buf.ctypes.data_as(POINTER(np.ctypeslib.as_ctypes_type(buf.dtype)))
            tail = (len(idx),) if self.fmi3 else ()
            for name, out in ((f"{pre}Get{suffix}", get), (f"{pre}Set{suffix}", put)):
                out.append((name, functions[name], (component, vr, len(idx), ptr) + tail))
        self._get, self._set = tuple(get), tuple(put)

    def read(self, out: np.ndarray) -> None:
        """Read every variable into ``out`` (float64, role order)."""
        for (name, fn, args), (_, idx, _, buf) in zip(self._get, self._groups):
            if (status := fn(*args)) > 1:
                raise FMICallError(function=name, status=status)
            out[idx] = buf

    def write(self, values: np.ndarray) -> None:
        """Write ``values`` (float64, role order) to every variable."""
        for (name, fn, args), (_, idx, _, buf), is_int in zip(self._set, self._groups, self._is_int):
            v = values[idx]
            if is_int:
                buf[:] = np.rint(v)
            elif buf.dtype == np.bool_:
                buf[:] = v != 0
            else:
                buf[:] = v
            if (status := fn(*args)) > 1:
                raise FMICallError(function=name, status=status)
