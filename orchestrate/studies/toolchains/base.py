"""The contract of an independent Modelica compiler used as a cross-check back end.

A back end reads a Modelica library *as it is* (the same ``.mo`` files the project's own
compiler reads) and simulates one model of it under given input signals, parameter values
and a time grid. Inputs are bound through a small generated wrapper model, because a
wrapper is plain Modelica every compiler accepts::

    model WmrCosimCheck
      WMR.Plants.Kinematic m;
    equation
      m.v = 0.3 + 0.1*sin(1.0*time);
      m.omega = 0.2;
    end WmrCosimCheck;

:class:`InputSignal` is the one definition of a test input: it renders itself as the Modelica
expression of the wrapper and evaluates itself in Python for the project's FMU, so both sides
see the same ``u(t)``. With ``hold=h`` the wrapper samples a time-varying input at ``i * h`` and
holds it (zero-order hold), as the project's open-loop master holds its inputs over each output
interval::

    model WmrCosimCheck
      WMR.Plants.Kinematic m;
      Real u_held_1(start=0.3, fixed=true);
    equation
      der(u_held_1) = 0;
      when sample(0.01, 0.01) then
        reinit(u_held_1, 0.3 + 0.1*sin(1.0*time));
      end when;
      m.v = u_held_1;
      m.omega = 0.2;
    end WmrCosimCheck;

The held value is a state that does not move, set to ``u(0)`` at the start and to ``u(i h)`` at
the time event of ``sample`` at ``i h``: the compiler stops its integrator exactly there, so the
held input is exact (the unicycle under it matches its closed form to 2e-14). Two other forms fail
in rumoca 0.10.2: a ``discrete Real`` set in the ``when`` clause stops its initialization of a
model whose initial equations see it (one that starts in its steady state), and
``u(h*floor(time/h))`` makes state events that its explicit Runge-Kutta cannot restart from on
the motor-driven plants (step size underflow).
"""

from __future__ import annotations

import math
import re
from abc import ABC, abstractmethod
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from orchestrate.checks import is_number
from orchestrate.errors import WmrCosimError

__all__ = ["BackendError", "BackendUnavailable", "CompilerBackend", "InputSignal", "BackendRun",
           "WRAPPER_NAME", "INSTANCE", "wrapper_source"]

#: Name of the generated wrapper model and of the instance of the model under test in it.
WRAPPER_NAME = "WmrCosimCheck"
INSTANCE = "m"

_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*$")


class BackendError(WmrCosimError, RuntimeError):
    """A back end could not load or simulate a model (one line: compiler, model, cause)."""


class BackendUnavailable(WmrCosimError, RuntimeError):
    """The compiler of a back end is not installed or cannot run on this Python."""


@dataclass(frozen=True)
class InputSignal:
    """``u(t) = offset + amplitude * sin(frequency * t)`` (rad/s); amplitude 0 is a constant.

    Parameters
    ----------
    offset : float
        The constant part (finite).
    amplitude : float
        The amplitude of the sine (0: a constant input).
    frequency : float
        The angular frequency [rad/s].
    """

    offset: float
    amplitude: float = 0.0
    frequency: float = 1.0

    def __post_init__(self) -> None:
        for name in ("offset", "amplitude", "frequency"):
            if not math.isfinite(getattr(self, name)):
                raise BackendError(f"input signal {name} must be finite, got {getattr(self, name)!r}")

    @property
    def constant(self) -> bool:
        return self.amplitude == 0.0

    def modelica(self) -> str:
        """The signal as a Modelica expression of ``time`` (``repr`` keeps every float bit; a
        negative factor in parentheses, as Modelica has no ``a + -b``).

        Returns
        -------
        str
            E.g. ``1.0 + 0.5*sin(1.3*time)``.
        """
        if self.constant:
            return repr(float(self.offset))
        return f"{float(self.offset)!r} + {_factor(self.amplitude)}*sin({_factor(self.frequency)}*time)"

    def __call__(self, t: float | np.ndarray) -> float | np.ndarray:
        if self.constant:
            return self.offset + 0.0 * np.asarray(t) if isinstance(t, np.ndarray) else float(self.offset)
        return self.offset + self.amplitude * np.sin(self.frequency * t)


def _factor(value: float) -> str:
    """``repr`` of a float as a factor of a Modelica product: ``(-2.0)`` for a negative one."""
    text = repr(float(value))
    return f"({text})" if text.startswith("-") else text


def _check_name(name: str, what: str) -> str:
    if not _IDENT.match(name):
        raise BackendError(f"{what} {name!r} is not a Modelica name")
    return name


