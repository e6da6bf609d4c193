"""The ``slow`` marker's lists (tests/conftest.py) name tests that exist: a renamed file or test would
otherwise silently fall out of the fast subset's exclusions. Reference: the test files themselves,
read with ``ast``."""

from __future__ import annotations

import ast
from pathlib import Path

import conftest

REPO = Path(__file__).resolve().parents[2]


def _test_functions(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    return {n.name for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))
            and n.name.startswith("test")}


def test_every_slow_file_exists_and_holds_tests():
    assert conftest.SLOW_FILES
    for rel in conftest.SLOW_FILES:
        assert _test_functions(REPO / rel), rel


def test_every_slow_test_exists():
    assert conftest.SLOW_TESTS
    for node in conftest.SLOW_TESTS:
        rel, name = node.split("::")
        assert (REPO / rel).is_file(), node
        assert name in _test_functions(REPO / rel), node
        assert rel not in conftest.SLOW_FILES, f"{node}: its whole file is marked already"
