"""docs/paper_map.md and the code's ``Implements:`` tags agree, and the map's claims hold.

The convention (docs/paper_map.md, "How to find an equation"): the one implementation of a paper
item has a docstring line ``Implements: (13), (14)`` -- items separated by ", ", each equation a
single ``(N)``, then ``Remark N`` / ``Theorem 1``. What is checked here:

* every ``Implements:`` line follows that grammar and names each item at most once in the package;
* the map lists every item of the paper once ((1)-(40), Remarks 1-6, Theorem 1) and its
  implementation column is exactly the tagged function (``module:qualname``), or "—" and no tag;
* a plain ``grep "Implements:.*(N)"`` over the package finds exactly one line for each tagged item
  (what a newcomer types);
* every test the map names exists (file and ``def``);
* the run-path column is what a traced run calls: the default ``run`` (sampled), the same in
  continuous mode and a backstepping run on the rigid body, each traced with ``sys.setprofile``
  (which sees every Python function called, and whether ``orchestrate/results/`` -- the summary and
  the plots -- is on the stack): ``control`` items are called in the default run outside the results
  layer, ``record`` items only from it, ``control (continuous)`` in the continuous run (not the
  sampled one), ``control (backstepping)`` in the backstepping one, and ``no`` items in none of them. That is the check that (9) and (37), once described as on
  the run path, are what the map says now.
"""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "orchestrate"
MAP = ROOT / "docs" / "paper_map.md"

ITEM = r"(?:\((?:[1-9]|[1-3][0-9]|40)\)|Remark [1-6]|Theorem 1)"
TAG_LINE = re.compile(r"^\s*Implements:\s*(.*?)\s*$")
TAG_GRAMMAR = re.compile(rf"^{ITEM}(?:, {ITEM})*$")
PAPER_ITEMS = [f"({n})" for n in range(1, 41)] + [f"Remark {n}" for n in range(1, 7)] + ["Theorem 1"]
RUN_PATHS = {"control", "control (continuous)", "control (backstepping)", "record", "plant", "no", "—"}


def _module_name(path: Path, root: Path) -> str:
    rel = path.relative_to(root.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def code_tags(root: Path = PACKAGE) -> tuple[dict[str, list[str]], list[str]]:
    """item -> the ``module:qualname`` whose docstring names it; and the malformed tag lines."""
    found: dict[str, list[str]] = {}
    bad: list[str] = []
    for path in sorted(root.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        module = _module_name(path, root)

        def visit(node: ast.AST, prefix: str) -> None:
            for child in ast.iter_child_nodes(node):
                if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                    qual = f"{prefix}{child.name}"
                    doc = ast.get_docstring(child, clean=False) or ""
                    for line in doc.splitlines():
                        m = TAG_LINE.match(line)
                        if m is None:
                            continue
                        if not TAG_GRAMMAR.match(m.group(1)):
                            bad.append(f"{module}:{qual}: {line.strip()!r}")
                            continue
                        for item in m.group(1).split(", "):
                            found.setdefault(item, []).append(f"{module}:{qual}")
                    visit(child, qual + ".")

        doc = ast.get_docstring(tree, clean=False) or ""
        if any(TAG_LINE.match(line) for line in doc.splitlines()):
            bad.append(f"{module}: an Implements: line in a module docstring (tag the function instead)")
        visit(tree, "")
    return found, bad


def map_rows(text: str | None = None) -> list[dict[str, str]]:
    """The rows of the map's table: item(s), implementation, run path, test."""
    text = MAP.read_text(encoding="utf-8") if text is None else text
    section = text.split("## The map", 1)[1].split("\n## ", 1)[0]
    rows = []
    for line in section.splitlines():
        if not line.startswith("| ") or line.startswith("| item ") or line.startswith("|---"):
            continue
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]]
        if len(cells) != 5:
            raise AssertionError(f"map row with {len(cells)} cells, not 5: {line!r}")
        impl = re.match(r"^`([a-zA-Z0-9_.]+:[A-Za-z0-9_.]+)`", cells[2])
        modelica = re.match(r"^`(WMR\.[A-Za-z0-9_.]+)` \(`(modelica/[^`]+\.mo)`\)", cells[2])
        rows.append({"items": cells[0], "impl": impl.group(1) if impl else "",
                     "modelica": modelica.groups() if modelica else None,
                     "dash": cells[2].startswith("—"), "run": cells[3], "test": cells[4].strip("`")})
    return rows


