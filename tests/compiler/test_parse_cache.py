"""``ParseCache``: a build parses each file of the library once, and what it loads is what a fresh parse loads.

The reference is the front end without the cache (``load_explicit_ode`` parsing every file with
pymoca's own parser): for every model the project builds, the model loaded through a cache that has
already served the others must be the same -- every field equal, and each CasADi function the same
function (``Function.serialize()``, CasADi's own byte form of its expression graph). Messages that
name a declaration's file and line must survive the copy, and a file changed between two loads must
be parsed again.
"""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path

import casadi as ca
import pytest

from default_odes import default_odes
from orchestrate.compiler.frontend import ModelicaBuildError, ParseCache, load_explicit_ode
from orchestrate.compiler.pipeline import DEFAULT_MODELS, build_all

MODELICA = Path(__file__).resolve().parents[2] / "modelica"


def same(a: object, b: object) -> bool:
    """Field-by-field equality, CasADi functions compared by their serialized graphs."""
    if isinstance(a, ca.Function) or isinstance(b, ca.Function):
        return isinstance(a, ca.Function) and isinstance(b, ca.Function) and a.serialize() == b.serialize()
    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        return type(a) is type(b) and all(same(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a))
    if isinstance(a, (list, tuple)):
        return type(a) is type(b) and len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, dict):
        return type(a) is type(b) and a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    return a == b


def test_same_knows_a_different_function():
    x = ca.SX.sym("x")
    assert same(ca.Function("f", [x], [2 * x]), ca.Function("f", [x], [2 * x]))
    assert not same(ca.Function("f", [x], [2 * x]), ca.Function("f", [x], [3 * x]))
    assert not same([1, 2], [1, 2, 3]) and not same({"a": 1}, {"a": 2})


def test_every_project_model_loads_through_one_cache_as_it_loads_alone(tmp_path_factory):
    """The reference: each model loaded without a cache (tests/default_odes.py); here all through one."""
    alone = default_odes(tmp_path_factory)
    cache = ParseCache()
    for short, name in DEFAULT_MODELS.items():
        cached = load_explicit_ode(MODELICA, name, cache=cache)
        assert same(cached, alone[short]), short
    n_files = len(list((MODELICA / "WMR").rglob("*.mo")))
    assert cache.parsed == n_files  # each file parsed once, for the first model; the other nine parsed none


def _library(tmp_path: Path) -> Path:
    lib = tmp_path / "Lib"
    lib.mkdir()
    (lib / "package.mo").write_text("package Lib\nend Lib;\n")
    (lib / "Gain.mo").write_text(
        "within Lib;\nmodel Gain\n  parameter Real k = 2 \"gain\";\n  input Real u;\n  output Real y;\n"
        "  Real x(start = 1);\nequation\n  der(x) = -k * x + u;\n  y = x;\nend Gain;\n")
    (lib / "Twice.mo").write_text(
        "within Lib;\nmodel Twice\n  input Real u;\n  output Real y;\n  Real x(start = 0);\n"
        "equation\n  der(x) = u;\n  y = 2 * x;\nend Twice;\n")
    return tmp_path


def test_a_file_changed_between_two_loads_is_parsed_again(tmp_path):
    root = _library(tmp_path)
    cache = ParseCache()
    first = load_explicit_ode(root, "Lib.Gain", cache=cache)
    assert cache.parsed == 3
    gain = root / "Lib" / "Gain.mo"
    gain.write_text(gain.read_text().replace("k = 2", "k = 5"))
    second = load_explicit_ode(root, "Lib.Gain", cache=cache)
    assert cache.parsed == 4  # Gain.mo again; package.mo and Twice.mo from the cache
    assert [p.start for p in first.parameters] == [2.0] and [p.start for p in second.parameters] == [5.0]
    assert same(second, load_explicit_ode(root, "Lib.Gain"))


def test_a_cached_tree_is_a_copy_the_load_may_change(tmp_path):
    """The stages change the tree they are given: two loads of one cached file must not share it."""
    root = _library(tmp_path)
    cache = ParseCache()
    one = cache.parse((root / "Lib" / "Gain.mo").read_text(), root / "Lib" / "Gain.mo")
    two = cache.parse((root / "Lib" / "Gain.mo").read_text(), root / "Lib" / "Gain.mo")
    assert one is not two and one.classes["Gain"] is not two.classes["Gain"]
    one.classes.clear()
    assert "Gain" in cache.parse((root / "Lib" / "Gain.mo").read_text(), root / "Lib" / "Gain.mo").classes


def test_a_message_naming_a_declaration_names_it_the_same_through_the_cache(tmp_path):
    root = _library(tmp_path)
    (root / "Lib" / "Bad.mo").write_text(
        "within Lib;\nmodel Bad\n  input Real u;\n  output Real y;\n  Real x(start = 0);\n  Real z;\n"
        "equation\n  der(x) = u;\n  y = x;\nend Bad;\n")
    with pytest.raises(ModelicaBuildError) as plain:
        load_explicit_ode(root, "Lib.Bad")
    cache = ParseCache()
    load_explicit_ode(root, "Lib.Gain", cache=cache)
    with pytest.raises(ModelicaBuildError) as cached:
        load_explicit_ode(root, "Lib.Bad", cache=cache)
    assert str(cached.value) == str(plain.value)
    assert "Bad.mo:" in str(plain.value)


def test_build_all_parses_the_library_once(tmp_path, monkeypatch):
    """Two models of one library built by ``build_all``: the files are parsed for the first only."""
    root = _library(tmp_path)
    counts: list[int] = []
    real = ParseCache.parse

    def counting(self, text, path):
        out = real(self, text, path)
        counts.append(self.parsed)
        return out

    monkeypatch.setattr(ParseCache, "parse", counting)
    built = build_all(root, tmp_path / "fmus", {"Gain": "Lib.Gain", "Twice": "Lib.Twice"})
    assert set(built) == {"Gain", "Twice"} and all(p.is_file() for fmus in built.values() for p in fmus.values())
    assert counts[-1] == 3  # package.mo, Gain.mo, Twice.mo: once each, over both models
