"""Flattening and translation with pymoca: the flat class, pymoca's CasADi model and its conversion
to the :class:`Dae` in SX symbols."""

from __future__ import annotations

import contextlib
import math
from typing import Callable

import casadi as ca

from ..event_lowering import Lowered, lower_events
from ..modelica_ast import ConditionalComponent, remove_disabled_components
from ..modelica_source import unescape_string
from .checks import check_supported, rename_builtins
from .dae import Dae
from .experiment import nominals
from .parse import find_class
from .text import TOP, WRAPPER, equation_text, expr_text, one_line, strip_top, xml_text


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


def translate(tree, model_name: str, fail, conditionals: list[ConditionalComponent],
               progress) -> tuple[object, object, Lowered]:
    """Flatten ``model_name`` inside the wrapper, remove its disabled conditional components
    (:func:`~.modelica_ast.remove_disabled_components`), make its events explicit
    (:func:`~.event_lowering.lower_events`); return (flat class, pymoca Generator, the events)."""
    from pymoca import ast, parser
    from pymoca.backends.casadi.generator import Generator, GeneratorWalker
    from pymoca.backends.casadi._options import _merge_default_options
    from pymoca.tree import flatten

    tree.extend(parser.file_to_tree(parser.parse_text(
        f"model {WRAPPER} {model_name} {TOP}; end {WRAPPER};", bypass_cache=True)))
    progress("flattening (pymoca)")
    try:
        flat_tree = flatten(tree, ast.ComponentRef.from_string(WRAPPER))
    except RecursionError:
        raise
    except Exception as exc:
        msl = _msl_reference(tree, model_name, str(exc))
        if msl:
            fail(f"unsupported construct: {msl} (the Modelica Standard Library is not available; "
                 f"declare the types and components in your own package)")
        fail(f"pymoca cannot flatten the model: {type(exc).__name__}: {one_line(exc)}")
    flat_class = flat_tree.classes[WRAPPER]
    if flat_class.statements or flat_class.initial_statements:
        fail("unsupported construct: algorithm section")
    remove_disabled_components(flat_class, conditionals, TOP, equation_text, fail)
    lowered = lower_events(flat_class, TOP, expr_text, fail)
    check_supported(flat_class, fail, lowered.pre)
    rename_builtins(flat_class)
    for name, cls in flat_tree.classes.items():
        if name != WRAPPER and getattr(cls, "type", "") == "function":
            fail(f"unsupported construct: Modelica function '{name}'")
    generator = Generator(flat_tree, WRAPPER, _merge_default_options(None))
    progress(f"translating {len(flat_class.equations)} equations to CasADi (pymoca)")
    try:
        with _pymoca_division():
            GeneratorWalker().walk(generator, flat_tree)
    except RecursionError:
        raise
    except Exception as exc:
        fail(f"pymoca's CasADi backend cannot translate the model: {type(exc).__name__}: "
             f"{one_line(exc)}")
    return flat_class, generator, lowered


def _msl_reference(tree, model_name: str, message: str) -> str | None:
    """``"import of Modelica.Units.SI"`` / ``"use of Modelica.Blocks.Sources.Sine"`` when a failed
    flattening comes from the Modelica Standard Library, else None."""
    import re

    cls = find_class(tree, model_name)
    chain = []
    parts = model_name.split(".")
    for k in range(1, len(parts) + 1):       # the model and the packages enclosing it
        c = find_class(tree, ".".join(parts[:k]))
        if c is not None:
            chain.append(c)
    for c in ([cls] if cls is not None else []) + chain:
        for name, target in getattr(c, "imports", {}).items():
            text = str(target).replace("'", "").replace("[", ".").replace("]", "")
            if text.split(".")[0] == "Modelica":
                return f"import of {text}"
    m = re.search(r"\bType (Modelica\.[\w.]+)", message)
    return f"use of {m.group(1)}" if m else None


