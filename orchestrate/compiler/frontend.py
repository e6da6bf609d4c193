"""Modelica front end: a Modelica model -> :class:`~orchestrate.compiler.ode.ExplicitODE`.

The model is parsed and flattened by pymoca 0.12, translated to CasADi by pymoca's CasADi
backend, and the flat DAE ``0 = g(der(x), z, x, u, p, t)`` is solved for
``[der(x); z]`` by block-lower-triangular (BLT) sorting: a maximum matching of equations to
unknowns, Tarjan's strongly connected components for the block order, and a symbolic solve
of every block that is linear in its own unknowns.

Rejected with :class:`ModelicaBuildError` (a one-line message naming the file, the model and
the equations or construct):

* files that do not parse, unknown names, anything pymoca cannot flatten;
* structurally singular systems (high-index DAEs such as rigidly coupled inertias, or
  missing/redundant equations) -- there is no index reduction;
* nonlinear algebraic loops (a block whose Jacobian depends on its own unknowns);
* constructs pymoca's CasADi backend mistranslates or rejects, or the FMUs cannot carry:
  ``sample``/``reinit``/``initial``/``terminal`` (no time events, no jumps of the continuous
  states), ``delay``, algorithm sections, Modelica functions, arrays and array literals, a
  ``when`` whose body is not ``v = e`` equations or that is inside an ``if``, ``pre``/``edge``/
  ``change`` of a continuous variable or outside the equations, ``min``/``max`` of one argument;
* initial equations that depend on an input, that are not one per state they mention, whose
  Newton iteration is singular or does not converge, or in a model with events.

Events (:mod:`.event_lowering`, Modelica 3.5 sections 8.5 and 8.6): before the translation every
relation outside ``noEvent``/``smooth`` becomes a held mode with an event indicator ``lhs - rhs``;
``sign``, ``min``, ``max`` become if-expressions over such relations (``abs`` is continuous: no
event); ``Boolean``, ``Integer`` and ``discrete Real`` variables get a held pre value
(``pre``/``edge``/``change``), and ``when``/``elsewhen`` becomes
``v = if edge(c) then e else pre(v)``. The modes and pre values are knowns of the BLT solve, like
the inputs; :func:`_events` builds the :class:`~orchestrate.compiler.ode.Events` (indicators with a
hysteresis of ``HYSTERESIS * (1 + |lhs| + |rhs|)``, see :func:`_mode_update`; the update of ``d``;
start values by the event iteration at the defaults). A model without any of these constructs has
``events = None`` and the same ``rhs(t, x, u, p)`` as before.

Initial equations (:class:`_InitialSystem`): the states an ``initial equation`` mentions (as
``x`` or ``der(x)``) are determined by the initial equations at ``t = 0`` (with the ODE's
solved derivatives, so ``der(x) = 0`` is a steady state); the other states start at their
start values. The system is solved by Newton's method at the default parameter values and the
solution becomes the FMU's state start values; the parameters it depends on are substituted
(not settable), since the FMU does not re-solve its initial state. rumoca, an independent
compiler, gives the same initial states (``tests/studies/test_compiler_compare.py``).

Only the top-level package of the model is loaded (``modelica_dir/WMR/**.mo`` for
``WMR.Plants.Kinematic``); the Modelica Standard Library is not available.

Parameters: the model's own (top-level) Real parameters whose binding is a literal become
the ODE's parameters (settable FMU start values). Every other parameter -- one whose binding
depends on other parameters, a ``final``, Integer or Boolean one, or one inside a component
-- is substituted symbolically, so it follows the top-level parameters it is bound to but is
not itself settable. To make a component parameter settable, propagate it
(``motR(R_a=R_a)``). A start value given by a parameter expression is evaluated at the
default parameter values.

States, inputs, outputs: the inputs and outputs are the model's top-level ``input`` and
``output`` variables; the states are the differentiated variables. A component's state that
a top-level output is an alias of takes the output's name (``x = body.x`` makes the state
``x``), and states are ordered as the top-level declarations.

Workarounds for pymoca 0.12 with CasADi 3.8 (applied here, nothing is patched globally):

* pymoca maps ``'/'`` to ``MX.__div__``, removed in CasADi 3.8: pymoca's operator table is
  switched to ``__truediv__`` only while a model is translated (:func:`_pymoca_division`).
* modifiers on a top-level model's components are mis-scoped by pymoca
  (``motR(R=R)`` becomes ``motR.R = motR.R``): the model is flattened as the component
  ``_top`` of a generated wrapper model and the prefix is stripped from the names.
* pymoca drops the description of variables declared with a derived type
  (``Units.Voltage v "..."``) and the causality of top-level inputs and outputs of derived
  types: both are read from the declarations instead (:func:`_declarations`).
* ``Model.simplify()`` is never called (its variable elimination corrupts models).
"""

from __future__ import annotations

import contextlib
import math
import sys
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterator

import casadi as ca

from orchestrate.compiler.event_lowering import INDICATOR, Lowered, lower_events
from orchestrate.compiler.time_events import next_time_function
from orchestrate.compiler.modelica_ast import (
    CONDITION,
    WHERE,
    ConditionalComponent,
    constant_value,
    enumerations_as_integers,
    inline_package_constants,
    parse_modelica,
    remove_disabled_components,
    walk_expr,
)
from orchestrate.compiler.modelica_source import (
    ModelicaBuildError,
    library_files,
    longest_statement,
    read_source,
    unescape_string,
)
from orchestrate.compiler.ode import DiscreteVariable, Events, ExplicitODE, Variable

__all__ = ["ModelicaBuildError", "load_explicit_ode", "model_source_files"]

_WRAPPER = "WMRBuildWrapper_"
_TOP = "_top"

# Operators and functions that pymoca's CasADi backend translates correctly for scalars.
_OPERATORS = {"+", "-", "*", "/", "^", "<", "<=", ">", ">=", "==", "<>", "!=", "and", "or",
              "not", "der"}
_ELEMENTARY = {"sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh",
               "exp", "log", "log10", "sqrt", "abs", "sign", "min", "max", "floor", "ceil"}
# Modelica names that pymoca passes to CasADi verbatim but CasADi spells differently.
_CASADI_NAMES = {"asin": "arcsin", "acos": "arccos", "atan": "arctan", "atan2": "__arctan2__"}
_MODELICA_NAMES = {v: k for k, v in _CASADI_NAMES.items()}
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


# --------------------------------------------------------------------------------------
# Loading and parsing
# --------------------------------------------------------------------------------------


def model_source_files(modelica_dir: Path, model_name: str) -> list[Path]:
    """The ``.mo`` files of the top-level package (or class) of ``model_name``
    (:func:`~.modelica_source.library_files`).

    ``WMR.Plants.Kinematic`` -> every ``.mo`` file under ``modelica_dir/WMR/`` (or the
    single file ``modelica_dir/WMR.mo``), package files first.
    """
    return library_files(modelica_dir, model_name)


def _parse_library(files: list[Path], model_name: str):
    """Parse every file; return the merged pymoca tree and ``{class full name: file}``."""
    from pymoca import parser

    tree, class_files, class_lines = None, {}, {}
    for path in files:
        text = read_source(path)
        try:
            modelica_file = parse_modelica(text, path)
        except RecursionError:
            raise
        except parser.ModelicaSyntaxError as exc:
            line, col = exc.args[1][1:3]
            raise ModelicaBuildError(f"{path}:{line}:{col}: syntax error (loading model "
                                     f"{model_name}): {_one_line(exc.args[0])}") from None
        except Exception as exc:  # pymoca raises NotImplementedError and others
            raise ModelicaBuildError(f"{path}: cannot parse (loading model {model_name}): "
                                     f"{type(exc).__name__}: {_one_line(exc)}") from None
        within = str(modelica_file.within[0]) + "." if modelica_file.within else ""
        for name, cls in modelica_file.classes.items():
            for full, node in _class_names(cls, within + name):
                if full in class_files:
                    first = class_lines[full]
                    line = _line_of(node)
                    raise ModelicaBuildError(f"{path}:{line}: class {full} is defined again (loading model "
                                             f"{model_name}); first defined at {first[0]}:{first[1]}; remove one")
                class_files[full] = path
                class_lines[full] = (path, _line_of(node))
        part = parser.file_to_tree(modelica_file)
        if tree is None:
            tree = part
        else:
            tree.extend(part)
    return tree, class_files