def _items(rows: list[dict[str, str]]) -> dict[str, dict[str, str]]:
    out: dict[str, dict[str, str]] = {}
    for row in rows:
        for item in row["items"].split(", "):
            assert item not in out, f"{item} is in two rows of the map"
            out[item] = row
    return out


def test_tag_lines_follow_the_grammar_and_name_one_implementation_each():
    found, bad = code_tags()
    assert not bad, "malformed Implements: lines (items ', '-separated, one (N) each, no ranges):\n" + "\n".join(bad)
    twice = {item: where for item, where in found.items() if len(where) > 1}
    assert not twice, f"items with more than one implementation: {twice}"
    assert len(found) >= 20   # the tags are there at all (a parser that finds nothing would pass the rest)


def test_the_map_lists_every_item_of_the_paper_once():
    rows = map_rows()
    items = _items(rows)
    assert sorted(items, key=PAPER_ITEMS.index) == PAPER_ITEMS
    for row in rows:
        assert row["run"] in RUN_PATHS, row
        assert bool(row["impl"]) + bool(row["modelica"]) + row["dash"] == 1, row
        assert (row["run"] == "—") == row["dash"], f"a row without implementation has no run path: {row}"


def test_the_map_and_the_tags_agree():
    found, _ = code_tags()
    items = _items(map_rows())
    for item, row in items.items():
        tagged = found.get(item, [])
        if row["impl"]:
            assert tagged == [row["impl"]], f"{item}: the map says {row['impl']}, the code tags {tagged}"
        else:
            assert tagged == [], f"{item}: the map names no Python implementation, the code tags {tagged}"
    assert set(found) <= set(items)


def test_each_tagged_item_is_one_grep_away():
    found, _ = code_tags()
    for item in found:
        pattern = "Implements:.*" + re.escape(item)
        out = subprocess.run(["grep", "-rnE", "--include=*.py", pattern, str(PACKAGE)],
                             capture_output=True, text=True)
        hits = [h for h in out.stdout.splitlines() if h]
        assert len(hits) == 1, f"grep {pattern!r}: {hits}"


def test_modelica_implementations_exist():
    for row in map_rows():
        if row["modelica"]:
            name, path = row["modelica"]
            source = (ROOT / path).read_text(encoding="utf-8")
            assert re.search(rf"\bmodel {re.escape(name.rsplit('.', 1)[1])}\b", source), row


def test_every_named_test_exists():
    for row in map_rows():
        file, _, name = row["test"].partition("::")
        path = ROOT / file
        assert path.is_file(), row
        assert re.search(rf"^def {re.escape(name)}\(", path.read_text(encoding="utf-8"), re.M), row


def test_the_checker_rejects_what_breaks_the_convention(tmp_path):
    """The parser itself: ranges, two implementations and module-level tags are reported."""
    pkg = tmp_path / "orchestrate"
    pkg.mkdir()
    (pkg / "a.py").write_text('def f():\n    """x.\n\n    Implements: (13)-(14)\n    """\n'
                              'def g():\n    """y.\n\n    Implements: (5), (6)\n    """\n'
                              'class C:\n    def h(self):\n        """z.\n\n        Implements: (5)\n        """\n')
    (pkg / "b.py").write_text('"""Implements: (7)"""\n')
    found, bad = code_tags(pkg)
    assert found["(5)"] == ["orchestrate.a:g", "orchestrate.a:C.h"]
    assert any("(13)-(14)" in b for b in bad) and any("module docstring" in b for b in bad)
    with pytest.raises(AssertionError, match="cells"):
        map_rows("## The map\n| (1) | two | cells |\n")


