"""tests/shared_builds.py: a named build runs once per test run and every asker gets its paths; a build
that fails leaves nothing behind that a later asker would take for a result. Reference: a counter of
the calls and the files the builds wrote."""

from __future__ import annotations

from pathlib import Path

import pytest

from shared_builds import shared_build, shared_pickle


class _Factory:
    """The part of pytest's TempPathFactory that shared_build uses, over a folder of this test."""

    def __init__(self, base: Path):
        self.base = base

    def getbasetemp(self) -> Path:
        return self.base


def _counting_build(calls: list[Path]):
    def build(folder: Path) -> dict[str, Path]:
        calls.append(folder)
        (folder / "a.fmu").write_text("a")
        return {"a": folder / "a.fmu"}
    return build


@pytest.mark.parametrize("worker", [None, "gw1"])
def test_a_name_is_built_once_and_every_asker_gets_the_same_paths(tmp_path, monkeypatch, worker):
    if worker is None:
        monkeypatch.delenv("PYTEST_XDIST_WORKER", raising=False)
    else:
        monkeypatch.setenv("PYTEST_XDIST_WORKER", worker)
    base = tmp_path / "popen-gw1"
    base.mkdir()
    calls: list[Path] = []
    first = shared_build(_Factory(base), "x", _counting_build(calls))
    again = shared_build(_Factory(base), "x", _counting_build(calls))
    assert len(calls) == 1 and first == again and first["a"].read_text() == "a"
    # a worker shares the run's root with the other workers, a lone process keeps to its own base
    assert first["a"].parent.parent == (base.parent if worker else base)
    other = shared_build(_Factory(base), "y", _counting_build(calls))
    assert len(calls) == 2 and other["a"] != first["a"]


def test_a_failed_build_is_built_again_in_a_fresh_folder(tmp_path, monkeypatch):
    monkeypatch.delenv("PYTEST_XDIST_WORKER", raising=False)
    calls: list[Path] = []

    def failing(folder: Path) -> dict[str, Path]:
        calls.append(folder)
        raise RuntimeError("gcc failed")

    with pytest.raises(RuntimeError, match="gcc failed"):
        shared_build(_Factory(tmp_path), "x", failing)
    built = shared_build(_Factory(tmp_path), "x", _counting_build(calls))
    assert len(calls) == 2 and calls[0] != calls[1] and built["a"].parent == calls[1]


def test_a_shared_value_is_made_once_and_every_asker_gets_its_own_copy(tmp_path, monkeypatch):
    """shared_pickle: ``make`` runs once per name; every call (the first one's too) gets an equal value that
    is not another call's object; a ``make`` that raises leaves nothing, so the next asker makes it again."""
    monkeypatch.delenv("PYTEST_XDIST_WORKER", raising=False)
    calls: list[int] = []

    def make() -> dict[str, list[float]]:
        calls.append(1)
        return {"x": [1.0, 2.5]}

    first = shared_pickle(_Factory(tmp_path), "v", make)
    again = shared_pickle(_Factory(tmp_path), "v", make)
    assert len(calls) == 1 and first == again == {"x": [1.0, 2.5]} and first is not again
    first["x"].append(3.0)
    assert shared_pickle(_Factory(tmp_path), "v", make) == {"x": [1.0, 2.5]}

    def failing():
        raise RuntimeError("solver failed")

    with pytest.raises(RuntimeError, match="solver failed"):
        shared_pickle(_Factory(tmp_path), "w", failing)
    assert shared_pickle(_Factory(tmp_path), "w", make) == {"x": [1.0, 2.5]} and len(calls) == 2