def _class_names(cls, full: str) -> Iterator[tuple[str, object]]:
    yield full, cls
    for name, sub in cls.classes.items():
        yield from _class_names(sub, f"{full}.{name}")


def _raise_at(where: tuple | None, model_name: str, msg: str, fail) -> None:
    """Raise :class:`ModelicaBuildError` ``"file:line: model M: msg"``; ``fail(msg)`` when ``where`` is None."""
    if where is None:
        fail(msg)
    raise ModelicaBuildError(f"{where[0]}:{where[1]}: model {model_name}: {_one_line(msg)}")


def _line_of(node) -> int:
    """The line a class or component is declared on (1 when the parser did not record it)."""
    return getattr(node, WHERE, (None, 1))[1]


def _dependency_files(used: set[str], class_files: dict[str, Path],
                      files: list[Path]) -> list[Path]:
    """The files defining the used classes and the packages enclosing them, in load order."""
    deps = set()
    for name in used:
        parts = name.split(".")
        for k in range(1, len(parts) + 1):
            path = class_files.get(".".join(parts[:k]))
            if path is not None:
                deps.add(path)
    return [f for f in files if f in deps]


def _find_class(tree, model_name: str):
    cls = tree
    for part in model_name.split("."):
        cls = cls.classes.get(part)
        if cls is None:
            return None
    return cls


# --------------------------------------------------------------------------------------
# Declarations: descriptions and causality, which pymoca's flattening loses
# --------------------------------------------------------------------------------------


@dataclass
class _Decl:
    comment: str
    prefixes: list[str]
    top_level: bool
    order: int
    where: tuple | None = None     # (file, line) of the declaration


def _declarations(cls, prefix: str = "", out: dict | None = None, used: dict | None = None,
                  path: tuple = (), conditionals: list | None = None) -> dict:
    """``{flat name: _Decl}`` for every variable declared in ``cls`` and its components.

    ``used`` collects ``{full name: class}`` of the classes visited (the model's dependencies),
    ``conditionals`` the conditional components (:class:`~.modelica_ast.ConditionalComponent`,
    outer ones first). ``path`` holds the classes being expanded above ``cls``: a class met again
    on it (an enumeration's literals are components of the enumeration's own type; a class
    containing itself) is not expanded a second time, so the walk visits each declaration once.
    """
    from pymoca import ast
    from pymoca.tree import find_name

    out = {} if out is None else out
    used = {} if used is None else used
    conditionals = [] if conditionals is None else conditionals
    used[cls.full_name] = cls
    if any(c is cls for c in path):
        return out
    path = (*path, cls)
    for ext in cls.extends:
        base = _lookup(find_name, cls, ext.component)
        if isinstance(base, ast.Class):
            _declarations(base, prefix, out, used, path, conditionals)
    for name, sym in cls.symbols.items():
        full = prefix + name
        out.setdefault(full, _Decl(unescape_string(sym.comment or ""), list(sym.prefixes), not prefix, len(out),
                                   getattr(sym, WHERE, None)))
        condition = getattr(sym, CONDITION, None)
        if condition is not None:
            conditionals.append(ConditionalComponent(full, prefix, condition))
        if sym.type.name in ast.Class.BUILTIN:
            continue
        typ = _lookup(find_name, cls, sym.type)
        if not isinstance(typ, ast.Class):
            continue
        if typ.type == "type":
            _declarations(typ, full + ".", {}, used, path, [])  # record the type chain
        else:
            _declarations(typ, full + ".", out, used, path, conditionals)
    return out


def _lookup(find_name, scope, ref):
    try:
        return find_name(scope, ref)
    except Exception:  # unresolved names are reported by flattening
        return None


# --------------------------------------------------------------------------------------
# Unsupported constructs
# --------------------------------------------------------------------------------------


def _check_supported(flat_class, fail, discrete: dict | None = None) -> None:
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
            fail(f"unsupported construct: array variable '{_strip(name)}'")
        if name in (discrete or {}):
            pass
        elif sym.type.name in ("Integer", "Boolean") and not (
                {"parameter", "constant"} & set(sym.prefixes)):
            fail(f"unsupported construct: discrete {sym.type.name} variable '{_strip(name)}'")
        elif "discrete" in sym.prefixes:
            fail(f"unsupported construct: discrete variable '{_strip(name)}'")
        for attr in ("value", "start"):
            for node in walk_expr(getattr(sym, attr, None)):
                if isinstance(node, ast.Array):
                    fail(f"unsupported construct: array literal in the {attr} of "
                         f"'{_strip(name)}'")
                _check_call(node, f"the {attr} of '{_strip(name)}'", fail)
    for eq in [*flat_class.equations, *flat_class.initial_equations]:
        kind = "initial equation" if eq in flat_class.initial_equations else "equation"
        where = f"{kind} '{_equation_text(eq)}'"
        if isinstance(eq, ast.WhenEquation):
            fail(f"unsupported construct: when-equation '{_equation_text(eq)}'")
        for node in walk_expr(eq):
            if isinstance(node, ast.WhenEquation):
                fail(f"unsupported construct: when-equation in {where}")
            if isinstance(node, ast.Array):
                fail(f"unsupported construct: array literal in {where}")
            _check_call(node, where, fail)


def _rename_builtins(flat_class) -> None:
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
                and node.operator.name in _CASADI_NAMES and not node.operator.child:
            node.operator.name = _CASADI_NAMES[node.operator.name]
        elif isinstance(node, ast.Expression) and node.operator in _CASADI_NAMES:
            node.operator = _CASADI_NAMES[node.operator]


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


# --------------------------------------------------------------------------------------
# Readable equations for error messages
# --------------------------------------------------------------------------------------

_PRECEDENCE = {"or": 1, "and": 2, "not": 3, "<": 4, "<=": 4, ">": 4, ">=": 4, "==": 4,
               "<>": 4, "+": 5, "-": 5, "*": 6, "/": 6, "^": 7}


def _strip(name: str) -> str:
    return name[len(_TOP) + 1:] if name.startswith(_TOP + ".") else name


def _expr_text(node, parent_prec: int = 0) -> str:
    from pymoca import ast

    if isinstance(node, ast.Primary):
        v = node.value
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return f'"{v}"'
        return "" if v is None else (f"{v:g}" if isinstance(v, float) else str(v))
    if isinstance(node, ast.ComponentRef):
        name = _strip(node.name)
        idx = [i for ilist in node.indices for i in ilist if i is not None]
        if idx:
            name += "[" + ", ".join(_expr_text(i) for i in idx) + "]"
        for c in node.child:
            name += "." + _expr_text(c)
        return name
    if isinstance(node, ast.Array):
        return "{" + ", ".join(_expr_text(v) for v in node.values) + "}"
    if isinstance(node, ast.IfExpression):
        parts = []
        for i, (c, e) in enumerate(zip(node.conditions, node.expressions)):
            parts.append(("if " if i == 0 else "elseif ") + f"{_expr_text(c)} then {_expr_text(e)}")
        text = " ".join(parts) + f" else {_expr_text(node.expressions[-1])}"
        return f"({text})" if parent_prec else text
    if isinstance(node, ast.Function):
        return f"{node.name}(" + ", ".join(_expr_text(a) for a in node.arguments) + ")"
    if isinstance(node, ast.Expression):
        op = node.operator.name if isinstance(node.operator, ast.ComponentRef) else node.operator
        args = node.operands
        prec = _PRECEDENCE.get(op.lstrip(".") if isinstance(op, str) else op)
        if prec is not None and len(args) == 2:
            sep = " " if prec < 6 else ""
            text = f"{_expr_text(args[0], prec)}{sep}{op}{sep}{_expr_text(args[1], prec + 1)}"
        elif prec is not None and len(args) == 1:
            text = f"{op}{' ' if op == 'not' else ''}{_expr_text(args[0], 8)}"
            prec = 8
        else:
            op = _MODELICA_NAMES.get(str(op), str(op))
            return f"{_strip(op)}(" + ", ".join(_expr_text(a) for a in args) + ")"
        return f"({text})" if prec < parent_prec else text
    return str(node)


