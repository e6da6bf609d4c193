"""The front end as a package (issue 24): modules and functions of a size a reader can hold, no private
name crossing a module, and the public names of the old single module still importable.

The limits are the issue's targets (a module of at most about 600 lines, a function of at most about
80); they are checked with :mod:`ast` on the source, so a long function hidden in a class counts too.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

FRONTEND = Path(__file__).resolve().parents[2] / "orchestrate" / "compiler" / "frontend"
MAX_MODULE_LINES = 600
MAX_FUNCTION_LINES = 80


def _modules() -> list[Path]:
    return sorted(FRONTEND.glob("*.py"))


def long_functions(path: Path, limit: int = MAX_FUNCTION_LINES) -> list[str]:
    """``"module:function (n lines)"`` for every function or method of ``path`` longer than ``limit``."""
    tree = ast.parse(path.read_text(), str(path))
    return [f"{path.name}:{node.name} ({node.end_lineno - node.lineno + 1} lines)"
            for node in ast.walk(tree)
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
            and node.end_lineno - node.lineno + 1 > limit]


def private_imports(path: Path) -> list[str]:
    """``"module imports _name from source"`` for every private name ``path`` imports from another module of
    the project (a third-party library's private name, such as pymoca's ``_options``, is its own affair)."""
    tree = ast.parse(path.read_text(), str(path))
    return [f"{path.name} imports {a.name} from {'.' * node.level}{node.module or ''}"
            for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)
            if node.level or (node.module or "").split(".")[0] == "orchestrate"
            for a in node.names if a.name.startswith("_")]


def test_the_front_end_is_a_package_of_several_modules():
    assert (FRONTEND / "__init__.py").is_file()
    assert not (FRONTEND.parent / "frontend.py").exists()
    assert len(_modules()) >= 8


@pytest.mark.parametrize("path", _modules(), ids=lambda p: p.name)
def test_module_is_short(path):
    assert len(path.read_text().splitlines()) <= MAX_MODULE_LINES


@pytest.mark.parametrize("path", _modules(), ids=lambda p: p.name)
def test_functions_are_short(path):
    assert long_functions(path) == []


@pytest.mark.parametrize("path", _modules(), ids=lambda p: p.name)
def test_no_private_name_crosses_a_module(path):
    assert private_imports(path) == []


def test_checkers_find_what_they_look_for(tmp_path):
    """The checks themselves: a 90-line function and an imported private name are found."""
    src = tmp_path / "m.py"
    src.write_text("from .a import _hidden, shown\n\ndef f():\n" + "    x = 1\n" * 89)
    assert long_functions(src) == ["m.py:f (90 lines)"]
    assert private_imports(src) == ["m.py imports _hidden from .a"]
    src.write_text("from __future__ import annotations\nfrom .a import shown\n\ndef f():\n    return 1\n")
    assert long_functions(src) == [] and private_imports(src) == []


def test_public_names_of_the_single_module_are_importable():
    """What ``orchestrate.compiler.frontend`` offered as one module it offers as a package, the same objects."""
    from orchestrate.compiler import frontend
    from orchestrate.compiler.frontend import events, load, parse
    from orchestrate.compiler.modelica_source import ModelicaBuildError

    # the old module's names, and ParseCache (added since: a build's parsed files, test_parse_cache.py)
    assert set(frontend.__all__) == {"HYSTERESIS", "ModelicaBuildError", "load_explicit_ode", "model_source_files",
                                     "ParseCache"}
    assert frontend.ParseCache is parse.ParseCache
    assert frontend.load_explicit_ode is load.load_explicit_ode
    assert frontend.model_source_files is parse.model_source_files
    assert frontend.ModelicaBuildError is ModelicaBuildError
    assert frontend.HYSTERESIS == events.HYSTERESIS == 1e-10
