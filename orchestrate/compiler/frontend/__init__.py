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
  ``reinit``/``initial``/``terminal`` (no jumps of the continuous states; ``sample`` is taken
  inside ``when``, lowered as a time event by :mod:`~orchestrate.compiler.time_events`), ``delay``, algorithm sections, Modelica functions, arrays and array literals, a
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
the inputs; :func:`.events.build_events` builds the :class:`~orchestrate.compiler.ode.Events` (indicators with a
hysteresis of ``HYSTERESIS * (1 + |lhs| + |rhs|)``, see :mod:`.events`; the update of ``d``;
start values by the event iteration at the defaults). A model without any of these constructs has
``events = None`` and the same ``rhs(t, x, u, p)`` as before.

Initial equations (:class:`.initial.InitialSystem`): the states an ``initial equation`` mentions (as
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
  switched to ``__truediv__`` only while a model is translated (:mod:`.translate`).
* modifiers on a top-level model's components are mis-scoped by pymoca
  (``motR(R=R)`` becomes ``motR.R = motR.R``): the model is flattened as the component
  ``_top`` of a generated wrapper model and the prefix is stripped from the names.
* pymoca drops the description of variables declared with a derived type
  (``Units.Voltage v "..."``) and the causality of top-level inputs and outputs of derived
  types: both are read from the declarations instead (:func:`.parse.declarations`).
* ``Model.simplify()`` is never called (its variable elimination corrupts models).

The package, one module per stage (each imports only the ones before it):

* :mod:`.text` -- the wrapper's names, equations as text for the error messages, XML-safe text;
* :mod:`.experiment` -- the ``experiment`` annotation and the ``nominal`` attributes, checked;
* :mod:`.parse` -- loading and parsing the library, the declarations;
* :mod:`.connectors` -- components of prefixed short classes (``RealInput u``) as ``input Real u``;
* :mod:`.checks` -- the unsupported constructs;
* :mod:`.dae` and :mod:`.translate` -- flattening and translation with pymoca, the flat DAE in SX;
* :mod:`.parameters` -- settable and substituted parameters, their checks;
* :mod:`.blt` -- matching, BLT blocks and the solve;
* :mod:`.initial` -- initial equations;
* :mod:`.events` -- the :class:`~orchestrate.compiler.ode.Events` of a lowered model;
* :mod:`.load` -- :func:`load_explicit_ode`, the pipeline.
"""

from __future__ import annotations

from ..modelica_source import ModelicaBuildError
from .events import HYSTERESIS
from .load import load_explicit_ode
from .parse import ParseCache, model_source_files

__all__ = ["HYSTERESIS", "ModelicaBuildError", "ParseCache", "load_explicit_ode", "model_source_files"]