def _equation_text(eq) -> str:
    from pymoca import ast

    if isinstance(eq, ast.Equation):
        return f"{_expr_text(eq.left)} = {_expr_text(eq.right)}"
    if isinstance(eq, (ast.IfEquation, ast.WhenEquation)):
        kind = "if" if isinstance(eq, ast.IfEquation) else "when"
        first = eq.blocks[0][0] if eq.blocks and eq.blocks[0] else None
        return (f"{kind} {_expr_text(eq.conditions[0])} then "
                f"{_equation_text(first) if first is not None else ''} ...")
    if isinstance(eq, ast.ForEquation):
        return "for ... loop " + "; ".join(_equation_text(e) for e in eq.equations)
    return _expr_text(eq)


def _one_line(msg) -> str:
    return " ".join(str(msg).split())


_XML_FORBIDDEN = {c for c in range(32) if c not in (9, 10, 13)}


def _xml_text(text: str, what: str, fail) -> str:
    """``text`` (a description or unit, escapes already replaced) if ``modelDescription.xml`` can carry
    it; XML 1.0 has no control characters other than tab, newline and carriage return."""
    bad = next((ch for ch in text if ord(ch) in _XML_FORBIDDEN), None)
    if bad is not None:
        fail(f"{what} holds the control character U+{ord(bad):04X} (from a Modelica escape such as \\a, \\b, "
             f"\\f or \\v), which modelDescription.xml cannot carry")
    return text


# --------------------------------------------------------------------------------------
# Flattening and translation with pymoca
# --------------------------------------------------------------------------------------


@contextlib.contextmanager
def _pymoca_division():
    """Map Modelica ``'/'`` to ``MX.__truediv__`` while pymoca translates a model.

    pymoca 0.12 maps it to ``MX.__div__``, which CasADi 3.8 no longer has. The operator
    table is restored on exit, so nothing leaks out of the translation.
    """
    from pymoca.backends.casadi import generator

    old = generator.OP_MAP.get("/")
    generator.OP_MAP["/"] = "__truediv__"
    try:
        yield
    finally:
        generator.OP_MAP["/"] = old


@dataclass
class _Dae:
    """The flat DAE in CasADi SX, names without the wrapper prefix."""

    states: list[str]
    state_syms: list[ca.SX]
    der_syms: list[ca.SX]
    algebraics: list[str]
    alg_syms: list[ca.SX]
    params: dict[str, ca.SX]
    param_bindings: dict[str, ca.SX | float]
    param_final: dict[str, bool]
    residuals: list[ca.SX]
    residual_text: list[str]
    time: ca.SX
    starts: dict[str, object] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)
    comments: dict[str, str] = field(default_factory=dict)
    init_residuals: list[ca.SX] = field(default_factory=list)
    init_text: list[str] = field(default_factory=list)
    fixed_states: set[str] = field(default_factory=set)   # start(fixed = true): not an initial unknown


def _translate(tree, model_name: str, fail, conditionals: list[ConditionalComponent],
               progress) -> tuple[object, object, Lowered]:
    """Flatten ``model_name`` inside the wrapper, remove its disabled conditional components
    (:func:`~.modelica_ast.remove_disabled_components`), make its events explicit
    (:func:`~.event_lowering.lower_events`); return (flat class, pymoca Generator, the events)."""
    from pymoca import ast, parser
    from pymoca.backends.casadi.generator import Generator, GeneratorWalker
    from pymoca.backends.casadi._options import _merge_default_options
    from pymoca.tree import flatten

    tree.extend(parser.file_to_tree(parser.parse_text(
        f"model {_WRAPPER} {model_name} {_TOP}; end {_WRAPPER};", bypass_cache=True)))
    progress("flattening (pymoca)")
    try:
        flat_tree = flatten(tree, ast.ComponentRef.from_string(_WRAPPER))
    except RecursionError:
        raise
    except Exception as exc:
        msl = _msl_reference(tree, model_name, str(exc))
        if msl:
            fail(f"unsupported construct: {msl} (the Modelica Standard Library is not available; "
                 f"declare the types and components in your own package)")
        fail(f"pymoca cannot flatten the model: {type(exc).__name__}: {_one_line(exc)}")
    flat_class = flat_tree.classes[_WRAPPER]
    if flat_class.statements or flat_class.initial_statements:
        fail("unsupported construct: algorithm section")
    remove_disabled_components(flat_class, conditionals, _TOP, _equation_text, fail)
    lowered = lower_events(flat_class, _TOP, _expr_text, fail)
    _check_supported(flat_class, fail, lowered.pre)
    _rename_builtins(flat_class)
    for name, cls in flat_tree.classes.items():
        if name != _WRAPPER and getattr(cls, "type", "") == "function":
            fail(f"unsupported construct: Modelica function '{name}'")
    generator = Generator(flat_tree, _WRAPPER, _merge_default_options(None))
    progress(f"translating {len(flat_class.equations)} equations to CasADi (pymoca)")
    try:
        with _pymoca_division():
            GeneratorWalker().walk(generator, flat_tree)
    except RecursionError:
        raise
    except Exception as exc:
        fail(f"pymoca's CasADi backend cannot translate the model: {type(exc).__name__}: "
             f"{_one_line(exc)}")
    return flat_class, generator, lowered


def _msl_reference(tree, model_name: str, message: str) -> str | None:
    """``"import of Modelica.Units.SI"`` / ``"use of Modelica.Blocks.Sources.Sine"`` when a failed
    flattening comes from the Modelica Standard Library, else None."""
    import re

    cls = _find_class(tree, model_name)
    chain = []
    parts = model_name.split(".")
    for k in range(1, len(parts) + 1):       # the model and the packages enclosing it
        c = _find_class(tree, ".".join(parts[:k]))
        if c is not None:
            chain.append(c)
    for c in ([cls] if cls is not None else []) + chain:
        for name, target in getattr(c, "imports", {}).items():
            text = str(target).replace("'", "").replace("[", ".").replace("]", "")
            if text.split(".")[0] == "Modelica":
                return f"import of {text}"
    m = re.search(r"\bType (Modelica\.[\w.]+)", message)
    return f"use of {m.group(1)}" if m else None


