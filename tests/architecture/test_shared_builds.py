"""tests/shared_builds.py: a named build runs once per test run and every asker gets its paths; a build
that fails leaves nothing behind that a later asker would take for a result. Reference: a counter of
the calls and the files the builds wrote."""

from __future__ import annotations

from pathlib import Path

import pytest

from shared_builds import shared_build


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
