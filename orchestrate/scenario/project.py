"""The project's own FMUs: ``fmus/<Model>_<ME3|ME2|CS3|CS2>.fmu``, built on first use."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Callable

from orchestrate.scenario.scenario import PROJECT_FMU_DIR

__all__ = ["ensure_project_fmu"]

_PROJECT_FMU = re.compile(r"^(?P<model>\w+)_(?P<variant>ME3|ME2|CS3|CS2)\.fmu$")


def ensure_project_fmu(path: Path, progress: Callable[[str], None] | None = None) -> Path:
    """If ``path`` names one of the project's own FMUs in ``fmus/`` and it is missing, build it."""
    m = _PROJECT_FMU.match(path.name)
    if path.is_file() or m is None or path.resolve().parent != PROJECT_FMU_DIR.resolve():
        return path
    # the compiler (~0.2 s of imports) only when an FMU is missing: a run of built FMUs does not load it
    from orchestrate.compiler.pipeline import DEFAULT_MODELS, build_all

    model = m["model"]
    if model not in DEFAULT_MODELS:
        return path
    built = build_all(PROJECT_FMU_DIR.parent / "modelica", PROJECT_FMU_DIR,
                      models={model: DEFAULT_MODELS[model]}, progress=progress)
    return Path(built[model][m["variant"]])