def _to_sx(generator, flat_class, fail, discrete: dict | None = None,
           fail_at: Callable[[str, str], None] | None = None) -> _Dae:
    """Convert pymoca's MX model to SX symbols named without the wrapper prefix.

    ``fail_at(name, message)`` (default ``fail(message)``) refuses a unit or description of ``name``.
    """
    fail_at = fail_at or (lambda _name, msg: fail(msg))
    model = generator.model
    if model.inputs:
        fail("unsupported construct: delay() or delayed input " + str(model.inputs[0]))
    for v in [*model.states, *model.alg_states, *model.parameters]:
        if v.symbol.size1() * v.symbol.size2() != 1:
            fail(f"unsupported construct: array variable '{_strip(v.symbol.name())}'")
        if v.python_type is not float and v not in model.parameters and v.symbol.name() not in (discrete or {}):
            fail(f"unsupported construct: discrete variable '{_strip(v.symbol.name())}'")

    mx_syms, sx_syms = [model.time], [ca.SX.sym("time")]

    def new(var) -> ca.SX:
        s = ca.SX.sym(_strip(var.symbol.name()))
        mx_syms.append(var.symbol)
        sx_syms.append(s)
        return s

    states = [_strip(v.symbol.name()) for v in model.states]
    state_syms = [new(v) for v in model.states]
    der_syms = [new(v) for v in model.der_states]
    algebraics = [_strip(v.symbol.name()) for v in model.alg_states]
    alg_syms = [new(v) for v in model.alg_states]
    params = {_strip(v.symbol.name()): new(v) for v in model.parameters}
    consts = {_strip(v.symbol.name()): new(v) for v in model.constants}

    def is_default(val) -> bool:  # pymoca marks an absent start value by its type
        return type(val).__name__ == "_DefaultValue"

    def is_value(val) -> bool:
        return val is not None and not (isinstance(val, float) and math.isnan(val))

    # collect every MX expression, convert them all with one expanded Function
    pending: list[ca.MX] = []

    def later(expr) -> int:
        pending.append(ca.MX(expr))
        return len(pending) - 1

    eq_rows = []
    for eq in flat_class.equations:
        mx = ca.MX(generator.src[eq])
        if not mx.is_empty():
            eq_rows.append((later(ca.vec(mx)), _equation_text(eq)))
    init_texts = [_equation_text(eq) for eq in flat_class.initial_equations]
    init_rows = []
    for i, eq in enumerate(model.initial_equations):
        text = init_texts[i] if len(init_texts) == len(model.initial_equations) else "initial equation"
        init_rows.append((later(ca.vec(ca.MX(eq))), text))
    binding_of = {}
    for v in [*model.parameters, *model.constants]:
        name = _strip(v.symbol.name())
        if isinstance(v.value, ca.MX):
            binding_of[name] = ("mx", later(v.value))
        elif is_value(v.value):
            binding_of[name] = ("num", float(v.value))
        elif isinstance(v.start, ca.MX):
            binding_of[name] = ("mx", later(v.start))
        elif is_value(v.start) and not is_default(v.start):
            binding_of[name] = ("num", float(v.start))
        else:
            fixed = getattr(getattr(flat_class.symbols.get(f"{_TOP}.{name}"), "fixed", None), "value", None)
            if fixed is False:
                fail(f"unsupported construct: parameter '{name}' with fixed=false (a parameter computed by the "
                     f"initial equations)")
            fail(f"parameter '{name}' has no value")
    start_of = {}
    for v in [*model.states, *model.alg_states]:
        if is_default(v.start) or not (isinstance(v.start, ca.MX) or is_value(v.start)):
            continue
        name = _strip(v.symbol.name())
        start_of[name] = (("mx", later(v.start)) if isinstance(v.start, ca.MX)
                          else ("num", float(v.start)))

    f = ca.Function("pymoca_model", mx_syms, pending, {"allow_free": True})
    if f.has_free():
        fail("equations reference unknown symbols "
             + ", ".join(str(s) for s in f.free_mx()))
    converted = f.expand().call(sx_syms) if pending else []

    def value(entry):
        kind, val = entry
        return ca.SX(converted[val]) if kind == "mx" else val

    def scalar_rows(spec) -> tuple[list[ca.SX], list[str]]:
        """One residual (and its equation's text) per scalar row of each converted equation."""
        exprs, labels = [], []
        for index, text in spec:
            rows = converted[index]
            for k in range(rows.numel()):
                exprs.append(rows[k])
                labels.append(text)
        return exprs, labels

    residuals, texts = scalar_rows(eq_rows)
    bindings = {name: value(entry) for name, entry in binding_of.items()}
    starts = {name: value(entry) for name, entry in start_of.items()}
    # constants are parameters that are never settable
    params.update(consts)
    # final, constant and Integer/Boolean parameters are substituted, never settable
    discrete = {_strip(v.symbol.name()) for v in model.parameters if v.python_type is not float}
    final = {name: bool(getattr(flat_class.symbols.get(f"{_TOP}.{name}"), "final", False))
             or name in consts or name in discrete for name in params}

    units, comments = {}, {}
    for name, sym in flat_class.symbols.items():
        unit = getattr(sym.unit, "value", None)
        units[_strip(name)] = "" if unit in (None, "1") else _xml_text(unescape_string(str(unit)),
                                                                      f"the unit of '{_strip(name)}'",
                                                                      lambda m, n=name: fail_at(_strip(n), m))
        comments[_strip(name)] = _xml_text(unescape_string(sym.comment or ""), f"the description of '{_strip(name)}'",
                                           lambda m, n=name: fail_at(_strip(n), m))
    init_residuals, init_text = scalar_rows(init_rows)
    fixed_states = {n for n in states
                    if getattr(getattr(flat_class.symbols.get(f"{_TOP}.{n}"), "fixed", None), "value", None) is True}
    return _Dae(states, state_syms, der_syms, algebraics, alg_syms, params, bindings, final,
                residuals, texts, sx_syms[0], starts, units, comments, init_residuals, init_text, fixed_states)


# --------------------------------------------------------------------------------------
# Structural analysis: matching, over-determined sets, BLT blocks
# --------------------------------------------------------------------------------------


def _max_matching(adj: list[list[int]], n_vars: int) -> list[int]:
    """Maximum bipartite matching equations -> unknowns; ``match_of_var[v] = eq or -1``.

    Duff's MC21 (ACM TOMS 7, 1981): for every equation a depth-first search of alternating
    paths, each equation looking first for an unmatched unknown of its own (the cheap
    assignment; a matched unknown stays matched, so each equation's look-ahead pointer only
    moves forward) before following a matched one. Unknowns are marked visited per search by a
    stamp, so a chain of ``n`` equations costs ``O(n)``, not ``O(n^2)``.
    """
    match_of_var = [-1] * n_vars
    stamp = [-1] * n_vars
    look = [0] * len(adj)
    for root in range(len(adj)):
        path, via, pos = [root], [], [0]
        while path:
            eq = path[-1]
            row, k = adj[eq], look[eq]
            while k < len(row) and match_of_var[row[k]] != -1:
                k += 1
            look[eq] = k
            if k < len(row):              # a free unknown: augment along the path
                match_of_var[row[k]] = eq
                for i, v in enumerate(via):
                    match_of_var[v] = path[i]
                break
            i = pos[-1]
            while i < len(row) and stamp[row[i]] == root:
                i += 1
            if i == len(row):             # a dead end: back up
                path.pop()
                pos.pop()
                if via:
                    via.pop()
                continue
            v = row[i]
            stamp[v] = root
            pos[-1] = i + 1
            via.append(v)
            path.append(match_of_var[v])
            pos.append(0)
    return match_of_var


def _overdetermined(adj, match_of_var, n_eqs) -> tuple[list[int], list[int]]:
    """Equations and unknowns reachable by alternating paths from unmatched equations."""
    matched_eqs = set(m for m in match_of_var if m >= 0)
    eq_seen = [e for e in range(n_eqs) if e not in matched_eqs]
    todo, eqs, vars_ = list(eq_seen), set(eq_seen), set()
    while todo:
        e = todo.pop()
        for v in adj[e]:
            if v not in vars_:
                vars_.add(v)
                m = match_of_var[v]
                if m >= 0 and m not in eqs:
                    eqs.add(m)
                    todo.append(m)
    return sorted(eqs), sorted(vars_)


def _tarjan_blocks(adj, eq_of_var, var_of_eq) -> list[list[int]]:
    """Strongly connected components of the equation graph, dependencies first.

    Equation ``e`` depends on equation ``eq_of_var[v]`` for every unknown ``v`` it
    contains other than its own matched unknown.
    """
    n = len(adj)
    index, low, on_stack = [-1] * n, [0] * n, [False] * n
    stack, blocks, counter = [], [], 0
    for root in range(n):
        if index[root] != -1:
            continue
        work = [(root, iter(adj[root]))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack[root] = True
        while work:
            e, it = work[-1]
            advanced = False
            for v in it:
                w = eq_of_var[v]
                if w == e:
                    continue
                if index[w] == -1:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack[w] = True
                    work.append((w, iter(adj[w])))
                    advanced = True
                    break
                if on_stack[w]:
                    low[e] = min(low[e], index[w])
            if advanced:
                continue
            work.pop()
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[e])
            if low[e] == index[e]:
                block = []
                while True:
                    w = stack.pop()
                    on_stack[w] = False
                    block.append(w)
                    if w == e:
                        break
                blocks.append(sorted(block))
    return blocks


