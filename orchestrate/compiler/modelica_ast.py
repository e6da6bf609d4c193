"""Rewrites of pymoca 0.12's Modelica AST for what its flattening does not take care of.

Applied by :mod:`.frontend` to a freshly parsed library (nothing outside one build is touched):

* **Package constants** (:func:`inline_package_constants`): pymoca resolves a constant of an
  enclosing package (``pi``, ``Lib.pi``, ``Lib.Consts.e``) in a modification but leaves it an
  unknown name in an equation. Every such reference in the equations of the classes a model uses
  is replaced by the constant's value, the value's own references resolved in the package the
  constant is declared in (Modelica 3.5 section 5.3, by pymoca's own name lookup).
* **Enumerations** (:func:`enumerations_as_integers`): a variable or parameter of an enumeration
  type (section 4.8.5) becomes an ``Integer`` and every literal ``E.b`` its ordinal (1, 2, ...),
  so relations and ``when`` on them work as on integers; the FMU shows the ordinal (an Integer).
* **Conditional components** (section 4.4.5: ``Sub s if use;``): pymoca's parser drops the
  condition. :func:`parse_modelica` parses as pymoca does and keeps it on the symbol
  (:data:`CONDITION`); after flattening, :func:`remove_disabled_components` evaluates it at the
  parameter values and removes a disabled component's variables and equations. A disabled
  component still connected or referenced, or a condition that is not a parameter expression, is
  refused (``fail``): connections to a removed component are not dropped here.

:func:`walk_expr` is the one traversal of expression and equation trees they share with the front
end (an explicit stack: a sum of ``n`` terms is ``n`` levels deep).
"""

from __future__ import annotations

import copy
import operator
from dataclasses import dataclass
from typing import Callable, Iterator

from orchestrate.checks import is_number
from orchestrate.errors import WmrCosimError

__all__ = ["BASE_PREFIX", "CONDITION", "WHERE", "Condition", "ConditionalComponent", "parse_modelica", "walk_expr", "constant_value",
           "lookup", "inline_package_constants", "enumerations_as_integers", "remove_disabled_components"]

#: Attribute of a pymoca ``Symbol`` holding its :class:`Condition` (set by :func:`parse_modelica`).
CONDITION = "_wmr_condition"
#: Attribute of a pymoca ``Symbol`` or ``Class`` holding ``(file, line)`` of its declaration (set by
#: :func:`parse_modelica` when given the file's path).
WHERE = "_wmr_where"
#: Attribute of a pymoca ``Class`` defined by a short class definition with a prefix
#: (``connector RealInput = input Real``) holding the prefix words (``("input",)``), which pymoca's
#: parser drops (set by :func:`parse_modelica`).
BASE_PREFIX = "_wmr_base_prefix"


@dataclass
class Condition:
    """The condition of a conditional component declaration as parsed (in its class's scope)."""

    expression: object
    line: int


@dataclass
class ConditionalComponent:
    """A conditional component of the instance tree: ``name`` flat (without the wrapper prefix),
    ``scope`` the flat prefix of the class declaring it (``""`` at the top, ``"a.b."`` inside)."""

    name: str
    scope: str
    condition: Condition


def parse_modelica(text: str, path=None):
    """Parse Modelica ``text`` as ``pymoca.parser.parse_text`` does (no cache), conditions kept.

    Parameters
    ----------
    text : str
        A Modelica file.
    path : Path, optional
        The file ``text`` was read from: each component's ``Symbol`` and each ``Class`` gets
        ``(path, line)`` as attribute :data:`WHERE` (for messages naming the declaration).

    Returns
    -------
    pymoca.parser.ModelicaFile
        The parsed file; a conditional component's ``Symbol`` has a :class:`Condition` as
        attribute :data:`CONDITION`; with ``path``, symbols and classes have :data:`WHERE`; a short
        class definition with a prefix (``= input Real``) has the prefix as :data:`BASE_PREFIX`.

    Raises
    ------
    pymoca.parser.ModelicaSyntaxError
        As pymoca does.
    """
    import antlr4
    from pymoca import parser

    class Listener(parser.ASTListener):
        def exitComponent_declaration(self, ctx):
            symbol, condition = self.ast[ctx], ctx.condition_attribute()
            super().exitComponent_declaration(ctx)
            if condition is not None:
                setattr(symbol, CONDITION, Condition(self.ast[condition.expression()], condition.start.line))
            if path is not None:
                setattr(symbol, WHERE, (path, ctx.start.line))

        def exitClass_spec_base(self, ctx):
            cls = self.class_node
            super().exitClass_spec_base(ctx)
            prefix = ctx.base_prefix()
            words = tuple(t.getText() for t in prefix.type_prefix().getChildren()) if prefix is not None else ()
            if words:
                setattr(cls, BASE_PREFIX, words)

        def exitClass_definition(self, ctx):
            cls = self.ast[ctx]
            super().exitClass_definition(ctx)
            if path is not None:
                setattr(cls, WHERE, (path, ctx.start.line))

    lexer = parser.ModelicaLexer(antlr4.InputStream(text))
    grammar = parser.ModelicaParser(antlr4.CommonTokenStream(lexer))
    errors = parser.ModelicaParserErrorListener()
    for recognizer in (lexer, grammar):
        recognizer.removeErrorListeners()
        recognizer.addErrorListener(errors)
    tree = grammar.stored_definition()
    listener = Listener()
    antlr4.ParseTreeWalker().walk(listener, tree)
    return listener.file_node


