"""What an FMU of the project suggests to its importer: the ``<DefaultExperiment>`` and the nominal values.

From the model's ``experiment`` annotation (:class:`~orchestrate.compiler.ode.Experiment`) and the
``nominal`` attributes of its variables (:attr:`~orchestrate.compiler.ode.Variable.nominal`):
:mod:`.fmu_writer` writes them into the ME FMU's ``modelDescription.xml`` and hands the states'
nominals to ``c/wmr_nominals.h`` (``fmi3GetNominalsOfContinuousStates``); the wrappers
(:mod:`.cosim_wrap`, :mod:`.me2_wrap`) carry them over.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from orchestrate.checks import is_number
from orchestrate.compiler.fmu_package import FMUBuildError
from orchestrate.compiler.ode import ExplicitODE

__all__ = ["DEFAULT_TOLERANCE", "checked_tolerance", "declared_nominals", "default_experiment", "state_nominals"]

#: The relative tolerance every FMU of the project suggests (``<DefaultExperiment tolerance>``): for
#: the importer's integrator of the ME FMUs, and the CS FMUs' own when the importer passes none.
#: Measured on the motor plants against CVode at 1e-12 (tests/compiler/test_cs_adaptive.py), at
#: communication steps of 1 ms, 10 ms and 0.1 s: at 1e-9 the CS runs are within 2.7e-9 of every
#: output's range (the friction plant's holding torque, an output computed from the currents and the
#: other wheel's acceleration; the states within 1.5e-10); at 1e-8 that torque is 2.2e-8 off, above the
#: 1e-8 the project asks for, the states 2e-9.
DEFAULT_TOLERANCE = 1e-9


def checked_tolerance(value: object, owner: str, *, attribute: bool = False) -> float:
    """``value`` as a float if it is a relative tolerance (a positive finite number), else FMUBuildError.

    The one check of a tolerance an FMU is built with (:func:`~.fmu_writer.write_me_fmu`,
    :func:`~.cosim_wrap.wrap_cosim`) or carries over (:func:`~.cosim_wrap.experiment_tolerance`).

    Parameters
    ----------
    value : object
        The tolerance: a number (text, a bool or NumPy's bool are refused), or with ``attribute`` the text
        of a ``<DefaultExperiment tolerance>`` attribute.
    owner : str
        What the message names first (the model or the FMU file).
    attribute : bool
        ``value`` is the attribute's text, parsed as a float.

    Returns
    -------
    float

    Raises
    ------
    FMUBuildError
        ``"<owner>: the tolerance must be a positive number, not <value>"`` (with ``attribute``:
        ``"<owner>: DefaultExperiment tolerance must be ..."``).
    """
    number = value
    if attribute:
        try:
            number = float(str(value))
        except ValueError:
            number = math.nan
    if not (is_number(number) and 0.0 < number < math.inf):
        what = "DefaultExperiment tolerance" if attribute else "the tolerance"
        raise FMUBuildError(f"{owner}: {what} must be a positive number, not {value!r}")
    return float(number)


def declared_nominals(ode: ExplicitODE) -> dict[str, float]:
    """``{name: nominal}`` of the model's variables that declare a nominal value.

    Parameters
    ----------
    ode : ExplicitODE
        The model (its states, inputs, outputs and parameters).

    Returns
    -------
    dict
        The nominal of each variable that has one (a state shown as an output is one variable).
    """
    return {v.name: float(v.nominal) for v in (*ode.states, *ode.inputs, *ode.outputs, *ode.parameters)
            if v.nominal is not None}


def default_experiment(ode: ExplicitODE, tolerance: float | None = None) -> dict[str, str]:
    """The attributes of the ME FMU's ``<DefaultExperiment>``: the model's experiment, the tolerance.

    Parameters
    ----------
    ode : ExplicitODE
        The model (its :class:`~orchestrate.compiler.ode.Experiment`, if any).
    tolerance : float, optional
        Overrides the experiment's ``Tolerance``; without either, :data:`DEFAULT_TOLERANCE`.

    Returns
    -------
    dict
        ``startTime``, ``stopTime``, ``stepSize`` (the ``Interval``) where the experiment gives them, and
        ``tolerance``, as the XML writes them.
    """
    ex = ode.experiment
    attributes = {}
    if ex is not None:
        for attribute, value in (("startTime", ex.start_time), ("stopTime", ex.stop_time),
                                 ("stepSize", ex.interval)):
            if value is not None:
                attributes[attribute] = repr(float(value))
    if tolerance is None:
        tolerance = ex.tolerance if ex is not None and ex.tolerance is not None else DEFAULT_TOLERANCE
    attributes["tolerance"] = repr(float(tolerance))
    return attributes


def state_nominals(ode: ExplicitODE, value_references: Mapping[str, int]) -> dict[int, float]:
    """``{value reference: nominal}`` of the states that declare a nominal, in CasADi's description.

    Parameters
    ----------
    ode : ExplicitODE
        The model.
    value_references : Mapping[str, int]
        ``{name: value reference}`` of the variables of CasADi's ``modelDescription.xml`` (the states').

    Returns
    -------
    dict
        What :func:`~orchestrate.compiler.casadi_patches.nominals_head` orders by the wrapper's states.
    """
    return {value_references[v.name]: float(v.nominal) for v in ode.states if v.nominal is not None}
