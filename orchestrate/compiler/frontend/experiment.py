"""What a model says about how to simulate it: the ``experiment`` annotation and the ``nominal``
attributes of its variables, read as literal numbers and checked (:class:`~orchestrate.compiler.ode.Experiment`,
:func:`~orchestrate.compiler.ode.nominal_problem`)."""

from __future__ import annotations

from typing import Callable

from ...checks import is_number
from ..ode import Experiment, nominal_problem
from .text import strip_top

#: Modelica 3.6, section 18.4: the arguments of ``experiment`` -> the fields of :class:`Experiment`.
EXPERIMENT_FIELDS = {"StartTime": "start_time", "StopTime": "stop_time", "Interval": "interval",
                     "Tolerance": "tolerance"}


def literal_number(node: object) -> float | None:
    """The number a pymoca expression node writes literally (``2``, ``1e-5``, ``-1``), else None.

    Parameters
    ----------
    node : object
        A pymoca ``Primary`` or a unary ``Expression`` (``-`` or ``+`` of a literal).

    Returns
    -------
    float or None
        The value, None when the node is not a literal number (a name, a string, an expression).
    """
    kind = type(node).__name__
    if kind == "Primary":
        value = getattr(node, "value", None)
        return float(value) if is_number(value) else None
    if kind == "Expression" and getattr(node, "operator", None) in ("-", "+") and len(node.operands) == 1:
        inner = literal_number(node.operands[0])
        if inner is not None:
            return -inner if node.operator == "-" else inner
    return None


def model_experiment(cls: object, fail: Callable[[str], None]) -> Experiment | None:
    """The ``experiment(StartTime=, StopTime=, Interval=, Tolerance=)`` annotation of the class ``cls``.

    Parameters
    ----------
    cls : object
        The model's pymoca class (its ``annotation``, a ``ClassModification``, is read).
    fail : callable
        ``fail(message)`` raises the one-line error naming the model's file.

    Returns
    -------
    Experiment or None
        None without an ``experiment`` annotation. An argument that is not a literal number, an
        unknown one (vendor arguments ``__X`` are skipped), ``Interval <= 0``, ``Tolerance <= 0`` or
        ``StopTime < StartTime`` is refused through ``fail``.
    """
    annotation = getattr(cls, "annotation", None)
    for argument in getattr(annotation, "arguments", None) or []:
        element = getattr(argument, "value", None)
        if getattr(getattr(element, "component", None), "name", None) != "experiment":
            continue
        given: dict[str, float] = {}
        for modification in getattr(element, "modifications", None) or []:
            for inner in getattr(modification, "arguments", None) or []:
                name = getattr(getattr(inner.value, "component", None), "name", None)
                if name is None or name.startswith("__"):
                    continue
                if name not in EXPERIMENT_FIELDS:
                    fail(f"malformed experiment annotation: unknown argument {name!r} "
                         f"(known: {', '.join(EXPERIMENT_FIELDS)})")
                values = [literal_number(m) for m in getattr(inner.value, "modifications", None) or []]
                if len(values) != 1 or values[0] is None:
                    fail(f"malformed experiment annotation: {name} must be a literal number")
                given[EXPERIMENT_FIELDS[name]] = values[0]
        experiment = Experiment(**given)
        problems = experiment.problems()
        if problems:
            fail(f"malformed experiment annotation: {problems[0]}")
        return experiment
    return None


def nominals(flat_class: object, fail_at: Callable[[str, str], None]) -> dict[str, float]:
    """``{name: nominal}`` of the flat variables that declare a ``nominal`` attribute.

    Parameters
    ----------
    flat_class : object
        pymoca's flattened class (its ``symbols``).
    fail_at : callable
        ``fail_at(name, message)`` raises the one-line error at the declaration of ``name``.

    Returns
    -------
    dict
        The declared nominal values (a literal, positive and finite number, else refused).
    """
    found = {}
    for flat_name, sym in flat_class.symbols.items():
        node = getattr(sym, "nominal", None)
        if node is None or (type(node).__name__ == "Primary" and getattr(node, "value", None) is None):
            continue
        name = strip_top(flat_name)
        value = literal_number(node)
        if value is None:
            fail_at(name, f"the nominal value of '{name}' must be a literal number")
        problem = nominal_problem(value)
        if problem:
            fail_at(name, f"'{name}': {problem}")
        found[name] = value
    return found