# --------------------------------------------------------------------------------------
# Traversals
# --------------------------------------------------------------------------------------


def walk_expr(node) -> Iterator:
    """Yield every expression node below ``node`` (an AST expression or equation), parents first.

    An explicit stack, not recursive generators: a sum of ``n`` terms is an expression ``n`` deep,
    and each item of a recursive generator passes through every level above it (``O(n^2)``).
    """
    from pymoca import ast

    stack = [node]
    while stack:
        node = stack.pop()
        if isinstance(node, (list, tuple)):
            stack.extend(reversed(node))
            continue
        if not isinstance(node, ast.Node):
            continue
        yield node
        children: list = []
        if isinstance(node, ast.Expression):
            if isinstance(node.operator, ast.ComponentRef):
                children.append(node.operator.indices)
            children.append(node.operands)
        elif isinstance(node, ast.IfExpression):
            children += [node.conditions, node.expressions]
        elif isinstance(node, ast.Array):
            children.append(node.values)
        elif isinstance(node, ast.ComponentRef):
            children += [node.indices, node.child]
        elif isinstance(node, ast.Equation):
            children += [node.left, node.right]
        elif isinstance(node, (ast.IfEquation, ast.WhenEquation)):
            children += [node.conditions, node.blocks]
        elif isinstance(node, ast.ForEquation):
            children.append(node.equations)
        stack.extend(reversed(children))


def _slots(node) -> Iterator[tuple[object, object]]:
    """(container, key) of every child of ``node`` that may be or hold a value reference."""
    from pymoca import ast

    def items(seq):
        return ((seq, i) for i in range(len(seq)))

    if isinstance(node, list):
        yield from items(node)
    elif isinstance(node, ast.Expression):
        yield from items(node.operands)
    elif isinstance(node, ast.IfExpression):
        yield from items(node.conditions)
        yield from items(node.expressions)
    elif isinstance(node, ast.Array):
        yield from items(node.values)
    elif isinstance(node, ast.Equation):
        yield node, "left"
        yield node, "right"
    elif isinstance(node, (ast.IfEquation, ast.WhenEquation)):
        yield from items(node.conditions)
        yield from items(node.blocks)
    elif isinstance(node, ast.ForEquation):
        yield from items(node.equations)
    elif isinstance(node, ast.ClassModification):
        yield from items(node.arguments)
    elif isinstance(node, ast.ClassModificationArgument):
        yield node, "value"
    elif isinstance(node, ast.ElementModification):
        yield from items(node.modifications)


def _get(container, key):
    return container[key] if isinstance(container, list) else getattr(container, key)


def _set(container, key, value) -> None:
    if isinstance(container, list):
        container[key] = value
    else:
        setattr(container, key, value)


def _map_refs(root, mapper: Callable) -> None:
    """Replace, below ``root``, every value reference ``r`` for which ``mapper(r, scope)`` is not None.

    ``scope`` is the class a modification argument is resolved in (its ``scope``), else None.
    Component references in operator position (function names) and subscripts are not visited.
    """
    from pymoca import ast

    stack = [(root, None)]
    while stack:
        node, scope = stack.pop()
        if isinstance(node, ast.ClassModificationArgument) and node.scope is not None:
            scope = node.scope
        for container, key in _slots(node):
            child = _get(container, key)
            if isinstance(child, ast.ComponentRef):
                new = mapper(child, scope)
                if new is not None:
                    _set(container, key, new)
            elif isinstance(child, (list, ast.Node)):
                stack.append((child, scope))


