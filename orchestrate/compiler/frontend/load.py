"""The pipeline: :func:`load_explicit_ode` runs parse, declarations, translation, parameters, the BLT
solve, initial equations and events, and assembles the :class:`~orchestrate.compiler.ode.ExplicitODE`."""

from __future__ import annotations

import dataclasses
import sys
import threading
from pathlib import Path
from typing import Callable

import casadi as ca

from ..modelica_ast import WHERE, ConditionalComponent, enumerations_as_integers, inline_package_constants
from ..modelica_source import ModelicaBuildError, longest_statement, unescape_string
from ..ode import ExplicitODE, Variable
from .blt import solve_blt
from .connectors import apply_base_prefixes
from .dae import Dae, column
from .events import build_events, take_held
from .experiment import model_experiment
from .initial import InitialSystem
from .parameters import ParameterSubstitution, check_parameters
from .parse import ParseCache, declarations, dependency_files, find_class, model_source_files, parse_library, raise_at
from .text import TOP, one_line, strip_top, xml_text
from .translate import to_sx, translate


def load_explicit_ode(modelica_dir: Path, model_name: str, *,
                      progress: Callable[[str], None] | None = None,
                      cache: ParseCache | None = None) -> ExplicitODE:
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
    cache : ParseCache, optional
        The parsed files of a build that loads several models of one library (:class:`ParseCache`);
        by default every file is parsed.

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
        return _with_deep_stack(lambda: _load(model_name, files, progress or (lambda _s: None), cache))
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


def _load(model_name: str, files: list[Path], progress: Callable[[str], None],
          cache: ParseCache | None) -> ExplicitODE:
    """:func:`load_explicit_ode` in the calling thread: the stages in their order."""
    model = _Model(model_name, files, progress, cache)
    model.translate()
    model.solve()
    return model.assemble()


