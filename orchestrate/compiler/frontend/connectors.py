"""Short class definitions with a prefix: ``connector RealInput = input Real`` (Modelica 3.6 §4.5.1).

pymoca's parser drops the prefix of a short class definition, so a component ``RealInput u`` would lose
its causality (and pymoca's CasADi backend fails on it). :func:`~.modelica_ast.parse_modelica` keeps
the prefix on the class (``BASE_PREFIX``); :func:`apply_base_prefixes` gives every component declared
with such a class the prefix and the built-in type, as if it were declared ``input Real u``. This is
what the Modelica Standard Library's ``Modelica.Blocks.Interfaces.RealInput``/``RealOutput`` are.
"""

from __future__ import annotations

from typing import Iterator

from ..modelica_ast import BASE_PREFIX

#: The prefixes a short class may carry that this front end passes on to its components.
_CAUSALITY = ("input", "output")


def _classes(cls) -> Iterator[object]:
    yield cls
    for sub in cls.classes.values():
        yield from _classes(sub)


def _prefixed_base(cls) -> tuple[list[str], object] | None:
    """``(prefixes, built-in type reference)`` of a short class ``= input Real``, else None."""
    prefixes = getattr(cls, BASE_PREFIX, None)
    if not prefixes or not cls.extends:
        return None
    return list(prefixes), cls.extends[0]


def apply_base_prefixes(tree, fail) -> int:
    """Rewrite each component declared with a prefixed short class (``RealInput u(unit="m")``) into
    the built-in declaration it stands for (``input Real u(unit="m")``), in place; the number rewritten.

    Refused with ``fail(message)``: a prefix other than ``input``/``output``, a short class whose base
    is not a built-in type (``connector A = input B`` with ``B`` a class), a modification on the short
    class itself (``= input Real(unit="m")``: write it on the component), and a component whose own
    causality contradicts the class's (``output RealInput u``).
    """
    from pymoca import ast
    from pymoca.tree import find_name

    rewritten = 0
    for cls in _classes(tree):
        for name, sym in cls.symbols.items():
            if sym.type.name in ast.Class.BUILTIN:
                continue
            try:
                typ = find_name(cls, sym.type)
            except Exception:  # unresolved names are reported by flattening
                continue
            base = _prefixed_base(typ) if isinstance(typ, ast.Class) else None
            if base is None:
                continue
            prefixes, ext = base
            what = f"'{name}' of class {typ.full_name} (= {' '.join(prefixes)} {ext.component})"
            unknown = [p for p in prefixes if p not in _CAUSALITY]
            if unknown:
                fail(f"unsupported construct: the prefix '{unknown[0]}' of a short class definition in {what}")
            if ext.component.name not in ast.Class.BUILTIN or ext.component.child:
                fail(f"unsupported construct: a prefixed short class of a class, not a built-in type, in {what}")
            if ext.class_modification.arguments:
                fail(f"unsupported construct: a modification on the prefixed short class in {what} (modify the "
                     f"component instead)")
            own = [p for p in sym.prefixes if p in _CAUSALITY]
            if own and own != prefixes:
                fail(f"'{name}' is declared {own[0]} but its class {typ.full_name} is {prefixes[0]}")
            sym.prefixes = [*sym.prefixes, *(p for p in prefixes if p not in sym.prefixes)]
            sym.type = ast.ComponentRef(name=ext.component.name)
            rewritten += 1
    return rewritten