def _solve(dae: _Dae, known: list[ca.SX], fail) -> dict[str, ca.SX]:
    """Solve the residuals for ``[der(x); z]``; ``{unknown name: expression in known}``."""
    unknown_syms = dae.der_syms + dae.alg_syms
    unknown_names = [f"der({s})" for s in dae.states] + dae.algebraics
    g = ca.vertcat(*dae.residuals) if dae.residuals else ca.SX(0, 1)
    w = ca.vertcat(*unknown_syms) if unknown_syms else ca.SX(0, 1)
    n_eqs, n_vars = g.numel(), w.numel()
    sp = ca.jacobian(g, w).sparsity() if n_eqs and n_vars else ca.Sparsity(n_eqs, n_vars)
    # adj: the unknowns an equation can be solved for (structural Jacobian); deps: every
    # unknown it references, including those inside if-conditions (for the block order)
    adj = [[] for _ in range(n_eqs)]
    for r, c in zip(*sp.get_triplet()):
        adj[r].append(c)
    index_of = {s.name(): i for i, s in enumerate(unknown_syms)}
    deps = [sorted({index_of[s.name()] for s in ca.symvar(res) if s.name() in index_of}
                   | set(adj[e])) for e, res in enumerate(dae.residuals)]

    def eqs_text(eqs, limit=4):
        shown = "; ".join(f"'{dae.residual_text[e]}'" for e in eqs[:limit])
        return shown + (f"; ... ({len(eqs)} equations)" if len(eqs) > limit else "")

    match_of_var = _max_matching(adj, n_vars)
    unmatched_vars = [v for v in range(n_vars) if match_of_var[v] == -1]
    if n_eqs != n_vars or unmatched_vars:
        over_eqs, over_vars = _overdetermined(adj, match_of_var, n_eqs)
        if n_eqs < n_vars and not over_eqs:
            missing = ", ".join(unknown_names[v] for v in unmatched_vars[:6])
            fail(f"underdetermined: {n_eqs} equations for {n_vars} unknowns; no equation "
                 f"determines {missing}")
        empty = [e for e in over_eqs if not adj[e]]
        if empty:
            fail(f"structurally singular DAE: {eqs_text(empty)} "
                 f"{'involves' if len(empty) == 1 else 'involve'} no unknown, only states, "
                 f"inputs and parameters (a constraint between states: index > 1, and there "
                 f"is no index reduction; or a redundant equation)")
        names = ", ".join(unknown_names[v] for v in over_vars[:6])
        fail(f"structurally singular DAE: {eqs_text(over_eqs)} over-determine "
             f"{names or 'nothing'} (index > 1, and there is no index reduction; or "
             f"missing/redundant equations)")

    var_of_eq = [-1] * n_eqs
    for v, e in enumerate(match_of_var):
        var_of_eq[e] = v
    blocks = _tarjan_blocks(deps, match_of_var, var_of_eq)

    # Each block's residuals, their Jacobian in the block's unknowns and their value at zero are
    # formed on the raw residuals (a few nodes) and the earlier blocks' solutions substituted in
    # one call afterwards: working on the substituted residuals instead would walk every earlier
    # solution again (quadratic in the length of a chain of algebraic links).
    solved: dict[str, ca.SX] = {}
    for block in blocks:
        vars_ = [var_of_eq[e] for e in block]
        raw = ca.vertcat(*[dae.residuals[e] for e in block])
        wb = ca.vertcat(*[unknown_syms[v] for v in vars_])
        jac_raw = ca.jacobian(raw, wb)
        raw0 = ca.substitute(raw, wb, ca.SX.zeros(wb.shape))
        earlier = [s for s in ca.symvar(raw) if s.name() in solved]
        if earlier:
            jac, g0 = ca.substitute([jac_raw, raw0], earlier, [solved[s.name()] for s in earlier])
        else:
            jac, g0 = jac_raw, raw0
        if ca.depends_on(jac_raw, wb) and ca.depends_on(jac, wb):
            names = ", ".join(unknown_names[v] for v in vars_[:6])
            fail(f"nonlinear algebraic {'loop' if len(block) > 1 else 'equation'} in "
                 f"{names}: {eqs_text(block)}; only blocks linear in their unknowns are "
                 f"solved")
        if len(block) == 1:
            sol = -g0 / jac
        else:
            sol = ca.solve(jac, -g0)
        for i, v in enumerate(vars_):
            solved[unknown_syms[v].name()] = sol[i]
    by_sym = solved
    everything = ca.vertcat(*solved.values()) if solved else ca.SX(0, 1)
    leftover = {s.name() for s in ca.symvar(everything)} - {k.name() for k in known}
    if leftover:  # cannot happen for a correct BLT order; guard the invariant
        fail("internal error: unsolved symbols " + ", ".join(sorted(leftover)))
    return {name: by_sym[sym.name()] for name, sym in zip(unknown_names, unknown_syms)}


# --------------------------------------------------------------------------------------
# Public entry point
# --------------------------------------------------------------------------------------


def load_explicit_ode(modelica_dir: Path, model_name: str, *,
                      progress: Callable[[str], None] | None = None) -> ExplicitODE:
    """Load ``model_name`` (e.g. ``"WMR.Plants.Kinematic"``) from ``modelica_dir``.

    Parameters
    ----------
    modelica_dir : Path
        The folder holding the model's top-level package (``WMR/`` or ``WMR.mo``).
    model_name : str
        The model's full Modelica name.
    progress : callable, optional
        ``progress(stage)`` is called as each stage starts (``"parsing 3 files (420 lines)"``,
        ``"flattening (pymoca)"``, ``"solving 12 equations"``, ...).

    Returns
    -------
    ExplicitODE
        ``xdot = f(t, x, u, p)``, ``y = g(t, x, u, p)`` with the Modelica inputs, outputs, states
        and settable parameters.

    Raises
    ------
    ModelicaBuildError
        One line naming the file (and the line where there is one) and the cause.

    Notes
    -----
    pymoca's parser and flattening recurse a few Python frames per level of an expression (a
    sum of ``n`` terms is ``n`` levels deep), so the front end runs in a thread of its own with
    a stack of :data:`_STACK_BYTES` and a recursion limit of :data:`_RECURSION_LIMIT` (restored
    when it ends); brackets nested deeper than :data:`~.modelica_source.MAX_NESTING` are refused
    before parsing.
    """
    modelica_dir = Path(modelica_dir)
    files = model_source_files(modelica_dir, model_name)
    try:
        return _with_deep_stack(lambda: _load(modelica_dir, model_name, files, progress or (lambda _s: None)))
    except RecursionError:
        path, line = longest_statement(files)
        raise ModelicaBuildError(f"{path}:{line}: model {model_name}: an expression nested too deeply for pymoca "
                                 f"(RecursionError; the longest statement starts here): split it with "
                                 f"intermediate variables") from None


#: Stack of the front end's thread (virtual memory: only the pages a deep expression touches are used).
_STACK_BYTES = 512 << 20
#: Python recursion limit while the front end runs (a 20,000-term sum takes about 100,000 frames).
_RECURSION_LIMIT = 400_000


def _with_deep_stack(work: Callable[[], ExplicitODE]) -> ExplicitODE:
    """``work()`` in a thread with a deep stack and a raised recursion limit, its error re-raised here.

    Falls back to the calling thread when no such thread can be made (a limit on virtual memory).
    The thread is a daemon: a signal ending the caller (its ``join`` is interruptible) does not wait
    for it.
    """
    result: dict[str, object] = {}

    def target() -> None:
        try:
            result["value"] = work()
        except BaseException as exc:  # re-raised in the caller's thread
            result["error"] = exc

    old_limit, old_stack = sys.getrecursionlimit(), threading.stack_size()
    thread = threading.Thread(target=target, name="wmr-modelica-front-end", daemon=True)
    try:
        threading.stack_size(_STACK_BYTES)
        sys.setrecursionlimit(max(old_limit, _RECURSION_LIMIT))
        try:
            thread.start()
        finally:
            threading.stack_size(old_stack)
    except (RuntimeError, ValueError, MemoryError):
        sys.setrecursionlimit(old_limit)
        return work()
    try:
        thread.join()
    finally:
        sys.setrecursionlimit(old_limit)
    if "error" in result:
        raise result["error"]
    return result["value"]