def to_sx(generator, flat_class, fail, discrete: dict | None = None,
          fail_at: Callable[[str, str], None] | None = None) -> Dae:
    """Convert pymoca's MX model to SX symbols named without the wrapper prefix.

    Every MX expression (equations, initial equations, bindings, start values) is collected and
    converted with one expanded CasADi Function. ``fail_at(name, message)`` (default
    ``fail(message)``) refuses a unit or description of ``name``.
    """
    fail_at = fail_at or (lambda _name, msg: fail(msg))
    model = generator.model
    _check_variables(model, discrete, fail)
    mx_syms, sx_syms = [model.time], [ca.SX.sym("time")]

    def new(var) -> ca.SX:
        s = ca.SX.sym(strip_top(var.symbol.name()))
        mx_syms.append(var.symbol)
        sx_syms.append(s)
        return s

    states = [strip_top(v.symbol.name()) for v in model.states]
    state_syms = [new(v) for v in model.states]
    der_syms = [new(v) for v in model.der_states]
    algebraics = [strip_top(v.symbol.name()) for v in model.alg_states]
    alg_syms = [new(v) for v in model.alg_states]
    params = {strip_top(v.symbol.name()): new(v) for v in model.parameters}
    consts = {strip_top(v.symbol.name()): new(v) for v in model.constants}

    pending = _Pending()
    eq_rows = []
    for eq in flat_class.equations:
        mx = ca.MX(generator.src[eq])
        if not mx.is_empty():
            eq_rows.append((pending.later(ca.vec(mx)), equation_text(eq)))
    init_texts = [equation_text(eq) for eq in flat_class.initial_equations]
    init_rows = []
    for i, eq in enumerate(model.initial_equations):
        text = init_texts[i] if len(init_texts) == len(model.initial_equations) else "initial equation"
        init_rows.append((pending.later(ca.vec(ca.MX(eq))), text))
    binding_of = _bindings(model, flat_class, pending, fail)
    start_of = _starts(model, pending)
    pending.convert(mx_syms, sx_syms, fail)

    residuals, texts = pending.scalar_rows(eq_rows)
    bindings = {name: pending.value(entry) for name, entry in binding_of.items()}
    starts = {name: pending.value(entry) for name, entry in start_of.items()}
    # constants are parameters that are never settable
    params.update(consts)
    # final, constant and Integer/Boolean parameters are substituted, never settable
    discrete = {strip_top(v.symbol.name()) for v in model.parameters if v.python_type is not float}
    final = {name: bool(getattr(flat_class.symbols.get(f"{TOP}.{name}"), "final", False))
             or name in consts or name in discrete for name in params}
    units, comments = _units_and_comments(flat_class, fail_at)
    init_residuals, init_text = pending.scalar_rows(init_rows)
    fixed_states = {n for n in states
                    if getattr(getattr(flat_class.symbols.get(f"{TOP}.{n}"), "fixed", None), "value", None) is True}
    return Dae(states, state_syms, der_syms, algebraics, alg_syms, params, bindings, final,
               residuals, texts, sx_syms[0], starts, units, comments, init_residuals, init_text, fixed_states,
               nominals(flat_class, fail_at))


def _check_variables(model, discrete: dict | None, fail) -> None:
    """Refuse delayed inputs, array variables and discrete variables the event lowering did not take."""
    if model.inputs:
        fail("unsupported construct: delay() or delayed input " + str(model.inputs[0]))
    for v in [*model.states, *model.alg_states, *model.parameters]:
        if v.symbol.size1() * v.symbol.size2() != 1:
            fail(f"unsupported construct: array variable '{strip_top(v.symbol.name())}'")
        if v.python_type is not float and v not in model.parameters and v.symbol.name() not in (discrete or {}):
            fail(f"unsupported construct: discrete variable '{strip_top(v.symbol.name())}'")


