"""Unsupported constructs: the checks that refuse what pymoca's CasADi backend mistranslates or the
FMUs cannot carry, and the renaming of the elementary functions CasADi spells differently."""

from __future__ import annotations

from ..modelica_ast import walk_expr
from .text import CASADI_NAMES, equation_text, strip_top


# Operators and functions that pymoca's CasADi backend translates correctly for scalars.
_OPERATORS = {"+", "-", "*", "/", "^", "<", "<=", ">", ">=", "==", "<>", "!=", "and", "or",
              "not", "der"}
_ELEMENTARY = {"sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh",
               "exp", "log", "log10", "sqrt", "abs", "sign", "min", "max", "floor", "ceil"}
_OUTSIDE = "outside the model's equations (in an initial equation, a binding or a start value)"
_UNSUPPORTED_CALLS = {
    # noEvent, smooth, pre, edge, change in equations: taken care of by event_lowering
    "noEvent": f"noEvent() {_OUTSIDE}",
    "smooth": f"smooth() {_OUTSIDE}",
    "delay": "delay() (pymoca turns it into an extra input)",
    "homotopy": "homotopy() (not translated by pymoca's CasADi backend)",
    "semiLinear": "semiLinear() (not translated by pymoca's CasADi backend)",
    **{op: f"{op}() {_OUTSIDE}" for op in ("pre", "edge", "change")},
    "sample": f"sample() {_OUTSIDE}",
    "reinit": "reinit() (the FMUs do not change continuous states at events)",
    **{op: f"{op}() (not supported)" for op in ("initial", "terminal")},
}


def check_supported(flat_class, fail, discrete: dict | None = None) -> None:
    """Call ``fail(message)`` for the first construct the front end cannot translate.

    ``discrete``: the discrete variables :func:`~.event_lowering.lower_events` took care of.
    """
    from pymoca import ast

    if flat_class.statements or flat_class.initial_statements:
        fail("unsupported construct: algorithm section")
    for name, sym in flat_class.symbols.items():
        if getattr(sym, "_connector_type", None) is not None:
            continue
        if any(d is not None and getattr(d, "value", d) is not None
               for dims in sym.dimensions for d in dims):
            fail(f"unsupported construct: array variable '{strip_top(name)}'")
        if name in (discrete or {}):
            pass
        elif sym.type.name in ("Integer", "Boolean") and not (
                {"parameter", "constant"} & set(sym.prefixes)):
            fail(f"unsupported construct: discrete {sym.type.name} variable '{strip_top(name)}'")
        elif "discrete" in sym.prefixes:
            fail(f"unsupported construct: discrete variable '{strip_top(name)}'")
        for attr in ("value", "start"):
            for node in walk_expr(getattr(sym, attr, None)):
                if isinstance(node, ast.Array):
                    fail(f"unsupported construct: array literal in the {attr} of "
                         f"'{strip_top(name)}'")
                _check_call(node, f"the {attr} of '{strip_top(name)}'", fail)
    for eq in [*flat_class.equations, *flat_class.initial_equations]:
        kind = "initial equation" if eq in flat_class.initial_equations else "equation"
        where = f"{kind} '{equation_text(eq)}'"
        if isinstance(eq, ast.WhenEquation):
            fail(f"unsupported construct: when-equation '{equation_text(eq)}'")
        for node in walk_expr(eq):
            if isinstance(node, ast.WhenEquation):
                fail(f"unsupported construct: when-equation in {where}")
            if isinstance(node, ast.Array):
                fail(f"unsupported construct: array literal in {where}")
            _check_call(node, where, fail)


def rename_builtins(flat_class) -> None:
    """Rename ``asin``/``acos``/``atan``/``atan2`` calls to CasADi's ``arcsin``... in place.

    pymoca looks a call up as a method of ``MX``, which has no ``asin``. The flat class is
    built from a freshly parsed tree, so renaming its nodes affects nothing else.
    """
    from pymoca import ast

    nodes = [*walk_expr(flat_class.equations)]
    for sym in flat_class.symbols.values():
        nodes.extend(walk_expr([getattr(sym, "value", None), getattr(sym, "start", None)]))
    for node in nodes:
        if isinstance(node, ast.Expression) and isinstance(node.operator, ast.ComponentRef) \
                and node.operator.name in CASADI_NAMES and not node.operator.child:
            node.operator.name = CASADI_NAMES[node.operator.name]
        elif isinstance(node, ast.Expression) and node.operator in CASADI_NAMES:
            node.operator = CASADI_NAMES[node.operator]


def _check_call(node, where: str, fail) -> None:
    from pymoca import ast

    if not isinstance(node, ast.Expression):
        return
    op = node.operator.name if isinstance(node.operator, ast.ComponentRef) else node.operator
    op = op[1:] if isinstance(op, str) and op.startswith(".") else op
    if op in _OPERATORS or op in _ELEMENTARY:
        return
    if op in _UNSUPPORTED_CALLS:
        fail(f"unsupported construct: {_UNSUPPORTED_CALLS[op]} in {where}")
    fail(f"unsupported construct: call of function '{op}' (Modelica functions and "
         f"non-elementary built-ins are not supported) in {where}")