def _dotted(ref) -> str:
    parts = [ref.name]
    while ref.child:
        ref = ref.child[0]
        parts.append(ref.name)
    return ".".join(parts)


def _own_names(cls, find_name) -> set[str]:
    """The element names of ``cls`` and of the classes it extends (transitively)."""
    from pymoca import ast

    names, todo, seen = set(), [cls], set()
    while todo:
        c = todo.pop()
        if id(c) in seen:
            continue
        seen.add(id(c))
        names |= set(c.symbols)
        for ext in c.extends:
            base = lookup(find_name, c, ext.component)
            if isinstance(base, ast.Class):
                todo.append(base)
    return names


def lookup(find_name: Callable, scope, ref):
    """``find_name(scope, ref)`` (pymoca's name lookup), or None for a name it cannot resolve.

    Parameters
    ----------
    find_name : callable
        ``pymoca.tree.find_name``.
    scope : pymoca Class
        Where the lookup starts.
    ref : pymoca ComponentRef
        The name to look up.

    Returns
    -------
    object or None
        What the name denotes, None if pymoca raised (unresolved names are reported by flattening).
    """
    try:
        return find_name(scope, ref)
    except Exception:  # pymoca raises its own errors for names it cannot resolve
        return None


def _binding(symbol):
    """The binding expression of a pre-flattening ``Symbol`` (``= e`` of its declaration), or None."""
    modification = getattr(symbol, "class_modification", None)
    for arg in getattr(modification, "arguments", []):
        em = arg.value
        if getattr(getattr(em, "component", None), "name", None) == "value" and em.modifications:
            return em.modifications[0], arg.scope
    return None, None


# --------------------------------------------------------------------------------------
# Package constants
# --------------------------------------------------------------------------------------


def inline_package_constants(classes: list, fail: Callable) -> list[str]:
    """Replace the references to package constants in the equations of ``classes`` by their values.

    Parameters
    ----------
    classes : list of pymoca Class
        The classes a model uses (its own, its components', its bases), changed in place.
    fail : callable
        ``fail(message)`` raises; called for a constant without a value, or defined in terms of
        itself.

    Returns
    -------
    list of str
        The full names of the classes declaring the constants inlined (dependencies of the model).
    """
    from pymoca import ast
    from pymoca.tree import find_name

    def value_of(symbol, chain: tuple):
        if any(s is symbol for s in chain):
            fail(f"package constant '{symbol.name}' is defined in terms of itself")
        expression, scope = _binding(symbol)
        if expression is None:
            fail(f"package constant '{symbol.name}' has no value")
        holder = [copy.deepcopy(expression)]
        scope = scope or getattr(symbol, "parent", None)
        if scope is not None:
            _map_refs(holder, lambda ref, _s: resolve(ref, scope, set(), (*chain, symbol)))
        return holder[0]

    packages: dict[str, object] = {}

    def resolve(ref, scope, own: set[str], chain: tuple = ()):
        if ref.name in own or ref.name == "time":
            return None
        found = lookup(find_name, scope, ref)
        if isinstance(found, ast.EnumerationLiteral):
            return None       # enumerations_as_integers takes them
        if isinstance(found, ast.Symbol) and "constant" in found.prefixes:
            parent = getattr(found, "parent", None)
            if parent is not None:
                packages[parent.full_name] = parent
            return value_of(found, chain)
        return None

    for cls in classes:
        sections = [*cls.equations, *cls.initial_equations]
        if not sections:
            continue
        own = _own_names(cls, find_name)
        _map_refs(sections, lambda ref, _s, cls=cls, own=own: resolve(ref, cls, own))
    return sorted(packages)


# --------------------------------------------------------------------------------------
# Enumerations
# --------------------------------------------------------------------------------------


def _enumeration(cls, find_name):
    """The enumeration class ``cls`` is (or is a short alias of), else None."""
    from pymoca import ast

    seen = set()
    while isinstance(cls, ast.Class) and id(cls) not in seen:
        seen.add(id(cls))
        if ast.is_enumeration(cls) or (cls.symbols and all(isinstance(s, ast.EnumerationLiteral)
                                                            for s in cls.symbols.values())):
            return cls
        if cls.type != "type" or len(cls.extends) != 1:
            return None
        cls = lookup(find_name, cls, cls.extends[0].component)
    return None