# --------------------------------------------------------------------------------------------------
# The run-path column against traced runs
# --------------------------------------------------------------------------------------------------
_TRACE = r"""
import json, sys
from orchestrate.scenario.run import run_scenario
from orchestrate.scenario.scenario import default_scenario

called = set()
def prof(frame, event, arg):
    if event == "call":
        code = frame.f_code
        via_results = False
        if "/orchestrate/controllers/" in code.co_filename or "/orchestrate/studies/" in code.co_filename:
            f = frame.f_back
            while f is not None and not via_results:
                via_results = "/orchestrate/results/" in f.f_code.co_filename
                f = f.f_back
        called.add((code.co_filename, code.co_qualname, via_results))
sc = default_scenario()
sc = OVERRIDES
sc = sc.with_overrides(out=sys.argv[1])
sys.setprofile(prof)
try:
    run_scenario(sc, plots=False, progress=False)
finally:
    sys.setprofile(None)
json.dump(sorted(called), sys.stdout)
"""


def _traced(tmp_path: Path, name: str, overrides: str) -> set[tuple[str, str, bool]]:
    script = _TRACE.replace("OVERRIDES", overrides)
    out = subprocess.run([sys.executable, "-c", script, str(tmp_path / name)], capture_output=True, text=True,
                         cwd=ROOT, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    import json
    return {(f, q, r) for f, q, r in json.loads(out.stdout)}


def _called(trace: set[tuple[str, str, bool]], impl: str, *, outside_results: bool = False) -> bool:
    """Whether the run called ``impl`` (a method of it, for a class); with ``outside_results``, at least
    once with no frame of ``orchestrate/results/`` (the summary, the plots) on the stack."""
    module, qual = impl.split(":")
    file = str(ROOT / (module.replace(".", "/") + ".py"))
    return any(f == file and (q == qual or q.startswith(qual + ".")) and not (outside_results and r)
               for f, q, r in trace)


@pytest.mark.slow
def test_the_run_path_column_is_what_a_traced_run_calls(tmp_path, built_fmus):
    # stop times kept short: the question is which functions run, not what they give
    default = _traced(tmp_path, "default", "sc.with_overrides(stop_time=1.0, loop='python')")
    continuous = _traced(tmp_path, "continuous", "sc.with_overrides(stop_time=1.0, mode='continuous')")
    backstepping = _traced(tmp_path, "backstepping", "sc.with_overrides(stop_time=0.2, step=0.001, "
                           f"plant={str(built_fmus['RigidBody']['ME3'])!r}, controller={{'type': 'backstepping'}})")
    runs = {"control": default, "record": default, "control (continuous)": continuous,
            "control (backstepping)": backstepping}
    for row in map_rows():
        if not row["impl"]:
            continue
        impl, run = row["impl"], row["run"]
        if run in runs:
            assert _called(runs[run], impl), f"{row['items']}: the map says {run!r}, but the run never calls {impl}"
        if run.startswith("control"):
            assert _called(runs[run], impl, outside_results=True), (
                f"{row['items']}: the map says {run!r}, but only the summary or the plots call {impl}: say 'record'")
        if run == "record":
            assert not _called(default, impl, outside_results=True), (
                f"{row['items']}: the map says 'record', but the run calls {impl} outside the summary and plots")
        if run == "no":
            for label, trace in (("default", default), ("continuous", continuous), ("backstepping", backstepping)):
                assert not _called(trace, impl), f"{row['items']}: the map says 'no', but the {label} run calls {impl}"
        if run == "control (continuous)":
            assert not _called(default, impl), f"{row['items']}: called in the sampled run too: say 'control'"