def _load(modelica_dir: Path, model_name: str, files: list[Path], progress: Callable[[str], None]) -> ExplicitODE:
    """:func:`load_explicit_ode` in the calling thread."""
    progress(f"parsing {len(files)} file{'s' if len(files) != 1 else ''}")
    tree, class_files = _parse_library(files, model_name)
    model_file = class_files.get(model_name)
    cls = _find_class(tree, model_name)
    if cls is None or model_file is None:
        raise ModelicaBuildError(f"{files[0]}: model {model_name} not found")
    if cls.type not in ("model", "block", "class"):
        raise ModelicaBuildError(f"{model_file}: {model_name} is a {cls.type}, not a model")

    def fail(msg: str):
        raise ModelicaBuildError(f"{model_file}: model {model_name}: {_one_line(msg)}")

    def fail_at(name: str, msg: str):
        """``fail(msg)`` naming the file and line where variable ``name`` (flat) is declared."""
        d = decls.get(name)
        _raise_at(d.where if d is not None else None, model_name, msg, fail)

    used: dict[str, object] = {}
    conditionals: list[ConditionalComponent] = []
    decls = _declarations(cls, used=used, conditionals=conditionals)
    for name in inline_package_constants(list(used.values()), fail):
        used.setdefault(name, None)
    enumerations_as_integers(list(c for c in used.values() if c is not None), fail)
    flat_class, generator, lowered = _translate(tree, model_name, fail, conditionals, progress)
    dae = _to_sx(generator, flat_class, fail, lowered.pre, fail_at)
    top = sorted((n for n, d in decls.items() if d.top_level and f"{_TOP}.{n}" in flat_class.symbols),
                 key=lambda n: decls[n].order)
    inputs = [n for n in top if "input" in decls[n].prefixes]
    for n in inputs:
        kind = flat_class.symbols[f"{_TOP}.{n}"].type.name
        if kind != "Real":
            path, line = decls[n].where or (model_file, 1)
            raise ModelicaBuildError(f"{path}:{line}: model {model_name}: unsupported construct: input {kind} '{n}' "
                                     f"(the FMUs take Real inputs only; declare it 'input Real {n}' and compare it "
                                     f"with a threshold)")
    discrete = [_strip(n) for n in lowered.discrete]
    outputs = [n for n in top if "output" in decls[n].prefixes and n not in discrete]

    input_syms = _take_inputs(dae, inputs, fail)
    held_syms = _take_held(dae, lowered)
    if held_syms and dae.init_residuals:
        fail(f"unsupported construct: initial equations ('{dae.init_text[0]}' ...) in a model with events")
    settable = [n for n in top if n in dae.params and isinstance(dae.param_bindings[n], float)
                and not dae.param_final[n]]
    raw_residuals = list(dae.residuals)
    params = _ParameterSubstitution(dae, settable, fail)
    _check_parameters(dae, params, flat_class, fail_at)
    dae.residuals = params.substitute(raw_residuals)
    progress(f"solving {len(dae.residuals)} equations (block-triangular)")
    solution = _solve(dae, [dae.time, *dae.state_syms, *input_syms, *params.symbols, *held_syms], fail)
    if dae.init_residuals:
        init = _InitialSystem(dae, solution, params, input_syms, inputs, fail)
        fixed = init.parameters_used(settable)
        if fixed:   # the initial state follows them: fix them (substituted), so none is a dead start value
            settable = [n for n in settable if n not in fixed]
            params = _ParameterSubstitution(dae, settable, fail)
            dae.residuals = params.substitute(raw_residuals)
            solution = _solve(dae, [dae.time, *dae.state_syms, *input_syms, *params.symbols, *held_syms], fail)
            init = _InitialSystem(dae, solution, params, input_syms, inputs, fail)
        dae.starts.update(init.solve())

    # outputs: states, inputs or solved algebraics
    exprs = dict(zip(dae.states, dae.state_syms))
    exprs.update(zip(inputs, input_syms))
    exprs.update({n: solution[n] for n in dae.algebraics})
    for n in outputs:
        if n not in exprs:
            fail(f"output '{n}' is not a Real variable of the model")
    names, order = _name_and_order_states(dae, outputs, exprs, decls)

    def var(name: str, flat: str, start=None) -> Variable:
        d = decls.get(flat)
        desc = d.comment if d is not None and d.comment else dae.comments.get(flat, "")
        desc = _xml_text(desc, f"the description of '{name}'", lambda m: fail_at(flat, m))
        if start is None:
            start = dae.starts.get(flat, 0.0)
        return Variable(name=name, unit=dae.units.get(flat, ""), description=desc,
                        start=params.evaluate(start, f"the start value of '{flat}'"))

    states = []
    for i in order:
        own, name = dae.states[i], names[i]
        if name == own:
            states.append(var(name, own))
        else:  # an output alias: its declaration, the state's start unless it has its own
            v = var(name, name, dae.starts.get(name, dae.starts.get(own, 0.0)))
            states.append(v if v.description else var(name, own, v.start))
    state_start = {v.name: v.start for v in states}

    x_vec = _column([dae.state_syms[i] for i in order])
    u_vec, p_vec = _column(input_syms), _column(params.symbols)
    xdot_vec = _column([solution[f"der({dae.states[i]})"] for i in order])
    y_vec = _column([exprs[n] for n in outputs])
    args, arg_names = [dae.time, x_vec, u_vec, p_vec], ["t", "x", "u", "p"]
    events = None
    if held_syms:
        args, arg_names = [*args, _column(held_syms)], [*arg_names, "d"]
        x0 = [state_start[v.name] for v in states]
        u0 = [var(n, n).start for n in inputs]
        events = _events(dae, solution, lowered, flat_class, args, [x0, u0, params.defaults], var,
                         set(top) & {n for n in top if "output" in decls[n].prefixes}, fail)
    rhs = ca.Function("rhs", args, [xdot_vec, y_vec], arg_names, ["xdot", "y"])
    checked = ca.vertcat(xdot_vec, y_vec, *([events.indicators(*args)] if events else []))
    return ExplicitODE(
        name=model_name,
        description=_xml_text(unescape_string(cls.comment or ""), "the model's description",
                              lambda m: _raise_at(getattr(cls, WHERE, None), model_name, m, fail)),
        states=states,
        inputs=[var(n, n) for n in inputs],
        outputs=[var(n, n, state_start.get(n)) for n in outputs],
        parameters=[var(n, n, dae.param_bindings[n]) for n in settable],
        rhs=rhs,
        time_dependent=bool(ca.depends_on(checked, dae.time)),
        source_files=[str(f) for f in _dependency_files(used, class_files, files)],
        events=events,
    )


_RELATION = {">": lambda z: z > 0, ">=": lambda z: z >= 0, "<": lambda z: z < 0, "<=": lambda z: z <= 0}
_MAX_EVENT_ITERATIONS = 100   # the C layer's WMR_EV_MAX_ITER (c/wmr_events.h)
#: Hysteresis of a relation with an event indicator, relative to 1 + |lhs| + |rhs|: far above the
#: rounding of ``lhs - rhs`` (1e-16 relative), so a switched mode's indicator is on its own side, and
#: small against any tolerance of interest. An importer's overshoot past the root does not matter: it
#: is in the direction of the crossing (the switched indicator is then further on its side).
HYSTERESIS = 1e-10


