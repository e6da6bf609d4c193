"""The plant's variables by name: look-up, start values, writing and reading any variable, directional derivatives.

:class:`VariableAccess` is one of the bases of :class:`orchestrate.plant.adapter.Plant` (it is not used on its
own): the methods that reach an FMU variable by its name -- its own, an FMI 3 ``<Alias>``, an array
element ``name[i,j]`` (:class:`~orchestrate.plant.variables.VariableNames`) -- rather than by the
interface's roles. They use the plant's model description, name table and FMU instance, which
:class:`~orchestrate.plant.adapter.Plant` sets up.
"""

from __future__ import annotations

import functools
import zipfile

import numpy as np
from fmpy.fmi1 import FMICallException

from orchestrate.docstrings import fill_doc
from orchestrate.plant.errors import PlantError
from orchestrate.plant.typed_io import (TEXT_TYPES, TypedValues, start_number, start_numbers, unsupported,
                                        value_numbers)
from orchestrate.plant.variables import VariableNameError, base_variable, element_names, shape, size

__all__ = ["VariableAccess"]

#: The parameter the by-name look-ups share (:func:`orchestrate.docstrings.fill_doc`).
_NAME_DOC = {"name": """
    name : str
        A variable name (an FMI 3 alias, an array element ``name[i,j]``).
"""}


class VariableAccess:
    """The by-name methods of :class:`~orchestrate.plant.adapter.Plant` (a base class of it)."""

    @fill_doc(_NAME_DOC)
    def find(self, name: str):
        """``(variable, element)`` for ``name`` (:class:`~orchestrate.plant.variables.VariableNames`), None if absent.

        Parameters
        ----------
        %(name)s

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

    @fill_doc(_NAME_DOC)
    def variable(self, name: str):
        """The fmpy ``ModelVariable`` called ``name`` -- also an FMI 3 alias name, and an array's element
        name ``name[i,j]`` (its array) -- PlantError if absent.

        Parameters
        ----------
        %(name)s

        Returns
        -------
        fmpy.model_description.ScalarVariable
        """
        return self.resolve(name)[0]

    @fill_doc(_NAME_DOC)
    def resolve(self, name: str):
        """``(variable, element)`` for ``name``: ``element`` the row-major index of an array element
        named ``name[i,j]``, None for a scalar or a whole array (PlantError if absent).

        Parameters
        ----------
        %(name)s

        Returns
        -------
        tuple
            ``(variable, element)``; ``element`` None for a scalar or a whole array.
        """
        found = self.find(name)
        if found is None:
            raise PlantError(f"{self.path.name} lacks variable '{name}'")
        return found

    @fill_doc(_NAME_DOC)
    def start_value(self, name: str) -> float:
        """The start value the FMU declares for variable ``name`` (a parameter's default, a state's initial value).

        Parameters
        ----------
        %(name)s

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

    @functools.cached_property
    def provides_directional_derivatives(self) -> bool:
        """The interface's ``providesDirectionalDerivatives`` (FMI 3) / ``providesDirectionalDerivative``
        (FMI 2) flag, read from the XML once (:meth:`directional_derivative` asks on every call, a
        Jacobian once per column).

        fmpy 0.3.32 parses only FMI 2's spelling ``providesDirectionalDerivative``.
        """
        import xml.etree.ElementTree as ET

        with zipfile.ZipFile(self.path) as zf:
            root = ET.fromstring(zf.read("modelDescription.xml"))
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