class _Model:
    """One model on its way through the stages; each stage reads what the ones before it left."""

    def __init__(self, model_name: str, files: list[Path], progress: Callable[[str], None],
                 cache: ParseCache | None = None) -> None:
        progress(f"parsing {len(files)} file{'s' if len(files) != 1 else ''}")
        self.name, self.files, self.progress = model_name, files, progress
        self.tree, self.class_files = parse_library(files, model_name, cache)
        self.model_file = self.class_files.get(model_name)
        self.cls = find_class(self.tree, model_name)
        if self.cls is None or self.model_file is None:
            raise ModelicaBuildError(f"{files[0]}: model {model_name} not found")
        if self.cls.type not in ("model", "block", "class"):
            raise ModelicaBuildError(f"{self.model_file}: {model_name} is a {self.cls.type}, not a model")
        self.decls: dict = {}
        apply_base_prefixes(self.tree, self.fail)

    def fail(self, msg: str):
        """Raise :class:`ModelicaBuildError` naming the model's file and the model."""
        raise ModelicaBuildError(f"{self.model_file}: model {self.name}: {one_line(msg)}")

    def fail_at(self, name: str, msg: str):
        """``fail(msg)`` naming the file and line where variable ``name`` (flat) is declared."""
        d = self.decls.get(name)
        raise_at(d.where if d is not None else None, self.name, msg, self.fail)

    def translate(self) -> None:
        """Declarations, package constants and enumerations, flattening and translation; the interface."""
        fail = self.fail
        self.used: dict[str, object] = {}
        conditionals: list[ConditionalComponent] = []
        self.decls = decls = declarations(self.cls, used=self.used, conditionals=conditionals)
        for name in inline_package_constants(list(self.used.values()), fail):
            self.used.setdefault(name, None)
        enumerations_as_integers(list(c for c in self.used.values() if c is not None), fail)
        self.flat_class, generator, self.lowered = translate(self.tree, self.name, fail, conditionals, self.progress)
        self.dae = to_sx(generator, self.flat_class, fail, self.lowered.pre, self.fail_at)
        self.top = sorted((n for n, d in decls.items() if d.top_level and f"{TOP}.{n}" in self.flat_class.symbols),
                          key=lambda n: decls[n].order)
        self.inputs = [n for n in self.top if "input" in decls[n].prefixes]
        for n in self.inputs:
            kind = self.flat_class.symbols[f"{TOP}.{n}"].type.name
            if kind != "Real":
                path, line = decls[n].where or (self.model_file, 1)
                raise ModelicaBuildError(f"{path}:{line}: model {self.name}: unsupported construct: input {kind} "
                                         f"'{n}' (the FMUs take Real inputs only; declare it 'input Real {n}' and "
                                         f"compare it with a threshold)")
        discrete = [strip_top(n) for n in self.lowered.discrete]
        self.outputs = [n for n in self.top if "output" in decls[n].prefixes and n not in discrete]

    def solve(self) -> None:
        """Inputs and held values out of the unknowns, the parameters, the BLT solve, the initial equations."""
        dae, fail = self.dae, self.fail
        self.input_syms = _take_inputs(dae, self.inputs, fail)
        self.held_syms = take_held(dae, self.lowered)
        if self.held_syms and dae.init_residuals:
            fail(f"unsupported construct: initial equations ('{dae.init_text[0]}' ...) in a model with events")
        self.settable = [n for n in self.top if n in dae.params and isinstance(dae.param_bindings[n], float)
                         and not dae.param_final[n]]
        raw_residuals = list(dae.residuals)
        self.params = ParameterSubstitution(dae, self.settable, fail)
        check_parameters(dae, self.params, self.flat_class, self.fail_at)
        dae.residuals = self.params.substitute(raw_residuals)
        self.progress(f"solving {len(dae.residuals)} equations (block-triangular)")
        self.solution = solve_blt(dae, self._known(), fail)
        if dae.init_residuals:
            init = InitialSystem(dae, self.solution, self.params, self.input_syms, self.inputs, fail)
            fixed = init.parameters_used(self.settable)
            if fixed:   # the initial state follows them: fix them (substituted), so none is a dead start value
                self.settable = [n for n in self.settable if n not in fixed]
                self.params = ParameterSubstitution(dae, self.settable, fail)
                dae.residuals = self.params.substitute(raw_residuals)
                self.solution = solve_blt(dae, self._known(), fail)
                init = InitialSystem(dae, self.solution, self.params, self.input_syms, self.inputs, fail)
            dae.starts.update(init.solve())

    def _known(self) -> list[ca.SX]:
        """The knowns of the BLT solve: time, states, inputs, settable parameters, held event values."""
        dae = self.dae
        return [dae.time, *dae.state_syms, *self.input_syms, *self.params.symbols, *self.held_syms]

    def var(self, name: str, flat: str, start=None) -> Variable:
        """The FMU variable ``name`` declared as ``flat``: its unit, description and start value."""
        d, dae = self.decls.get(flat), self.dae
        desc = d.comment if d is not None and d.comment else dae.comments.get(flat, "")
        desc = xml_text(desc, f"the description of '{name}'", lambda m: self.fail_at(flat, m))
        if start is None:
            start = dae.starts.get(flat, 0.0)
        return Variable(name=name, unit=dae.units.get(flat, ""), description=desc,
                        start=self.params.evaluate(start, f"the start value of '{flat}'"),
                        nominal=dae.nominals.get(flat))

    def _states(self) -> tuple[list[Variable], list[int], dict[str, ca.SX]]:
        """The states named and ordered (:func:`_name_and_order_states`), their order, the outputs' expressions."""
        dae = self.dae
        exprs = dict(zip(dae.states, dae.state_syms))     # outputs: states, inputs or solved algebraics
        exprs.update(zip(self.inputs, self.input_syms))
        exprs.update({n: self.solution[n] for n in dae.algebraics})
        for n in self.outputs:
            if n not in exprs:
                self.fail(f"output '{n}' is not a Real variable of the model")
        names, order = _name_and_order_states(dae, self.outputs, exprs, self.decls)
        states = []
        for i in order:
            own, name = dae.states[i], names[i]
            if name == own:
                states.append(self.var(name, own))
            else:  # an output alias: its declaration, the state's start unless it has its own
                v = self.var(name, name, dae.starts.get(name, dae.starts.get(own, 0.0)))
                v = v if v.description else self.var(name, own, v.start)
                own_nominal = self.dae.nominals.get(own)
                states.append(v if v.nominal is not None or own_nominal is None
                              else dataclasses.replace(v, nominal=own_nominal))
        return states, order, exprs

    def assemble(self) -> ExplicitODE:
        """The :class:`~orchestrate.compiler.ode.ExplicitODE`: ``rhs(t, x, u, p[, d])`` and the events."""
        dae, var = self.dae, self.var
        states, order, exprs = self._states()
        state_start = {v.name: v.start for v in states}
        x_vec = column([dae.state_syms[i] for i in order])
        u_vec, p_vec = column(self.input_syms), column(self.params.symbols)
        xdot_vec = column([self.solution[f"der({dae.states[i]})"] for i in order])
        y_vec = column([exprs[n] for n in self.outputs])
        args, arg_names = [dae.time, x_vec, u_vec, p_vec], ["t", "x", "u", "p"]
        events = None
        if self.held_syms:
            args, arg_names = [*args, column(self.held_syms)], [*arg_names, "d"]
            x0 = [state_start[v.name] for v in states]
            u0 = [var(n, n).start for n in self.inputs]
            events = build_events(dae, self.solution, self.lowered, self.flat_class, args,
                                  [x0, u0, self.params.defaults], var,
                                  set(self.top) & {n for n in self.top if "output" in self.decls[n].prefixes},
                                  self.fail)
        rhs = ca.Function("rhs", args, [xdot_vec, y_vec], arg_names, ["xdot", "y"])
        checked = ca.vertcat(xdot_vec, y_vec, *([events.indicators(*args)] if events else []))
        return ExplicitODE(
            name=self.name,
            description=xml_text(unescape_string(self.cls.comment or ""), "the model's description",
                                 lambda m: raise_at(getattr(self.cls, WHERE, None), self.name, m, self.fail)),
            states=states,
            inputs=[var(n, n) for n in self.inputs],
            outputs=[var(n, n, state_start.get(n)) for n in self.outputs],
            parameters=[var(n, n, dae.param_bindings[n]) for n in self.settable],
            rhs=rhs,
            time_dependent=bool(ca.depends_on(checked, dae.time)),
            source_files=[str(f) for f in dependency_files(self.used, self.class_files, self.files)],
            events=events,
            experiment=model_experiment(self.cls, self.fail),
        )


def _take_inputs(dae: Dae, inputs: list[str], fail) -> list[ca.SX]:
    """Remove the top-level inputs from the algebraic unknowns; return their symbols."""
    for n in inputs:
        if n not in dae.algebraics:
            fail(f"input '{n}' is differentiated or not a scalar Real variable")
    syms = [dae.alg_syms[dae.algebraics.index(n)] for n in inputs]
    keep = [i for i, n in enumerate(dae.algebraics) if n not in inputs]
    dae.algebraics = [dae.algebraics[i] for i in keep]
    dae.alg_syms = [dae.alg_syms[i] for i in keep]
    return syms


def _name_and_order_states(dae: Dae, outputs: list[str], exprs: dict[str, ca.SX],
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