class _Pending:
    """MX expressions collected for one conversion to SX; entries ``("mx", index)`` or ``("num", value)``."""

    def __init__(self) -> None:
        self.exprs: list[ca.MX] = []
        self.converted: list[ca.SX] = []

    def later(self, expr) -> int:
        """Queue ``expr``; its index in the converted list."""
        self.exprs.append(ca.MX(expr))
        return len(self.exprs) - 1

    def convert(self, mx_syms: list, sx_syms: list[ca.SX], fail) -> None:
        """Convert every queued expression with one expanded Function of ``mx_syms`` called on ``sx_syms``."""
        f = ca.Function("pymoca_model", mx_syms, self.exprs, {"allow_free": True})
        if f.has_free():
            fail("equations reference unknown symbols "
                 + ", ".join(str(s) for s in f.free_mx()))
        self.converted = f.expand().call(sx_syms) if self.exprs else []

    def value(self, entry):
        """A converted expression (``("mx", index)``) or a number (``("num", value)``)."""
        kind, val = entry
        return ca.SX(self.converted[val]) if kind == "mx" else val

    def scalar_rows(self, spec) -> tuple[list[ca.SX], list[str]]:
        """One residual (and its equation's text) per scalar row of each converted equation."""
        exprs, labels = [], []
        for index, text in spec:
            rows = self.converted[index]
            for k in range(rows.numel()):
                exprs.append(rows[k])
                labels.append(text)
        return exprs, labels


def _is_default(val) -> bool:
    """pymoca marks an absent start value by its type."""
    return type(val).__name__ == "_DefaultValue"


def _is_value(val) -> bool:
    return val is not None and not (isinstance(val, float) and math.isnan(val))


def _bindings(model, flat_class, pending: _Pending, fail) -> dict[str, tuple]:
    """``{parameter or constant: entry}``: its binding, else its start value; one without either is refused."""
    binding_of = {}
    for v in [*model.parameters, *model.constants]:
        name = strip_top(v.symbol.name())
        if isinstance(v.value, ca.MX):
            binding_of[name] = ("mx", pending.later(v.value))
        elif _is_value(v.value):
            binding_of[name] = ("num", float(v.value))
        elif isinstance(v.start, ca.MX):
            binding_of[name] = ("mx", pending.later(v.start))
        elif _is_value(v.start) and not _is_default(v.start):
            binding_of[name] = ("num", float(v.start))
        else:
            fixed = getattr(getattr(flat_class.symbols.get(f"{TOP}.{name}"), "fixed", None), "value", None)
            if fixed is False:
                fail(f"unsupported construct: parameter '{name}' with fixed=false (a parameter computed by the "
                     f"initial equations)")
            fail(f"parameter '{name}' has no value")
    return binding_of


def _starts(model, pending: _Pending) -> dict[str, tuple]:
    """``{state or algebraic: entry}`` of the start values given in the model."""
    start_of = {}
    for v in [*model.states, *model.alg_states]:
        if _is_default(v.start) or not (isinstance(v.start, ca.MX) or _is_value(v.start)):
            continue
        name = strip_top(v.symbol.name())
        start_of[name] = (("mx", pending.later(v.start)) if isinstance(v.start, ca.MX)
                          else ("num", float(v.start)))
    return start_of


def _units_and_comments(flat_class, fail_at: Callable[[str, str], None]) -> tuple[dict[str, str], dict[str, str]]:
    """``({name: unit}, {name: description})`` of every flat variable, refused where XML cannot carry them."""
    units, comments = {}, {}
    for name, sym in flat_class.symbols.items():
        unit = getattr(sym.unit, "value", None)
        units[strip_top(name)] = "" if unit in (None, "1") else xml_text(unescape_string(str(unit)),
                                                                         f"the unit of '{strip_top(name)}'",
                                                                         lambda m, n=name: fail_at(strip_top(n), m))
        comments[strip_top(name)] = xml_text(unescape_string(sym.comment or ""),
                                             f"the description of '{strip_top(name)}'",
                                             lambda m, n=name: fail_at(strip_top(n), m))
    return units, comments
