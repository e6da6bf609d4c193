"""The contract of an independent Modelica compiler used as a cross-check back end.

A back end reads a Modelica library *as it is* (the same ``.mo`` files the project's own
compiler reads) and simulates one model of it under given input signals, parameter values
and a time grid. Inputs are bound through a small generated wrapper model, because a
wrapper is plain Modelica every compiler accepts::

    model WmrCosimCheck
      WMR.Plants.Kinematic m(v(start=0), omega(start=0));
    equation
      m.v = 0.3 + 0.1*sin(1.0*time);
      m.omega = 0.2;
    end WmrCosimCheck;

:class:`InputSignal` is the one definition of a test input: it renders itself as the Modelica
expression of the wrapper and evaluates itself in Python for the project's FMU, so both sides
see the same ``u(t)``.
"""

from __future__ import annotations

import math
import re
from abc import ABC, abstractmethod
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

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
    """``u(t) = offset + amplitude * sin(frequency * t)`` (rad/s); amplitude 0 is a constant."""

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
        """The signal as a Modelica expression of ``time`` (``repr`` keeps every float bit)."""
        if self.constant:
            return repr(float(self.offset))
        return f"{float(self.offset)!r} + {float(self.amplitude)!r}*sin({float(self.frequency)!r}*time)"

    def __call__(self, t: float | np.ndarray) -> float | np.ndarray:
        if self.constant:
            return self.offset + 0.0 * np.asarray(t) if isinstance(t, np.ndarray) else float(self.offset)
        return self.offset + self.amplitude * np.sin(self.frequency * t)


def _check_name(name: str, what: str) -> str:
    if not _IDENT.match(name):
        raise BackendError(f"{what} {name!r} is not a Modelica name")
    return name


def wrapper_source(model: str, inputs: Mapping[str, InputSignal],
                   parameters: Mapping[str, float] | None = None) -> str:
    """The wrapper model that instantiates ``model`` as ``m`` and drives its inputs.

    Parameters
    ----------
    model : full Modelica name of the model under test, e.g. ``"WMR.Plants.Kinematic"``.
    inputs : ``{input name: signal}``; each becomes the equation ``m.<name> = <signal>``.
    parameters : ``{parameter name: value}``, written as modifiers ``m(<name>=<value>)``.
    """
    _check_name(model, "model")
    mods = ", ".join(f"{_check_name(k, 'parameter')}={float(v)!r}" for k, v in (parameters or {}).items())
    lines = [f"model {WRAPPER_NAME}", f"  {model} {INSTANCE}{f'({mods})' if mods else ''};"]
    if inputs:
        lines.append("equation")
        lines += [f"  {INSTANCE}.{_check_name(k, 'input')} = {s.modelica()};" for k, s in inputs.items()]
    lines.append(f"end {WRAPPER_NAME};")
    return "\n".join(lines) + "\n"


@dataclass
class BackendRun:
    """What a back end returns: the time grid and every requested signal on it (SI units)."""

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
        """The compiler's version; raises :class:`BackendUnavailable` if it is not installed."""

    @abstractmethod
    def simulate(self, library: Path, model: str, outputs: Sequence[str], *, inputs: Mapping[str, InputSignal],
                 parameters: Mapping[str, float] | None, stop_time: float, step: float,
                 rtol: float, atol: float) -> BackendRun:
        """Simulate ``model`` of ``library`` (a package folder or a single ``.mo`` file) through
        :func:`wrapper_source` on the grid ``i * step`` up to ``stop_time``; return ``outputs``
        (names of the model, without the wrapper's instance prefix)."""
