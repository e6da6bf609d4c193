"""The pure-Python ``modelica`` package as a second back end (registered, not yet wired).

``modelica`` (PyPI, pre-alpha) needs Python >= 3.12 and has no package-folder loader, so it
cannot run on the project's Python 3.11 set-up. The back end is registered so the command
line names it and says why it cannot run; its simulation is not implemented (it could not
be tried here).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Mapping, Sequence

from orchestrate.studies.toolchains.base import BackendRun, BackendUnavailable, CompilerBackend, InputSignal

__all__ = ["ModelicaBackend"]


class ModelicaBackend(CompilerBackend):
    """Placeholder for the ``modelica`` compiler: reports why it is unavailable."""

    name = "modelica"

    @classmethod
    def version(cls) -> str:
        if sys.version_info < (3, 12):
            raise BackendUnavailable(f"the 'modelica' compiler needs Python >= 3.12, this is "
                                     f"{sys.version_info.major}.{sys.version_info.minor}; use --toolchain rumoca")
        raise BackendUnavailable("the 'modelica' back end is not implemented yet; use --toolchain rumoca")

    def simulate(self, library: Path, model: str, outputs: Sequence[str], *, inputs: Mapping[str, InputSignal],
                 parameters: Mapping[str, float] | None, stop_time: float, step: float,
                 rtol: float, atol: float, hold: bool = False) -> BackendRun:
        raise BackendUnavailable("the 'modelica' back end is not implemented yet; use --toolchain rumoca")
