"""Test FMUs built once per test run, however many pytest-xdist workers and test modules ask for them.

A session fixture imported into several test modules (``from c_fmus import c_fmus``) is a separate
fixture in each, and each xdist worker is a separate session: without help the same FMUs would be
compiled once per module per worker. :func:`shared_build` keeps one folder per build name in the run's
temporary root (the parent of the workers' base folders under xdist, the base folder otherwise), and
a file lock (the pattern of pytest-xdist's documentation, "Making session-scoped fixtures execute only
once") lets the first asker build while the others wait, then read the result's paths.
"""

from __future__ import annotations

import json
import os
import pickle
import tempfile
from collections.abc import Callable
from typing import Any
from pathlib import Path

import pytest
from filelock import FileLock


def run_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The temporary folder every process of this test run shares (xdist's workers: their parent)."""
    base = tmp_path_factory.getbasetemp()
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base


def run_lock(tmp_path_factory: pytest.TempPathFactory, name: str) -> FileLock:
    """A lock named ``name`` held by one process of this test run at a time."""
    return FileLock(str(run_root(tmp_path_factory) / f"{name}.lock"))


def shared_build(tmp_path_factory: pytest.TempPathFactory, name: str,
                 build: Callable[[Path], dict[str, Path]]) -> dict[str, Path]:
    """``build(folder)`` run once in this test run; every later call returns the same paths.

    Parameters
    ----------
    tmp_path_factory
        pytest's session temporary-folder factory.
    name
        Names the build (its lock and its record of paths); one name, one build.
    build
        Builds into the fresh folder it is given and returns ``{key: path}``.

    Returns
    -------
    dict[str, Path]
        What ``build`` returned, read back from the record by every process but the builder. A build
        that raised leaves no record, so the next asker builds again in a fresh folder.
    """
    root = run_root(tmp_path_factory)
    record = root / f"{name}.json"
    with run_lock(tmp_path_factory, name):
        if record.is_file():
            return {key: Path(p) for key, p in json.loads(record.read_text()).items()}
        built = build(Path(tempfile.mkdtemp(prefix=f"{name}-", dir=root)))
        fd, part = tempfile.mkstemp(prefix=f".{name}-", suffix=".json.part", dir=root)  # O_EXCL, O_NOFOLLOW
        with os.fdopen(fd, "w") as stream:
            json.dump({key: str(p) for key, p in built.items()}, stream)
        os.replace(part, record)
    return built


def shared_pickle(tmp_path_factory: pytest.TempPathFactory, name: str, make: Callable[[], Any]) -> Any:
    """``make()`` computed once in this test run (:func:`shared_build`) and kept pickled in the run's folder.

    Parameters
    ----------
    tmp_path_factory
        pytest's session temporary-folder factory.
    name
        Names the value (its build); one name, one value.
    make
        Computes the value (anything :mod:`pickle` writes).

    Returns
    -------
    Any
        A fresh copy unpickled for every caller, the first one's too, so no test sees another's changes.
    """
    def build(folder: Path) -> dict[str, Path]:
        target, part = folder / "value.pickle", folder / ".value.pickle.part"
        with open(os.open(part, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o600), "wb") as stream:
            pickle.dump(make(), stream)
        os.replace(part, target)
        return {"value": target}

    return pickle.loads(shared_build(tmp_path_factory, name, build)["value"].read_bytes())
