"""Every module, name, file and test the docs point to exists.

Scanned: README.md, docs/*.md, fmus/README.md and the Modelica library's documentation
(``modelica/**/*.mo``). A reference is ``orchestrate.a.b`` or ``orchestrate.a.b.Name`` (imported, then
looked up attribute by attribute), a repository path ``orchestrate/...``, ``tests/...``,
``benchmarks/...``, ``examples/...`` (the file or folder exists), or ``tests/x.py::test_name`` (the
test is defined there). A page that moves code -- a module becoming a package, a function renamed --
fails here until its docs follow.
"""

from __future__ import annotations

import importlib
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PAGES = sorted([ROOT / "README.md", ROOT / "fmus" / "README.md", *(ROOT / "docs").glob("*.md"),
                *(ROOT / "modelica").rglob("*.mo")])
DOTTED = re.compile(r"(?<![\w/.])(orchestrate(?:\.[A-Za-z_][A-Za-z0-9_]*)+)")
PATH = re.compile(r"(?<![\w/.])((?:orchestrate|tests|benchmarks|examples)/[A-Za-z0-9_./-]*[A-Za-z0-9_])")
TEST = re.compile(r"(tests/[A-Za-z0-9_/]+\.py)::([A-Za-z0-9_]+)")


def resolve(dotted: str) -> bool:
    """Whether ``orchestrate.x.y.Name`` is an importable module followed by attributes."""
    parts = dotted.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        for attr in parts[cut:]:
            if not hasattr(obj, attr):
                return False
            obj = getattr(obj, attr)
        return True
    return False


def references(text: str) -> tuple[set[str], set[str], set[tuple[str, str]]]:
    dotted = {d.rstrip(".") for d in DOTTED.findall(text)}
    dotted = {d for d in dotted if not d.endswith((".py", ".md"))}
    paths = {p.rstrip(".") for p in PATH.findall(text)}
    return dotted, paths, set(TEST.findall(text))


def _cases():
    for page in PAGES:
        dotted, paths, tests = references(page.read_text(encoding="utf-8"))
        rel = page.relative_to(ROOT).as_posix()
        yield rel, dotted, paths, tests


def test_the_scan_finds_references():
    total = sum(len(d) + len(p) for _, d, p, _ in _cases())
    assert total >= 60   # 85 on the pages of issue 24: a broken pattern finds far fewer


@pytest.mark.parametrize("page, dotted, paths, tests", list(_cases()), ids=[c[0] for c in _cases()])
def test_every_reference_resolves(page, dotted, paths, tests):
    bad = sorted(d for d in dotted if not resolve(d))
    bad += sorted(p for p in paths if not (ROOT / p).exists())
    for file, name in tests:
        source = ROOT / file
        if not source.is_file() or not re.search(rf"^(async )?def {name}\(", source.read_text(encoding="utf-8"), re.M):
            bad.append(f"{file}::{name}")
    assert not bad, f"{page} points to what does not exist: {bad}"


def test_resolve_refuses_what_is_not_there():
    assert resolve("orchestrate.cosim.master.simulate")
    assert not resolve("orchestrate.cosim.master.simulat")
    assert not resolve("orchestrate.build.frontend")
