"""rumoca (a Modelica compiler written in Rust, from PyPI) as a cross-check back end.

rumoca 0.10.2 parses, flattens and simulates the library's source itself; none of the
project's compiler (pymoca, CasADi, the FMU writer) is involved. Its session API:
``rumoca.Session(roots=[dir])`` makes the library's top-level packages resolvable,
``session.loads(source, model=...)`` compiles the generated wrapper, and
``model.simulate(t=(0, T), dt=h, config=SimConfig(rtol=..., atol=...))`` integrates it and
samples every variable on ``i * h``.
"""

from __future__ import annotations

import time as _time
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from orchestrate.errors import first_line
from orchestrate.studies.toolchains.base import (BackendError, BackendRun, BackendUnavailable, CompilerBackend,
                                                 INSTANCE, InputSignal, WRAPPER_NAME, wrapper_source)

__all__ = ["RumocaBackend"]


def _rumoca():
    try:
        import rumoca
    except ImportError as exc:   # a dependency of the project: only a broken install gets here
        raise BackendUnavailable(f"rumoca is not importable ({first_line(exc)}); "
                                 f"reinstall the project: pip install -e .") from None
    return rumoca


def _diagnostics(exc: Exception) -> str:
    diags = getattr(exc, "diagnostics", None) or []
    for d in diags:
        if getattr(d, "level", "") == "error":
            where = f"{Path(d.file).name}:{d.line}: " if getattr(d, "file", None) else ""
            return where + first_line(d.message)
    return first_line(exc)


class RumocaBackend(CompilerBackend):
    """:class:`CompilerBackend` on rumoca's Python API."""

    name = "rumoca"
    #: rumoca's error-controlled explicit Runge-Kutta: on the closed loop its default (BDF)
    #: solver reaches 3e-7 of the range at rtol 1e-10 and stops on an internal consistency
    #: check at 1e-12 (RigidBody), the explicit one reaches 1.7e-8 at 1e-10 and 1.3e-10 at 1e-12.
    solver = "rk-like"

    @classmethod
    def version(cls) -> str:
        return str(_rumoca().version())

    def simulate(self, library: Path, model: str, outputs: Sequence[str], *, inputs: Mapping[str, InputSignal],
                 parameters: Mapping[str, float] | None, stop_time: float, step: float,
                 rtol: float, atol: float) -> BackendRun:
        rumoca = _rumoca()
        library = Path(library).resolve()
        source = wrapper_source(model, inputs, parameters)
        root = library.parent      # the folder holding the package folder or the single .mo file
        t0 = _time.perf_counter()
        try:
            session = rumoca.Session(roots=[str(root)])
            if library.is_file():              # a single .mo file: load it so its classes resolve
                session.load(str(library), model=model)
            compiled = session.loads(source, model=WRAPPER_NAME, filename=f"{WRAPPER_NAME}.mo")
            res = compiled.simulate((0.0, float(stop_time)), dt=float(step),
                                    config=rumoca.SimConfig(solver=self.solver, rtol=float(rtol),
                                                                    atol=float(atol)))
        except rumoca.RumocaError as exc:
            raise BackendError(f"rumoca: {model}: {_diagnostics(exc)}") from None
        seconds = _time.perf_counter() - t0
        t = np.asarray(res.time, dtype=float)
        names = set(res.names)
        signals = {}
        for out in outputs:
            key = f"{INSTANCE}.{out}"
            if key not in names:
                raise BackendError(f"rumoca: {model}: the simulation has no variable '{out}' "
                                   f"(has: {', '.join(sorted(names)[:12])})")
            signals[out] = np.asarray(res[key], dtype=float)
        if getattr(res, "termination", None) not in (None, "", "completed", "finished"):
            raise BackendError(f"rumoca: {model}: simulation ended early: {res.termination}")
        return BackendRun(t, signals, source, seconds)
