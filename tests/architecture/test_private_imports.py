"""No private name (``_x``) is imported from one module of the project into another.

DEVELOPERS.md's rule: a name a module wants others to use is public (in its ``__all__`` or at least
without the underscore); importing ``_x`` across modules hides a dependency the owner cannot see
when they change ``_x``. Read from the source with :mod:`ast` (``from m import _x`` at module level
or inside a function, relative imports too, and ``import m._x``), for the package and the
benchmarks. ``__dunder__`` names are not private.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

#: Imports of private names allowed to remain (none: issue 24 made the last ones public). The test
#: fails when one is added, or when a listed one is gone, so the list only shrinks.
REMAINING: set[tuple[str, str, str]] = set()


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def private_imports(path: Path, root: Path = ROOT) -> set[tuple[str, str, str]]:
    """``(file, module, name)`` of every private name ``path`` imports from a project module."""
    rel = path.relative_to(root).as_posix()
    package = rel.removesuffix(".py").split("/")[:-1]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), rel)):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            if not module.startswith("orchestrate"):
                continue
            found |= {(rel, module, a.name) for a in node.names if _private(a.name)}
            found |= {(rel, module, p) for p in module.split(".") if _private(p)}
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("orchestrate"):
                    found |= {(rel, a.name, p) for p in a.name.split(".") if _private(p)}
    return found


def project_private_imports(root: Path = ROOT) -> set[tuple[str, str, str]]:
    files = sorted((root / "orchestrate").rglob("*.py")) + sorted((root / "benchmarks").rglob("*.py"))
    return set().union(*(private_imports(p, root) for p in files))


def test_no_private_name_is_imported_across_modules():
    found = project_private_imports()
    assert sorted(found - REMAINING) == [], "import the public name (or make it public) instead"
    assert sorted(REMAINING - found) == [], "gone: remove it from REMAINING"


@pytest.mark.parametrize("source, expected", [
    ("from orchestrate.studies.sweep import _execute_inline, worker_plant\n",
     {("orchestrate/cosim/m.py", "orchestrate.studies.sweep", "_execute_inline")}),
    ("def f():\n    from orchestrate.cosim.master import _layout\n",
     {("orchestrate/cosim/m.py", "orchestrate.cosim.master", "_layout")}),
    ("from .master import _grid\n", {("orchestrate/cosim/m.py", "orchestrate.cosim.master", "_grid")}),
    ("from ..results import _x\n", {("orchestrate/cosim/m.py", "orchestrate.results", "_x")}),
    ("import orchestrate.cosim._native\n", {("orchestrate/cosim/m.py", "orchestrate.cosim._native", "_native")}),
    ("from orchestrate.cosim.master import simulate, __all__\nfrom numpy import _globals\n", set()),
])
def test_checker_finds_private_imports(tmp_path, source, expected):
    f = tmp_path / "orchestrate" / "cosim" / "m.py"
    f.parent.mkdir(parents=True)
    f.write_text(source)
    assert private_imports(f, tmp_path) == expected
