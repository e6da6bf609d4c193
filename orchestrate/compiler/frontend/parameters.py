"""Parameters: the settable ones as symbols, every other one substituted by its binding; the checks of
their values and bounds at the defaults."""

from __future__ import annotations

import math
from typing import Callable

import casadi as ca

from ..modelica_ast import constant_value
from .text import TOP, expr_text, strip_top
from .dae import Dae, column


class ParameterSubstitution:
    """Settable parameters as symbols; every other parameter substituted by its binding."""

    def __init__(self, dae: Dae, settable: list[str], fail):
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
        f = ca.Function("start", [column(self.symbols)], [e])
        return float(f(ca.DM(self.defaults) if self.defaults else ca.DM(0, 1)))


def check_parameters(dae: Dae, params: ParameterSubstitution, flat_class,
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
        f = ca.Function("parameter_values", [column(params.symbols)], [column([params.values[n] for n in names])])
        values = f(ca.DM(params.defaults) if params.defaults else ca.DM(0, 1)).full().ravel()
    else:
        values = []
    value_of = dict(zip(names, (float(v) for v in values)))
    settable = {s.name() for s in params.symbols}
    for name, v in value_of.items():
        if not math.isfinite(v):
            sym = flat_class.symbols.get(f"{TOP}.{name}")
            binding = expr_text(sym.value) if sym is not None and sym.value is not None else "its binding"
            fail_at(name, f"parameter '{name}' = {binding} is {v} at the default parameter values (not a finite number)")
    for flat, sym in flat_class.symbols.items():
        name = strip_top(flat)
        lo, hi = (constant_value(getattr(sym, a, None), flat_class) for a in ("min", "max"))
        if lo is not None and hi is not None and lo > hi:
            fail_at(name, f"'{name}' has min = {lo:g} > max = {hi:g} (contradictory bounds)")
        v = value_of.get(name) if name in settable else None
        if v is not None and ((lo is not None and v < lo) or (hi is not None and v > hi)):
            fail_at(name, f"parameter '{name}' = {v:g} is outside its bounds [{'-inf' if lo is None else f'{lo:g}'}, "
                 f"{'inf' if hi is None else f'{hi:g}'}]")


def _parameter_expressions(dae: Dae, settable: list[str], fail) -> dict[str, ca.SX]:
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