def enumerations_as_integers(classes: list, fail: Callable) -> list[str]:
    """Make every enumeration-typed element of ``classes`` an ``Integer``, every literal its ordinal.

    Parameters
    ----------
    classes : list of pymoca Class
        The classes a model uses, changed in place (their symbols' types, modifications and
        equations).
    fail : callable
        ``fail(message)`` raises (a literal without an ordinal).

    Returns
    -------
    list of str
        The full names of the enumeration types met.
    """
    from pymoca import ast
    from pymoca.tree import find_name

    met: dict[str, object] = {}

    def literal(ref, scope):
        if scope is None:
            return None
        found = lookup(find_name, scope, ref)
        if not isinstance(found, ast.EnumerationLiteral):
            return None
        if found.ordinal is None:
            fail(f"enumeration literal '{_dotted(ref)}' has no ordinal")
        return ast.Primary(value=int(found.ordinal))

    for cls in classes:
        if _enumeration(cls, find_name) is not None:
            continue
        for sym in cls.symbols.values():
            if sym.type.name in ast.Class.BUILTIN:
                continue
            enum = _enumeration(lookup(find_name, cls, sym.type), find_name)
            if enum is not None:
                met[enum.full_name] = enum
                sym.type = ast.ComponentRef(name="Integer")
        roots = [s.class_modification for s in cls.symbols.values() if getattr(s, "class_modification", None)]
        roots += [e.class_modification for e in cls.extends if getattr(e, "class_modification", None)]
        _map_refs(roots, literal)
        _map_refs([*cls.equations, *cls.initial_equations], lambda ref, _s, cls=cls: literal(ref, cls))
    return sorted(met)


# --------------------------------------------------------------------------------------
# Conditional components
# --------------------------------------------------------------------------------------

_BINARY = {"+": operator.add, "-": operator.sub, "*": operator.mul, "/": operator.truediv,
           "==": operator.eq, "<>": operator.ne, "!=": operator.ne, "<": operator.lt,
           "<=": operator.le, ">": operator.gt, ">=": operator.ge,
           "and": lambda a, b: bool(a) and bool(b), "or": lambda a, b: bool(a) or bool(b)}


class _NotConstant(WmrCosimError, ValueError):
    """The condition is not a parameter expression the front end can evaluate (caught here)."""


def _evaluate(node, lookup: Callable, depth: int = 0):
    """The value of a parameter expression; names through ``lookup(name) -> (node, lookup)``."""
    from pymoca import ast

    if depth > 200:
        raise _NotConstant("parameters bound to each other more than 200 levels deep")
    if isinstance(node, ast.Primary):
        if node.value is None or isinstance(node.value, str):
            raise _NotConstant(f"the value {node.value!r}")
        return node.value
    if isinstance(node, ast.ComponentRef):
        value, inner = lookup(_dotted(node))
        return _evaluate(value, inner, depth + 1)
    if isinstance(node, ast.Expression):
        op = node.operator.name if isinstance(node.operator, ast.ComponentRef) else node.operator
        args = [_evaluate(a, lookup, depth + 1) for a in node.operands]
        if op == "not" and len(args) == 1:
            return not args[0]
        if op == "-" and len(args) == 1:
            return -args[0]
        if op in _BINARY and len(args) == 2:
            try:
                return _BINARY[op](*args)
            except ZeroDivisionError:
                raise _NotConstant("a division by zero") from None
        raise _NotConstant(f"the operator {op}")
    if isinstance(node, ast.IfExpression):
        for c, e in zip(node.conditions, node.expressions):
            if _evaluate(c, lookup, depth + 1):
                return _evaluate(e, lookup, depth + 1)
        return _evaluate(node.expressions[-1], lookup, depth + 1)
    raise _NotConstant(f"a {type(node).__name__}")


def constant_value(node, flat_class) -> float | None:
    """The number a flat attribute expression (``min``, ``max``) stands for, or None.

    Parameters
    ----------
    node : pymoca expression or None
        A literal, or an expression of parameters and constants of ``flat_class``.
    flat_class : pymoca Class
        The flattened model (names as in its ``symbols``).

    Returns
    -------
    float or None
        None for an absent attribute or one that is not a parameter expression.
    """
    from pymoca import ast

    if node is None or (isinstance(node, ast.Primary) and node.value is None):
        return None

    def lookup(name: str):
        sym = flat_class.symbols.get(name)
        if sym is None or not {"parameter", "constant"} & set(sym.prefixes):
            raise _NotConstant(name)
        return sym.value, lookup

    try:
        value = _evaluate(node, lookup)
    except (_NotConstant, TypeError, ArithmeticError):
        return None
    return float(value) if is_number(value) else None


