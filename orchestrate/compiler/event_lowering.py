"""Events in the Modelica front end: the flat pymoca AST rewritten so every event is explicit.

:func:`lower_events` rewrites the equations of a flattened model (pymoca 0.12 AST, before the
CasADi translation) by the Modelica 3.5 semantics of events (sections 3.7, 8.3.5, 8.5, 8.6):

* every relation ``a > b``, ``a >= b``, ``a < b``, ``a <= b`` outside ``noEvent(...)`` becomes a
  *mode*: a hidden Real ``__wmr_m<k>`` (0 or 1) held constant between events, and algebraics
  ``__wmr_z<k> = a - b`` (its event indicator) and ``__wmr_s<k> = abs(a) + abs(b)`` (its scale);
  at an event the mode is re-evaluated from ``z``;
* ``sign(e)`` becomes ``if e > 0 then 1 elseif e < 0 then -1 else 0``, ``min(a, b)``
  ``if a < b then a else b`` and ``max(a, b)`` ``if a > b then a else b``: events at their
  discontinuity or kink. ``abs(e)`` does not trigger events (section 3.7.1 expands it into
  ``noEvent(if e >= 0 then e else -e)``: it is continuous);
* ``noEvent(e)`` and ``smooth(n, e)`` become ``e`` with its relations evaluated directly
  (no mode, no indicator); ``smooth`` is treated as ``noEvent``;
* discrete variables (``Boolean``, ``Integer``, ``discrete Real`` and every variable assigned in a
  ``when``) get a hidden Real ``__wmr_q<j>``, the value at the last event: ``pre(v)`` is that
  symbol, ``edge(b)`` is ``b and not pre(b)``, ``change(v)`` is ``v <> pre(v)``;
* ``sample(start, interval)`` (a time event, :mod:`.time_events`) becomes
  ``m``, the mode of ``pre(__wmr_on) and time >= __wmr_t<j> - __wmr_e<j>`` without an event
  indicator (:attr:`Lowered.time_modes`: held between events, re-evaluated exactly at each event),
  ``__wmr_t<j> = start + pre(__wmr_k<j>) interval`` the next instant and the slack
  ``__wmr_e<j> = TIME_EVENT_TOLERANCE (|__wmr_t<j>| + interval)``,
  the next instant and ``__wmr_k<j>`` (discrete, start 0) the instants passed,
  ``__wmr_k<j> = if <the condition> then pre(__wmr_k<j>) + 1 else pre(__wmr_k<j>)``; ``__wmr_on``
  (discrete, start 0, ``__wmr_on = pre(__wmr_on)``) is set to 1 by the FMU after the initialization,
  so no sample fires while the start values are found (Modelica 3.5, 3.7.5 and 8.6: a sample at
  ``start`` = the start time fires at the first event iteration after the initialization);
* ``when c1 then v = e1; elsewhen c2 then v = e2; end when;`` becomes
  ``v = if edge(c1) then e1 elseif edge(c2) then e2 else pre(v)``, each condition ``c`` a
  hidden discrete Boolean ``__wmr_c<i> = c`` (so ``edge`` of an expression is defined).

The modes and the ``__wmr_q`` symbols are then inputs of the solved equations, like the model's
inputs: the front end solves the rest (:mod:`.frontend`) and builds
:class:`~orchestrate.compiler.ode.Events`. Refused (one line, through ``fail``): ``reinit``, a
``when`` whose body is not ``v = e`` equations, ``pre``/``edge``/``change`` of a continuous
variable, ``when`` inside an ``if``, ``min``/``max`` of one (array) argument.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import Callable

__all__ = ["Lowered", "Sample", "lower_events", "MODE", "INDICATOR", "SCALE", "PRE", "CONDITION", "SAMPLE_COUNT",
           "SAMPLE_TIME", "SAMPLE_SLACK", "ENABLE", "TIME_EVENT_TOLERANCE"]

#: Name stems of the hidden symbols (after the flat prefix), numbered from 0.
MODE, INDICATOR, SCALE, PRE, CONDITION = "__wmr_m", "__wmr_z", "__wmr_s", "__wmr_q", "__wmr_c"
#: Name stems of the hidden symbols of the time events ``sample(start, interval)``.
SAMPLE_COUNT, SAMPLE_TIME, SAMPLE_SLACK, ENABLE = "__wmr_k", "__wmr_t", "__wmr_e", "__wmr_on"
#: A sample instant ``T`` is due from ``T - TIME_EVENT_TOLERANCE (|T| + interval)``: importers compare
#: times to about 1e-9 relative (fmpy's ``math.isclose``) and may stop that close before ``T``. The
#: Co-Simulation layer (``c/wmr_dopri5_events.h``) takes ``T`` at a ``doStep``'s start when it is due there
#: (by this slack, or by its own snap onto the communication point) and never as a state event.
TIME_EVENT_TOLERANCE = 1e-9
_RELATIONS = {">", ">=", "<", "<="}


@dataclass
class Mode:
    """A relation turned into a held mode: ``op`` of ``z = lhs - rhs`` against 0."""

    name: str        # flat symbol of the mode
    indicator: str   # flat symbol of z
    scale: str       # flat symbol of |lhs| + |rhs| (the size of the hysteresis)
    op: str
    text: str        # the relation as written


@dataclass
class Sample:
    """A time event ``sample(start, interval)``: its next instant ``start + pre(count) interval``."""

    count: str       # flat symbol of the number of instants passed (a hidden discrete Real, start 0)
    time: str        # flat symbol of the next instant (an algebraic of the parameters and pre(count))
    text: str        # the call as written


@dataclass
class Lowered:
    """What :func:`lower_events` added to the flat class (flat names, with the prefix)."""

    modes: list[Mode] = field(default_factory=list)
    discrete: list[str] = field(default_factory=list)        # discrete variables, declaration order
    pre: dict[str, str] = field(default_factory=dict)         # discrete variable -> its __wmr_q symbol
    hidden_conditions: set[str] = field(default_factory=set)  # the __wmr_c<i> (and __wmr_k<j>, __wmr_on) variables
    samples: list[Sample] = field(default_factory=list)      # the time events, in order of appearance
    enable: str | None = None                                # __wmr_on, the time events' switch (with samples)
    time_modes: set[str] = field(default_factory=set)        # modes of time >= instant: exact, no indicator

    @property
    def any(self) -> bool:
        return bool(self.modes or self.discrete or self.samples)


def _walk(node):
    """Every expression node of an expression tree (operands, if-branches)."""
    from pymoca import ast

    yield node
    if isinstance(node, ast.Expression):
        for a in node.operands:
            yield from _walk(a)
    elif isinstance(node, ast.IfExpression):
        for a in [*node.conditions, *node.expressions]:
            yield from _walk(a)


def _op(node) -> str | None:
    from pymoca import ast

    if not isinstance(node, ast.Expression):
        return None
    op = node.operator.name if isinstance(node.operator, ast.ComponentRef) else node.operator
    return op[1:] if isinstance(op, str) and op.startswith(".") else op


class _Lowering:
    def __init__(self, flat_class, prefix: str, text: Callable, fail: Callable):
        self.cls, self.prefix, self.text, self.fail = flat_class, prefix, text, fail
        self.out = Lowered()
        self.order = max((s.order for s in flat_class.symbols.values()), default=0) + 1
        self.equations: list = []

    # -- symbols ---------------------------------------------------------------------------

    def _symbol(self, stem: str, type_name: str = "Real", start=0.0, comment: str = "") -> str:
        from pymoca import ast

        name = f"{self.prefix}.{stem}" if self.prefix else stem
        self.cls.symbols[name] = ast.Symbol(name=name, type=ast.ComponentRef(name=type_name), prefixes=[],
                                            start=ast.Primary(value=start), comment=comment, order=self.order)
        self.order += 1
        return name

    @staticmethod
    def _ref(name: str):
        from pymoca import ast

        return ast.ComponentRef(name=name)

    def _discrete_name(self, node, what: str) -> str:
        from pymoca import ast

        if not isinstance(node, ast.ComponentRef) or node.child or any(i is not None and getattr(i, "value", i)
                                                                       is not None for l in node.indices for i in l):
            self.fail(f"unsupported construct: {what}() of an expression '{self.text(node)}' (only of a "
                      f"scalar discrete variable)")
        if node.name not in self.out.pre:
            self.fail(f"unsupported construct: {what}({self.text(node)}) of a continuous variable (declare it "
                      f"Boolean, Integer or discrete Real, or assign it in a when-equation)")
        return node.name

    def pre_ref(self, name: str):
        return self._ref(self.out.pre[name])

    # -- expressions -----------------------------------------------------------------------

    def rewrite(self, node, events: bool = True):
        from pymoca import ast

        if isinstance(node, list):
            return [self.rewrite(n, events) for n in node]
        if isinstance(node, ast.IfExpression):
            node.conditions = [self.rewrite(c, events) for c in node.conditions]
            node.expressions = [self.rewrite(e, events) for e in node.expressions]
            return node
        if not isinstance(node, ast.Expression):
            return node
        op, args = _op(node), node.operands
        if op == "noEvent" and len(args) == 1:
            return self.rewrite(args[0], False)
        if op == "smooth" and len(args) == 2:
            return self.rewrite(args[1], False)
        if op == "pre" and len(args) == 1:
            return self.pre_ref(self._discrete_name(args[0], "pre"))
        if op == "edge" and len(args) == 1:
            name = self._discrete_name(args[0], "edge")
            return ast.Expression(operator="and", operands=[
                self._ref(name), ast.Expression(operator="not", operands=[self.pre_ref(name)])])
        if op == "sample":
            return self.sample(args, node)
        if op == "change" and len(args) == 1:
            name = self._discrete_name(args[0], "change")
            return ast.Expression(operator="!=", operands=[self._ref(name), self.pre_ref(name)])
        node.operands = [self.rewrite(a, events) for a in args]
        args = node.operands
        if not events:
            return node
        if op in _RELATIONS and len(args) == 2:
            return self.mode(op, args[0], args[1], node)
        if op == "sign" and len(args) == 1:
            zero = ast.Primary(value=0)
            return ast.IfExpression(
                conditions=[self.mode(">", args[0], zero, node, f"sign({self.text(args[0])})"),
                            self.mode("<", args[0], zero, node, f"sign({self.text(args[0])})")],
                expressions=[ast.Primary(value=1), ast.Primary(value=-1), ast.Primary(value=0)])
        if op in ("min", "max"):
            if len(args) != 2:
                self.fail(f"unsupported construct: {op}() of {len(args)} argument(s) '{self.text(node)}' "
                          f"(only of two scalars)")
            relation = "<" if op == "min" else ">"
            return ast.IfExpression(conditions=[self.mode(relation, args[0], args[1], node, self.text(node))],
                                    expressions=[args[0], args[1]])
        return node

    def mode(self, op: str, lhs, rhs, node, text: str | None = None):
        from pymoca import ast

        k = len(self.out.modes)
        text = text or self.text(node)
        name = self._symbol(f"{MODE}{k}", comment=f"mode of '{text}'")
        z = self._symbol(f"{INDICATOR}{k}", comment=f"event indicator of '{text}'")
        s = self._symbol(f"{SCALE}{k}", comment=f"scale of '{text}'")
        self.equations.append(ast.Equation(left=self._ref(z),
                                           right=ast.Expression(operator="-", operands=[lhs, rhs])))
        self.equations.append(ast.Equation(left=self._ref(s), right=ast.Expression(operator="+", operands=[
            ast.Expression(operator="abs", operands=[lhs]), ast.Expression(operator="abs", operands=[rhs])])))
        self.out.modes.append(Mode(name, z, s, op, text))
        return self._ref(name)

    def sample(self, args, node):
        """``sample(start, interval)`` -> ``noEvent(time >= __wmr_t<j>) and pre(__wmr_on)`` (module docstring)."""
        from pymoca import ast

        text = self.text(node)
        if len(args) != 2:
            self.fail(f"unsupported construct: '{text}' (sample takes a start time and an interval)")
        start, interval = (self.rewrite(a, False) for a in args)
        if self.out.enable is None:
            self.out.enable = self._symbol(ENABLE, comment="time events on (set to 1 after the initialization)")
            self._declare_discrete(self.out.enable)
            self.out.hidden_conditions.add(self.out.enable)
            self.equations.append(ast.Equation(left=self._ref(self.out.enable), right=self.pre_ref(self.out.enable)))
        j = len(self.out.samples)
        count = self._symbol(f"{SAMPLE_COUNT}{j}", comment=f"instants of '{text}' passed")
        self._declare_discrete(count)
        self.out.hidden_conditions.add(count)
        instant = self._symbol(f"{SAMPLE_TIME}{j}", comment=f"next instant of '{text}'")
        self.equations.append(ast.Equation(left=self._ref(instant), right=ast.Expression(operator="+", operands=[
            start, ast.Expression(operator="*", operands=[self.pre_ref(count), interval])])))
        self.out.samples.append(Sample(count, instant, text))

        slack = self._symbol(f"{SAMPLE_SLACK}{j}", comment=f"tolerance on the instants of '{text}'")
        self.equations.append(ast.Equation(left=self._ref(slack), right=ast.Expression(operator="*", operands=[
            ast.Primary(value=TIME_EVENT_TOLERANCE), ast.Expression(operator="+", operands=[
                ast.Expression(operator="abs", operands=[self._ref(instant)]), copy.deepcopy(interval)])])))

        # a mode without an event indicator (frontend: Lowered.time_modes): held between events, so
        # nothing changes before the event iteration at the instant; re-evaluated exactly there
        # (switched off, its relation is false: -1 >= 0)
        mode = self.mode(">=", ast.IfExpression(conditions=[self.pre_ref(self.out.enable)], expressions=[
            ast.Expression(operator="-", operands=[self._ref("time"), ast.Expression(operator="-", operands=[
                self._ref(instant), self._ref(slack)])]), ast.Primary(value=-1)]), ast.Primary(value=0), node,
            text).name
        self.out.time_modes.add(mode)

        def due():
            return self._ref(mode)

        self.equations.append(ast.Equation(left=self._ref(count), right=ast.IfExpression(
            conditions=[due()],
            expressions=[ast.Expression(operator="+", operands=[self.pre_ref(count), ast.Primary(value=1)]),
                         self.pre_ref(count)])))
        return self.rewrite(due(), False)

    # -- equations -------------------------------------------------------------------------

    def when_equations(self, eq) -> list:
        """``when c1 then v = e1; elsewhen c2 then ...`` -> ``v = if edge(c1) then e1 ... else pre(v)``."""
        from pymoca import ast

        assigned: dict[str, list] = {}
        conditions = []
        for i, (cond, block) in enumerate(zip(eq.conditions, eq.blocks)):
            if isinstance(cond, ast.Array):
                self.fail(f"unsupported construct: when-equation with a vector of conditions "
                          f"'{self.text(cond)}'")
            for node in _walk(cond):
                if _op(node) in ("initial", "terminal"):
                    self.fail(f"unsupported construct: {_op(node)}() in 'when {self.text(cond)}' (initial() and "
                              f"terminal() are not supported)")
            c = self._symbol(f"{CONDITION}{len(self.out.hidden_conditions)}", "Boolean", False,
                             f"condition of 'when {self.text(cond)}'")
            self.out.hidden_conditions.add(c)
            self.equations.append(ast.Equation(left=self._ref(c), right=cond))
            conditions.append(c)
            for body in block:
                if isinstance(body, ast.Equation) and _op(body.left) is None and isinstance(
                        body.left, ast.ComponentRef) and not body.left.child:
                    assigned.setdefault(body.left.name, [None] * len(eq.conditions))[i] = body.right
                    continue
                what = self.text(body.left) if isinstance(body, ast.Equation) else self.text(body)
                if getattr(body, "name", None) == "reinit":
                    self.fail(f"unsupported construct: reinit() in 'when {self.text(cond)}' (the FMUs do not "
                              f"change continuous states at events)")
                self.fail(f"unsupported construct: '{what}' in 'when {self.text(cond)}' (only 'v = expression' "
                          f"equations of scalar variables)")
        for c in conditions:
            self._declare_discrete(c)
        out = []
        for v, values in assigned.items():
            sym = self.cls.symbols.get(v)
            if sym is None or "state" in sym.prefixes or {"parameter", "constant", "input"} & set(sym.prefixes):
                self.fail(f"unsupported construct: '{v}' assigned in a when-equation is not a discrete variable")
            self._declare_discrete(v)
            conds, exprs = [], []
            for c, value in zip(conditions, values):
                if value is not None:
                    conds.append(ast.Expression(operator="and", operands=[
                        self._ref(c), ast.Expression(operator="not", operands=[self.pre_ref(c)])]))
                    exprs.append(value)
            out.append(ast.Equation(left=self._ref(v),
                                    right=ast.IfExpression(conditions=conds, expressions=[*exprs, self.pre_ref(v)])))
        return out

    def _declare_discrete(self, name: str) -> None:
        if name in self.out.pre:
            return
        self.out.discrete.append(name)
        stem = f"{PRE}{len(self.out.pre)}"
        self.out.pre[name] = self._symbol(stem, comment=f"pre({name})")

    def run(self) -> Lowered:
        from pymoca import ast

        for name, sym in list(self.cls.symbols.items()):
            if {"parameter", "constant", "input"} & set(sym.prefixes):
                continue
            if sym.type.name in ("Boolean", "Integer") or "discrete" in sym.prefixes:
                self._declare_discrete(name)
        expanded = []
        for eq in self.cls.equations:
            expanded.extend(self.when_equations(eq) if isinstance(eq, ast.WhenEquation) else [eq])
        for eq in expanded:
            self._rewrite_equation(eq)
        # the equations added on the way (indicators, when-conditions) are rewritten too: a
        # when-condition's relations are modes; an indicator's own relations were rewritten before
        pending, done = self.equations, []
        while pending:
            self.equations = []
            for eq in pending:
                if isinstance(eq.left, ast.ComponentRef) and eq.left.name in self.out.hidden_conditions:
                    self._rewrite_equation(eq)
                done.append(eq)
            pending = self.equations
        self.cls.equations = expanded + done
        return self.out

    def _rewrite_equation(self, eq) -> None:
        from pymoca import ast

        if isinstance(eq, ast.Equation):
            eq.left, eq.right = self.rewrite(eq.left), self.rewrite(eq.right)
        elif isinstance(eq, ast.IfEquation):
            eq.conditions = [self.rewrite(c) for c in eq.conditions]
            for block in eq.blocks:
                for sub in block:
                    if isinstance(sub, ast.WhenEquation):
                        self.fail("unsupported construct: when-equation inside an if-equation")
                    self._rewrite_equation(sub)
        elif isinstance(eq, ast.ForEquation):
            for sub in eq.equations:
                self._rewrite_equation(sub)


def lower_events(flat_class, prefix: str, text: Callable, fail: Callable) -> Lowered:
    """Rewrite ``flat_class`` in place (see the module docstring); return what was added.

    ``prefix`` is the flat name prefix of the model's variables (the front end's wrapper
    component), ``text(node)`` renders an AST node as Modelica, ``fail(message)`` raises.
    A model without relations, discrete variables or event operators is left unchanged.
    """
    return _Lowering(flat_class, prefix, text, fail).run()
