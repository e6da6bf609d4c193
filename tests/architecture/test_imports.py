"""The package's import graph: no cycles and no upward imports, counting function-local imports.

The reference is the dependency rule of ``docs/architecture.md``: a module of ``orchestrate`` may
import only from its own package or from a layer below it. The graph is read from the source with
:mod:`ast` (every ``import`` statement, at module level or inside a function), not by importing the
modules, so an import that only runs when a function is called counts like any other.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / "orchestrate"

#: Layers from the top (index 0) down; a module may import only from its own layer or one below.
#: Packages that share a layer are independent: neither may import the other.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("orchestrate.cli",),
    ("orchestrate.testing",),
    ("orchestrate.studies",),
    ("orchestrate.ssp",),
    ("orchestrate.scenario",),
    ("orchestrate.cosim",),
    ("orchestrate.results",),
    ("orchestrate.plant", "orchestrate.controllers"),
    ("orchestrate.compiler",),
    ("orchestrate.native_build", "orchestrate.units", "orchestrate.textfile", "orchestrate.checks"),
    ("orchestrate.docstrings",),
    ("orchestrate.errors",),
)


def module_name(path: Path, package: Path = PACKAGE) -> str:
    parts = path.relative_to(package.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports_of(path: Path, package: Path = PACKAGE) -> set[str]:
    """Every ``orchestrate`` module ``path`` imports, resolved to a module of the package."""
    mod = module_name(path, package)
    is_pkg = path.name == "__init__.py"
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.split(".")[0] == "orchestrate"}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = mod.split(".") if is_pkg else mod.split(".")[:-1]
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != "orchestrate":
                continue
            found.add(target)
            for a in node.names:                      # ``from orchestrate.x import module``
                sub = package.parent / (target + "." + a.name).replace(".", "/")
                if sub.with_suffix(".py").exists() or (sub / "__init__.py").exists():
                    found.add(target + "." + a.name)
    return found


def graph() -> dict[str, set[str]]:
    return {module_name(p): imports_of(p) for p in sorted(PACKAGE.rglob("*.py"))}


def layer_of(mod: str) -> tuple[int, str]:
    for i, layer in enumerate(LAYERS):
        for pkg in layer:
            if mod == pkg or mod.startswith(pkg + "."):
                return i, pkg
    return -1, "orchestrate"          # the package root: the public API, may import anything


def find_cycle(g: dict[str, set[str]]) -> list[str] | None:
    """One import cycle among the modules of ``g`` (package ``__init__`` edges included), or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> list[str] | None:
        state[m] = 1
        stack.append(m)
        for d in sorted(g.get(m, ())):
            if d not in g or d == m:
                continue
            if state.get(d) == 1:
                return stack[stack.index(d):] + [d]
            if d not in state and (c := visit(d)):
                return c
        stack.pop()
        state[m] = 2
        return None

    for m in sorted(g):
        if m not in state and (c := visit(m)):
            return c
    return None


def upward_imports(g: dict[str, set[str]]) -> list[str]:
    bad = []
    for mod, deps in g.items():
        li, lpkg = layer_of(mod)
        if li < 0:
            continue
        for d in deps:
            di, dpkg = layer_of(d)
            if di < 0 and d != "orchestrate":
                continue
            if d == "orchestrate" or di < li or (di == li and dpkg != lpkg):
                bad.append(f"{mod} imports {d}")
    return sorted(bad)


def test_no_import_cycle():
    cycle = find_cycle(graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_imports_point_down_the_layers():
    assert upward_imports(graph()) == []


def test_every_module_is_in_a_layer():
    unplaced = [m for m in graph() if layer_of(m)[0] < 0 and m != "orchestrate"]
    assert unplaced == []


def test_checker_sees_function_local_cycles_and_upward_imports():
    """The checker itself: a cycle made only of function-local imports, and an upward import, are found."""
    g = {"orchestrate.cosim.a": {"orchestrate.cosim.b"}, "orchestrate.cosim.b": {"orchestrate.cosim.a"}}
    assert find_cycle(g) == ["orchestrate.cosim.a", "orchestrate.cosim.b", "orchestrate.cosim.a"]
    assert upward_imports({"orchestrate.plant.x": {"orchestrate.cosim.master"}}) == \
        ["orchestrate.plant.x imports orchestrate.cosim.master"]
    assert upward_imports({"orchestrate.plant.x": {"orchestrate.controllers.dixon"}}) != []
    assert upward_imports({"orchestrate.cosim.x": {"orchestrate.plant.adapter"}}) == []


@pytest.mark.parametrize("source, expected", [
    ("def f():\n    from orchestrate.cosim.master import simulate\n", {"orchestrate.cosim.master"}),
    ("from .master import simulate\n", {"orchestrate.cosim.master"}),
    ("from ..results import result\n", {"orchestrate.results", "orchestrate.results.result"}),
])
def test_checker_reads_local_and_relative_imports(tmp_path, source, expected):
    pkg = tmp_path / "orchestrate"
    (pkg / "cosim").mkdir(parents=True)
    (pkg / "results").mkdir()
    (pkg / "results" / "result.py").write_text("")
    f = pkg / "cosim" / "native_loop.py"
    f.write_text(source)
    assert imports_of(f, pkg) == expected


#: Import name -> distribution in pyproject.toml, where they differ.
_DIST_OF = {"distributed": "dask", "tomli_w": "tomli-w", "antlr4": "antlr4-python3-runtime", "PIL": "pillow"}


#: The pytest plugin (``pytest11`` entry point) is imported only by a running pytest, which the
#: user installed to run it: pytest is the one import it may make that is not a runtime dependency.
_PYTEST_PLUGIN = PACKAGE / "testing" / "plugin.py"


def _third_party_imports(skip: tuple[Path, ...] = (_PYTEST_PLUGIN,)) -> set[str]:
    import sys

    names: set[str] = set()
    for path in PACKAGE.rglob("*.py"):
        if path in skip:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
    return {n for n in names if n not in sys.stdlib_module_names and n not in ("orchestrate", "__future__")}


def test_runtime_dependencies_are_what_the_package_imports():
    """pyproject's ``dependencies`` name exactly the distributions ``orchestrate`` imports: none unused
    (fmu-manipulation-toolbox was pinned and never imported), none missing."""
    import re
    import tomllib

    project = tomllib.loads((PACKAGE.parent / "pyproject.toml").read_text())["project"]
    declared = {re.split(r"[\[=<>~!; ]", d, maxsplit=1)[0].lower() for d in project["dependencies"]}
    imported = {_DIST_OF.get(n, n).lower() for n in _third_party_imports()}
    assert declared == imported
    # the plugin imports pytest and nothing the runtime does not declare; nothing else imports pytest
    assert {_DIST_OF.get(n, n).lower() for n in _third_party_imports(skip=())} == declared | {"pytest"}