def remove_disabled_components(flat_class, conditionals: list[ConditionalComponent], prefix: str,
                               text: Callable, fail: Callable) -> list[str]:
    """Evaluate each component's condition in ``flat_class``; remove the disabled components.

    Parameters
    ----------
    flat_class : pymoca Class
        The flattened model, names prefixed ``prefix + "."``; changed in place.
    conditionals : list of ConditionalComponent
        The conditional components of the instance tree, outer ones first.
    prefix : str
        The flat prefix of the model's own names.
    text : callable
        ``text(node)`` renders an equation or expression as Modelica (for messages).
    fail : callable
        ``fail(message)`` raises: a condition that is not a parameter expression, or a disabled
        component that is connected or referenced outside itself.

    Returns
    -------
    list of str
        The names of the components removed.
    """
    symbols = flat_class.symbols

    def flat_lookup(name: str):
        sym = symbols.get(name)
        if sym is None or not {"parameter", "constant"} & set(sym.prefixes):
            raise _NotConstant(f"'{name.removeprefix(prefix + '.')}' is not a parameter")
        return sym.value, flat_lookup

    removed = []
    for comp in conditionals:
        head = f"{prefix}.{comp.name}"
        inside = {n for n in symbols if n == head or n.startswith(head + ".")}
        if not inside:
            continue    # inside a component removed before
        where = f"'{comp.name}' (line {comp.condition.line})"
        if _component_enabled(comp, where, lambda name: flat_lookup(f"{prefix}.{comp.scope}{name}"), text, fail):
            continue
        _remove_component(flat_class, comp, where, inside, prefix, text, fail)
        removed.append(comp.name)
    return removed


def _component_enabled(comp: ConditionalComponent, where: str, lookup: Callable, text: Callable,
                       fail: Callable) -> bool:
    """The value of ``comp``'s condition, evaluated with ``lookup``; ``fail`` when it is not a parameter
    expression or not a Boolean (``where`` names the component in the message)."""
    try:
        enabled = _evaluate(comp.condition.expression, lookup)
    except _NotConstant as exc:
        fail(f"unsupported construct: the condition '{text(comp.condition.expression)}' of the conditional "
             f"component {where} is not a parameter expression the front end can evaluate ({exc})")
    if not isinstance(enabled, bool):
        fail(f"the condition '{text(comp.condition.expression)}' of the conditional component {where} is not "
             f"a Boolean ({enabled!r})")
    return enabled


def _remove_component(flat_class, comp: ConditionalComponent, where: str, inside: set[str], prefix: str,
                      text: Callable, fail: Callable) -> None:
    """Remove the disabled ``comp`` (its flat names ``inside``) from ``flat_class``: its own equations
    dropped, its symbols deleted; ``fail`` when an equation or another symbol's attribute refers to it."""
    from pymoca import ast

    symbols = flat_class.symbols
    known = set(symbols)

    def refs(node) -> set[str]:
        return {n.name for n in walk_expr(node) if isinstance(n, ast.ComponentRef)} & known

    for section in ("equations", "initial_equations"):
        keep = []
        for eq in getattr(flat_class, section):
            names = refs(eq)
            if names and names <= inside:
                continue      # the component's own equation
            if names & inside:
                fail(f"unsupported construct: the conditional component {where} is disabled "
                     f"('{text(comp.condition.expression)}' is false) but connected or referenced in "
                     f"'{text(eq)}' (the front end cannot remove its connections)")
            keep.append(eq)
        setattr(flat_class, section, keep)
    for name, sym in symbols.items():
        if name in inside:
            continue
        for attr in ("value", "start", "min", "max", "nominal"):
            if refs(getattr(sym, attr, None)) & inside:
                fail(f"unsupported construct: the conditional component {where} is disabled "
                     f"('{text(comp.condition.expression)}' is false) but the {attr} of "
                     f"'{name.removeprefix(prefix + '.')}' refers to it")
    for name in inside:
        del symbols[name]
