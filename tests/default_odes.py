"""The front end's :class:`~orchestrate.compiler.ode.ExplicitODE` of every default model, loaded once per run.

test_dependencies.py (every default model), test_frontend.py (the plants) and test_modelica_regulator.py
(the closed loop) test the same loads of ``modelica/``: about 0.8 CPU-s each. :func:`default_odes`
loads them all once in the test run (:func:`shared_builds.shared_build`: one pytest-xdist worker loads,
the others wait) and keeps them pickled in the run's temporary folder; every caller unpickles its own
copy (CasADi functions pickle through their serialization), so no test sees another's changes.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from orchestrate.compiler.ode import ExplicitODE
from shared_builds import shared_pickle

MODELICA_DIR = Path(__file__).resolve().parents[1] / "modelica"


def _load() -> dict[str, ExplicitODE]:
    """``{short name: ExplicitODE}`` of every default model, loaded by the front end."""
    from orchestrate.compiler.frontend import load_explicit_ode
    from orchestrate.compiler.pipeline import DEFAULT_MODELS

    return {short: load_explicit_ode(MODELICA_DIR, name) for short, name in DEFAULT_MODELS.items()}


def default_odes(tmp_path_factory: pytest.TempPathFactory) -> dict[str, ExplicitODE]:
    """``{short name: ExplicitODE}`` of :data:`~orchestrate.compiler.pipeline.DEFAULT_MODELS`.

    Parameters
    ----------
    tmp_path_factory
        pytest's session temporary-folder factory (the run's shared folder holds the pickle).

    Returns
    -------
    dict[str, ExplicitODE]
        A fresh copy, loaded by :func:`~orchestrate.compiler.frontend.load_explicit_ode` once per run.
    """
    return shared_pickle(tmp_path_factory, "default_odes", _load)
