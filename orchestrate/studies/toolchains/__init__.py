"""Independent Modelica compilers as pluggable cross-check back ends.

    from orchestrate.studies.toolchains import backend
    run = backend("rumoca").simulate(library, "WMR.Plants.Kinematic", ["x", "y", "theta"],
                                     inputs={"v": InputSignal(0.3), "omega": InputSignal(0.2)},
                                     parameters=None, stop_time=10, step=0.01, rtol=1e-10, atol=1e-12)

A back end is a :class:`~orchestrate.studies.toolchains.base.CompilerBackend` registered in
:data:`BACKENDS` under its command-line name. ``rumoca`` is a dependency of the project;
``modelica`` (pure Python, needs Python >= 3.12) is used when it is installed.
"""

from __future__ import annotations

from orchestrate.studies.toolchains.base import (BackendError, BackendRun, BackendUnavailable, CompilerBackend,
                                                 InputSignal, wrapper_source)
from orchestrate.studies.toolchains.modelica_backend import ModelicaBackend
from orchestrate.studies.toolchains.rumoca_backend import RumocaBackend

__all__ = ["BACKENDS", "backend", "BackendError", "BackendRun", "BackendUnavailable", "CompilerBackend",
           "InputSignal", "wrapper_source"]

#: Command-line name -> back-end class.
BACKENDS: dict[str, type[CompilerBackend]] = {b.name: b for b in (RumocaBackend, ModelicaBackend)}


def backend(name: str) -> CompilerBackend:
    """The back end called ``name``; :class:`BackendError` for an unknown name,
    :class:`BackendUnavailable` when its compiler is not installed.

    Parameters
    ----------
    name : str
        A key of :data:`BACKENDS` (``rumoca``, ``modelica``).

    Returns
    -------
    CompilerBackend
        An instance, its compiler found.
    """
    try:
        cls = BACKENDS[name]
    except KeyError:
        raise BackendError(f"unknown compiler '{name}' (known: {', '.join(BACKENDS)})") from None
    cls.version()
    return cls()