def wrapper_source(model: str, inputs: Mapping[str, InputSignal],
                   parameters: Mapping[str, float] | None = None, hold: float | None = None) -> str:
    """The wrapper model that instantiates ``model`` as ``m`` and drives its inputs.

    Parameters
    ----------
    model : full Modelica name of the model under test, e.g. ``"WMR.Plants.Kinematic"``.
    inputs : ``{input name: signal}``; each becomes the equation ``m.<name> = <signal>``.
    parameters : ``{parameter name: value}``, written as modifiers ``m(<name>=<value>)``.
    hold : None: a time-varying input is the continuous function of ``time``; a period ``h`` [s]:
        it is sampled at ``i * h`` and held until the next sample (see the module docstring), so its
        value on ``[i h, (i + 1) h)`` is ``u(i h)``. A constant input is the same either way.

    Returns
    -------
    str
        The Modelica source of the model ``WmrCosimCheck``.
    """
    _check_name(model, "model")
    if hold is not None and not (is_number(hold) and math.isfinite(hold) and hold > 0):
        raise BackendError(f"the hold period must be a finite number of seconds > 0, got {hold!r}")
    mods = ", ".join(f"{_check_name(k, 'parameter')}={float(v)!r}" for k, v in (parameters or {}).items())
    lines = [f"model {WRAPPER_NAME}", f"  {model} {INSTANCE}{f'({mods})' if mods else ''};"]
    held = {k: f"u_held_{j}" for j, (k, s) in enumerate(inputs.items(), 1) if hold is not None and not s.constant}
    lines += [f"  Real {held[k]}(start={float(s(0.0))!r}, fixed=true);" for k, s in inputs.items() if k in held]
    if inputs:
        lines.append("equation")
        lines += [f"  der({v}) = 0;" for v in held.values()]
        if held:
            lines.append(f"  when sample({float(hold)!r}, {float(hold)!r}) then")
            lines += [f"    reinit({held[k]}, {s.modelica()});" for k, s in inputs.items() if k in held]
            lines.append("  end when;")
        lines += [f"  {INSTANCE}.{_check_name(k, 'input')} = {held.get(k) or s.modelica()};" for k, s in inputs.items()]
    lines.append(f"end {WRAPPER_NAME};")
    return "\n".join(lines) + "\n"


@dataclass
class BackendRun:
    """What a back end returns: the time grid and every requested signal on it (SI units).

    Attributes
    ----------
    time : ndarray
        The grid [s].
    signals : dict of str to ndarray
        Each requested output on the grid.
    wrapper : str
        The wrapper model the compiler simulated (:func:`wrapper_source`).
    seconds : float
        Wall time of the compiler's run [s].
    """

    time: np.ndarray
    signals: dict[str, np.ndarray]
    wrapper: str
    seconds: float


class CompilerBackend(ABC):
    """One independent Modelica compiler. Subclasses set :attr:`name` and implement the rest."""

    #: Name used on the command line (``wmr-cosim compare --toolchain <name>``).
    name: str = ""

    @classmethod
    @abstractmethod
    def version(cls) -> str:
        """The compiler's version; raises :class:`BackendUnavailable` if it is not installed.

        Returns
        -------
        str
            The version string.
        """

    @abstractmethod
    def simulate(self, library: Path, model: str, outputs: Sequence[str], *, inputs: Mapping[str, InputSignal],
                 parameters: Mapping[str, float] | None, stop_time: float, step: float,
                 rtol: float, atol: float, hold: bool = False) -> BackendRun:
        """Simulate ``model`` of ``library`` (a package folder or a single ``.mo`` file, and nothing
        beside it) through :func:`wrapper_source` on the grid ``i * step`` up to ``stop_time``; return
        ``outputs`` (names of the model, without the wrapper's instance prefix), one value per grid
        point: the value *after* any event at that instant. ``hold``: the time-varying inputs are
        sampled at ``i * step`` and held over the step (``wrapper_source(..., hold=step)``).

        Parameters
        ----------
        library : Path
            A package folder or a single ``.mo`` file.
        model : str
            Full Modelica name of the model.
        outputs : sequence of str
            The model's variables to return.
        inputs : mapping of str to InputSignal
            The model's inputs and what drives each.
        parameters : mapping of str to float or None
            Parameter modifiers of the model.
        stop_time : float
            End of the grid [s].
        step : float
            Grid step [s].
        rtol, atol : float
            The compiler's integration tolerances.
        hold : bool
            Hold each time-varying input over a grid step.

        Returns
        -------
        BackendRun
        """