def _mode_update(op: str, z: ca.SX, scale: ca.SX, m: ca.SX) -> tuple[ca.SX, ca.SX]:
    """(event indicator, next mode) of a relation ``lhs op rhs`` with ``z = lhs - rhs`` and mode ``m``.

    With ``s = z`` for ``>``/``>=`` and ``s = -z`` for ``<``/``<=`` the relation is true for
    ``s > 0``; the indicator is ``r = s + eps`` while the mode is true and ``s - eps`` while it is
    false (``eps = HYSTERESIS * (1 + |lhs| + |rhs|)``), and at an event the mode becomes
    ``r > 0`` (true before) or ``r >= 0`` (false before). So an importer that stops exactly on
    ``r = 0`` still switches the mode, the switched mode's indicator is ``2 eps`` away from zero
    on its own side (no toggling in the event iteration), and the relation switches within
    ``eps`` of its exact threshold (``>`` and ``>=`` differ only there).
    """
    s = z if op in (">", ">=") else -z
    eps = HYSTERESIS * (1 + scale)
    r = s + (2 * m - 1) * eps
    return r, ca.if_else(m, r > 0, r >= 0)


def _take_held(dae: _Dae, lowered: Lowered) -> list[ca.SX]:
    """Remove the held event symbols (modes, then pre values) from the algebraic unknowns."""
    names = [_strip(m.name) for m in lowered.modes] + [_strip(lowered.pre[n]) for n in lowered.discrete]
    index = {n: i for i, n in enumerate(dae.algebraics)}
    syms = [dae.alg_syms[index[n]] for n in names]
    keep = [i for i, n in enumerate(dae.algebraics) if n not in set(names)]
    dae.algebraics = [dae.algebraics[i] for i in keep]
    dae.alg_syms = [dae.alg_syms[i] for i in keep]
    return syms


def _events(dae: _Dae, solution: dict[str, ca.SX], lowered: Lowered, flat_class, args: list[ca.SX],
            defaults: list[list[float]], var, outputs: set[str], fail) -> Events:
    """The :class:`Events` of a lowered model: indicators, the update of ``d`` and its start values.

    The indicators are the relations' ``lhs - rhs`` that depend on the time, states or inputs
    (the others change only at events, where the update re-evaluates them). The start values
    of ``d`` are the fixed point of the event iteration at the defaults (``pre(v) = v.start``
    first), the values the FMU starts from.
    """
    t, x, u = args[0], args[1], args[2]
    continuous_args = ca.vertcat(t, x, u)
    z = [solution[_strip(m.indicator)] for m in lowered.modes]
    continuous = [k for k, zk in enumerate(z) if ca.depends_on(zk, continuous_args)
                  and lowered.modes[k].name not in lowered.time_modes]  # time events: no indicator
    d = args[4]
    next_values = []
    for k, (m, zk) in enumerate(zip(lowered.modes, z)):
        if k in continuous:   # hysteresis: see _mode_update
            z[k], nxt = _mode_update(m.op, zk, solution[_strip(m.scale)], d[k])
        else:                 # a relation of discrete values only: exact
            nxt = _RELATION[m.op](zk)
        next_values.append(ca.SX(nxt))
    types = [flat_class.symbols[n].type.name for n in lowered.discrete]
    for n, kind in zip(lowered.discrete, types):
        e = solution[_strip(n)]
        next_values.append(e != 0 if kind == "Boolean" else e)
    indicators = ca.Function("indicators", args, [_column([z[k] for k in continuous])],
                             ["t", "x", "u", "p", "d"], ["z"])
    update = ca.Function("update", args, [_column(next_values)], ["t", "x", "u", "p", "d"], ["d_next"])

    n_modes = len(lowered.modes)
    d0 = [0.0] * n_modes + [float(var(_strip(n), _strip(n)).start) for n in lowered.discrete]
    events = Events(discrete=[], n_modes=n_modes, indicators=indicators, update=update,
                    relations=[lowered.modes[k].text for k in continuous])
    d = events.iterate(0.0, *defaults, d0, _MAX_EVENT_ITERATIONS)
    if d is None:
        fail(f"the event iteration at the start values finds no fixed point in {_MAX_EVENT_ITERATIONS} passes")
    if not all(math.isfinite(v) for v in d):
        fail("the event iteration at the start values gives a non-finite discrete value")
    held = [Variable(name=_strip(m.name), description=f"mode of '{m.text}'", start=d[k])
            for k, m in enumerate(lowered.modes)]
    held += [Variable(name=_strip(lowered.pre[n]), description=f"pre({_strip(n)})", start=d[n_modes + j])
             for j, n in enumerate(lowered.discrete)]
    observed = []
    for j, (n, kind) in enumerate(zip(lowered.discrete, types)):
        if n in lowered.hidden_conditions:
            continue
        v = var(_strip(n), _strip(n))
        observed.append(DiscreteVariable(name=v.name, unit=v.unit, description=v.description,
                                         start=d[n_modes + j], index=n_modes + j, type=kind,
                                         output=v.name in outputs))
    events.discrete, events.observed = held, observed
    events.next_time, events.enable = next_time_function(lowered, solution, args, n_modes, _strip, fail, defaults)
    return events


class _InitialSystem:
    """The ``initial equation`` section: which states it determines, solved at ``t = 0``.

    The unknowns are the states that appear in an initial equation (as ``x`` or ``der(x)``);
    every other state starts at its start value (``fixed = true`` in Modelica's terms). The
    derivatives and algebraics are replaced by their solved expressions, so ``der(x) = 0``
    means a steady state of the ODE. The system is solved by Newton's method from the start
    values at the default parameter values -- the FMU's state start values are the solution,
    and the parameters it depends on are not settable (see :meth:`parameters_used`), so the
    start value of the FMU is never stale. An initial equation that depends on an input is
    refused (the FMU cannot re-solve its initial state when the input's value changes).
    """

    def __init__(self, dae: _Dae, solution: dict[str, ca.SX], params: "_ParameterSubstitution",
                 input_syms: list[ca.SX], inputs: list[str], fail):
        self._dae, self._fail, self._params = dae, fail, params
        derived = [*dae.der_syms, *dae.alg_syms]
        values = [solution[f"der({n})"] for n in dae.states] + [solution[n] for n in dae.algebraics]
        res = params.substitute(dae.init_residuals)
        res = list(ca.substitute([ca.SX(r) for r in res], derived, values)) if derived else res
        res = list(ca.substitute([ca.SX(r) for r in res], [dae.time], [ca.SX(0.0)]))
        self.residuals = res
        for r, text in zip(res, dae.init_text):
            for u, name in zip(input_syms, inputs):
                if ca.depends_on(r, u):
                    fail(f"unsupported construct: initial equation '{text}' depends on the input '{name}' "
                         f"(the FMU cannot re-solve its initial state when an input changes)")
        raw = [ca.SX(r) for r in dae.init_residuals]
        self.unknowns = [i for i, (x, dx) in enumerate(zip(dae.state_syms, dae.der_syms))
                         if any(ca.depends_on(r, x) or ca.depends_on(r, dx) for r in raw)]
        for i in self.unknowns:
            if dae.states[i] in dae.fixed_states:
                fail(f"unsupported construct: state '{dae.states[i]}' has a fixed start value (fixed = true) and "
                     f"appears in the initial equations (over-determined)")
        if len(self.unknowns) != len(res):
            names = ", ".join(dae.states[i] for i in self.unknowns) or "no state"
            fail(f"unsupported construct: {len(res)} initial equation(s) ('{dae.init_text[0]}' ...) for "
                 f"{len(self.unknowns)} state(s) they mention ({names}); the front end needs one "
                 f"initial equation per state it determines")

    def parameters_used(self, settable: list[str]) -> list[str]:
        """The settable parameters the initial state depends on."""
        return [n for n, s in zip(settable, self._params.symbols)
                if any(ca.depends_on(r, s) for r in self.residuals)]

    def solve(self) -> dict[str, float]:
        """``{state: initial value}`` of the states the initial equations determine."""
        dae = self._dae
        x0 = [self._params.evaluate(dae.starts.get(n, 0.0), f"the start value of '{n}'") for n in dae.states]
        known = [i for i in range(len(dae.states)) if i not in self.unknowns]
        r = _column(self.residuals)
        if known:    # the states no initial equation mentions keep their start values
            r = ca.substitute(r, _column([dae.state_syms[i] for i in known]), ca.DM([x0[i] for i in known]))
        unknown = _column([dae.state_syms[i] for i in self.unknowns])
        f = ca.Function("init", [unknown, _column(self._params.symbols)], [r, ca.jacobian(r, unknown)])
        pv = ca.DM(self._params.defaults) if self._params.defaults else ca.DM(0, 1)
        z = ca.DM([x0[i] for i in self.unknowns])
        for _ in range(50):
            val, jac = f(z, pv)
            if float(ca.norm_inf(val)) <= 1e-13 * (1.0 + float(ca.norm_inf(z))):
                break
            step = ca.solve(jac, val) if float(abs(ca.det(jac))) > 0 else ca.DM.nan(z.shape)
            if not all(math.isfinite(float(v)) for v in ca.vertsplit(step)):
                self._fail(f"unsupported construct: the initial equations ('{dae.init_text[0]}' ...) are "
                           f"singular for {', '.join(dae.states[i] for i in self.unknowns)}")
            z = z - step
        else:
            self._fail(f"the initial equations ('{dae.init_text[0]}' ...) do not converge (Newton, 50 steps)")
        return {dae.states[i]: float(z[k]) for k, i in enumerate(self.unknowns)}


