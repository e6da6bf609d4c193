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


class _Item:
    """What the hook reads of a collected item: its node id, and the markers it is given."""

    def __init__(self, nodeid: str):
        self.nodeid, self.markers = nodeid, []

    def add_marker(self, marker) -> None:
        self.markers.append(marker.name)


def test_the_hook_marks_the_lists_and_hands_the_slow_files_out_heaviest_first():
    """The collection order is what ``--no-loadscope-reorder`` gives xdist: the slow files first, in
    the order of :data:`conftest.SLOW_FILES`, then the rest in their own order (a stable sort)."""
    heavy, lighter = conftest.SLOW_FILES[0], conftest.SLOW_FILES[-1]
    slow_test = sorted(conftest.SLOW_TESTS)[0]
    ids = ["tests/a/test_first.py::test_x", f"{lighter}::test_y", slow_test + "[case]", f"{heavy}::test_z",
           "tests/a/test_first.py::test_w", f"{heavy}::test_v"]
    items = [_Item(i) for i in ids]
    conftest.pytest_collection_modifyitems(None, items)
    assert [i.nodeid for i in items] == [f"{heavy}::test_z", f"{heavy}::test_v", f"{lighter}::test_y",
                                         "tests/a/test_first.py::test_x", slow_test + "[case]",
                                         "tests/a/test_first.py::test_w"]
    assert {i.nodeid: i.markers for i in items} == {
        f"{heavy}::test_z": ["slow"], f"{heavy}::test_v": ["slow"], f"{lighter}::test_y": ["slow"],
        "tests/a/test_first.py::test_x": [], slow_test + "[case]": ["slow"], "tests/a/test_first.py::test_w": []}
