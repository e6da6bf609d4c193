"""An FMU's variables under every name a user may give: FMI 3 aliases and array elements.

    names = VariableNames(model_description)
    names.resolve("J1.phi")          # (<phi>, None): an FMI 3 <Alias> of phi
    names.resolve("Y[2,3]")          # (<Y>, 5): element 6 of the 2x3 array Y (row-major)
    element_names(var)               # ["Y[1,1]", "Y[1,2]", ..., "Y[2,3]"]

Aliases: fmpy 0.3.32 (``read_model_description``) lists each FMI 3 ``<Alias>`` as a copy of its
variable under the alias name -- same value reference, type, causality and start, the alias's own
description and ``displayUnit`` -- with ``alias`` set to the variable it names, after all the
declared variables. An alias is read and written through its variable's value reference, so every
name reaches the same value; :func:`base_variable` gives the declared variable. FMI 2 has no alias
element: there two variables of one type that share a value reference are aliases
(:func:`same_value`).

Arrays (FMI 3 only): a variable with ``<Dimension>`` children has ``shape`` (fmpy: fixed sizes from
``start``, sizes from a structural parameter at that parameter's start value). One element is
named ``name[i,j]`` with 1-based indices -- the structured-name convention of FMI and Modelica, and
the scalar names other tools' reference results use -- and the elements are taken in row-major
order, the order in which FMI 3.0 serializes an array's values and in which fmpy's
``Recorder`` reshapes the values it reads (fmpy keeps an array as one result field of that shape;
its plots label elements 0-based).
"""

from __future__ import annotations

import itertools
import math
import re
from typing import Mapping

from orchestrate.errors import WmrCosimError

__all__ = ["VariableNameError", "VariableNames", "base_variable", "shape", "size", "element_names", "indexed_names",
           "same_value", "dimension_parameters"]

_ELEMENT = re.compile(r"^(?P<base>.+)\[(?P<idx>\s*\d+\s*(?:,\s*\d+\s*)*)\]$")


class VariableNameError(WmrCosimError, ValueError):
    """A name refers to no variable of the FMU, or to an array element outside the array."""


def base_variable(var):
    """The declared variable an FMI 3 alias names (``var`` itself if it is no alias)."""
    return getattr(var, "alias", None) or var


def shape(var) -> tuple[int, ...]:
    """The array shape of ``var`` (``()`` for a scalar)."""
    return tuple(int(n) for n in (getattr(var, "shape", None) or ()))


def size(var) -> int:
    """The number of scalar values of ``var`` (1 for a scalar)."""
    return math.prod(shape(var))


def element_names(var) -> list[str]:
    """The names of the scalars of ``var``: ``[name]`` for a scalar, else ``name[i,j]`` (1-based,
    row-major)."""
    return indexed_names(var.name, shape(var))


def indexed_names(name: str, dims) -> list[str]:
    """``[name]`` for no dimensions, else ``name[i,j]`` for every element of an array of shape
    ``dims`` (1-based, row-major: the last index runs fastest)."""
    if not dims:
        return [name]
    return [f"{name}[{','.join(str(i + 1) for i in idx)}]" for idx in itertools.product(*(range(int(n)) for n in dims))]


def same_value(a, b) -> bool:
    """Whether ``a`` and ``b`` name one value: an FMI 3 alias of the other, or (FMI 2) the same type
    and value reference."""
    a, b = base_variable(a), base_variable(b)
    return a is b or (a.type == b.type and a.valueReference == b.valueReference)


def dimension_parameters(model_description) -> dict[str, list[str]]:
    """``parameter name -> arrays it sizes`` for every dimension given by a variable's value
    reference (a structural parameter, read at its start value)."""
    out: dict[str, list[str]] = {}
    for var in model_description.modelVariables:
        if getattr(var, "alias", None) is not None:
            continue
        for dim in getattr(var, "dimensions", None) or ():
            ref = getattr(dim, "variable", None)
            if ref is not None:
                out.setdefault(ref.name, []).append(var.name)
    return out


class VariableNames:
    """Look-up of an FMU's variables by name, alias name or array-element name.

    Parameters
    ----------
    model_description : fmpy's ``ModelDescription`` (aliases listed as fmpy lists them).
    """

    def __init__(self, model_description):
        self._vars: Mapping[str, object] = {v.name: v for v in model_description.modelVariables}

    def __contains__(self, name: str) -> bool:
        try:
            return self.resolve(name) is not None
        except VariableNameError:
            return False

    def get(self, name: str):
        """The variable called ``name`` (an array for an element name), None if there is none."""
        found = self.find(name)
        return None if found is None else found[0]

    def find(self, name: str) -> tuple[object, int | None] | None:
        """``(variable, element)`` for ``name`` (``element`` None for a scalar or a whole array), None if
        no variable has that name; raises :class:`VariableNameError` for indices outside the array."""
        var = self._vars.get(name)
        if var is not None:
            return var, None
        m = _ELEMENT.match(name)
        if m is None:
            return None
        var = self._vars.get(m["base"])
        if var is None:
            return None
        dims = shape(var)
        idx = tuple(int(i) for i in m["idx"].split(","))
        if not dims:
            raise VariableNameError(f"'{name}': '{var.name}' is not an array")
        if len(idx) != len(dims) or not all(1 <= i <= n for i, n in zip(idx, dims)):
            raise VariableNameError(f"'{name}': no such element of '{var.name}', an array of shape "
                                    f"{'x'.join(map(str, dims))} (indices start at 1)")
        flat = 0
        for i, n in zip(idx, dims):
            flat = flat * n + (i - 1)
        return var, flat

    def resolve(self, name: str) -> tuple[object, int | None]:
        """:meth:`find`, raising :class:`VariableNameError` when no variable has that name."""
        found = self.find(name)
        if found is None:
            raise VariableNameError(f"no variable '{name}'")
        return found

    def canonical(self, name: str) -> str:
        """The name of the declared variable (or its element) that ``name`` reaches: an alias's
        variable's name, an element name in the ``name[i,j]`` spelling."""
        var, element = self.resolve(name)
        var = base_variable(var)
        return var.name if element is None else element_names(var)[element]