def _column(items: list[ca.SX]) -> ca.SX:
    return ca.vertcat(*items) if items else ca.SX(0, 1)


def _take_inputs(dae: _Dae, inputs: list[str], fail) -> list[ca.SX]:
    """Remove the top-level inputs from the algebraic unknowns; return their symbols."""
    for n in inputs:
        if n not in dae.algebraics:
            fail(f"input '{n}' is differentiated or not a scalar Real variable")
    syms = [dae.alg_syms[dae.algebraics.index(n)] for n in inputs]
    keep = [i for i, n in enumerate(dae.algebraics) if n not in inputs]
    dae.algebraics = [dae.algebraics[i] for i in keep]
    dae.alg_syms = [dae.alg_syms[i] for i in keep]
    return syms


def _name_and_order_states(dae: _Dae, outputs: list[str], exprs: dict[str, ca.SX],
                           decls: dict) -> tuple[list[str], list[int]]:
    """Name each component state after the top-level output that is an alias of it
    (``x = body.x`` -> state ``x``); order the states as the top-level declarations."""
    names = list(dae.states)
    taken = set(names)
    state_of = {s.name(): i for i, s in enumerate(dae.state_syms)}
    for n in outputs:
        e = exprs[n]
        if not e.is_symbolic():
            continue
        i = state_of.get(e.name())
        if i is not None and ca.is_equal(e, dae.state_syms[i]) and "." in names[i] and n not in taken:
            names[i] = n
            taken.add(n)
    top_order = {n: d.order for n, d in decls.items() if d.top_level}
    order = sorted(range(len(names)), key=lambda i: top_order.get(names[i], len(decls) + i))
    return names, order


class _ParameterSubstitution:
    """Settable parameters as symbols; every other parameter substituted by its binding."""

    def __init__(self, dae: _Dae, settable: list[str], fail):
        self.symbols = [dae.params[n] for n in settable]
        self.defaults = [float(dae.param_bindings[n]) for n in settable]
        values = _parameter_expressions(dae, settable, fail)
        self.values = values    # every parameter as an expression of the settable ones
        chosen = set(settable)
        others = [n for n in dae.params if n not in chosen]
        self._syms = [dae.params[n] for n in others]
        self._exprs = [values[n] for n in others]
        self._fail = fail

    def substitute(self, exprs: list[ca.SX]) -> list[ca.SX]:
        if not self._syms or not exprs:
            return list(exprs)
        return list(ca.substitute([ca.SX(e) for e in exprs], self._syms, self._exprs))

    def evaluate(self, value, what: str) -> float:
        """A start value (number or parameter expression) at the default parameter values."""
        if not isinstance(value, ca.SX):
            return float(value)
        e = self.substitute([value])[0]
        free = {s.name() for s in ca.symvar(e)} - {s.name() for s in self.symbols}
        if free:
            self._fail(f"{what} depends on the variable(s) {', '.join(sorted(free))}")
        f = ca.Function("start", [_column(self.symbols)], [e])
        return float(f(ca.DM(self.defaults) if self.defaults else ca.DM(0, 1)))


def _check_parameters(dae: _Dae, params: _ParameterSubstitution, flat_class,
                      fail_at: Callable[[str, str], None]) -> None:
    """Refuse a parameter whose value at the defaults is not finite (``1/0``, ``sqrt(-1)``), a settable
    parameter whose start value lies outside its ``min``/``max``, and any variable whose ``min``
    exceeds its ``max``.

    The values are those the FMU starts from (settable parameters at their start values, every
    other parameter through its binding); ``min``/``max`` given by parameter expressions are
    evaluated the same way, those that are not parameter expressions are not checked. A computed
    parameter outside its bounds is not refused (other tools warn at initialisation; the bounds are
    not written into ``modelDescription.xml``). ``fail_at(name, message)`` raises, naming where
    ``name`` is declared.
    """
    names = list(dae.params)
    if names:
        f = ca.Function("parameter_values", [_column(params.symbols)], [_column([params.values[n] for n in names])])
        values = f(ca.DM(params.defaults) if params.defaults else ca.DM(0, 1)).full().ravel()
    else:
        values = []
    value_of = dict(zip(names, (float(v) for v in values)))
    settable = {s.name() for s in params.symbols}
    for name, v in value_of.items():
        if not math.isfinite(v):
            sym = flat_class.symbols.get(f"{_TOP}.{name}")
            binding = _expr_text(sym.value) if sym is not None and sym.value is not None else "its binding"
            fail_at(name, f"parameter '{name}' = {binding} is {v} at the default parameter values (not a finite number)")
    for flat, sym in flat_class.symbols.items():
        name = _strip(flat)
        lo, hi = (constant_value(getattr(sym, a, None), flat_class) for a in ("min", "max"))
        if lo is not None and hi is not None and lo > hi:
            fail_at(name, f"'{name}' has min = {lo:g} > max = {hi:g} (contradictory bounds)")
        v = value_of.get(name) if name in settable else None
        if v is not None and ((lo is not None and v < lo) or (hi is not None and v > hi)):
            fail_at(name, f"parameter '{name}' = {v:g} is outside its bounds [{'-inf' if lo is None else f'{lo:g}'}, "
                 f"{'inf' if hi is None else f'{hi:g}'}]")


def _parameter_expressions(dae: _Dae, settable: list[str], fail) -> dict[str, ca.SX]:
    """Every parameter as an expression of the settable ones (bindings substituted)."""
    settable_syms = {dae.params[n].name() for n in settable}
    name_of = {s.name(): n for n, s in dae.params.items()}
    values: dict[str, ca.SX] = {n: dae.params[n] for n in settable}
    visiting: set[str] = set()

    def value(n: str) -> ca.SX:
        if n in values:
            return values[n]
        if n in visiting:
            fail(f"parameter '{n}' is bound to itself through other parameters")
        visiting.add(n)
        b = dae.param_bindings[n]
        if isinstance(b, float):
            result = ca.SX(b)
        else:
            deps = [s for s in ca.symvar(b) if s.name() not in settable_syms]
            for s in deps:
                if s.name() not in name_of:
                    fail(f"the binding of parameter '{n}' depends on the variable "
                         f"'{s.name()}'")
            result = ca.substitute(b, ca.vertcat(*deps), ca.vertcat(
                *[value(name_of[s.name()]) for s in deps])) if deps else b
        visiting.discard(n)
        values[n] = result
        return result

    for n in dae.params:
        value(n)
    return values
