"""The project's C sources: real files, shipped as package data, free of compiler warnings.

Every ``.c``/``.h`` file in a ``c/`` folder of the package (the Dixon kernel, the native master
loop, the FMU layers) and of ``benchmarks/c/`` compiles on its own with ``gcc -Wall -Wextra
-Werror -fsyntax-only``; the FMU layers as built into the FMUs (generated head + CasADi's wrapper +
layer) with ``-Wall -Werror``. The files are listed in ``pyproject.toml``'s package data, and the
FMU build's content hash and the kernel cache key change when one of them does.
"""

from __future__ import annotations

import ast
import ctypes
import fnmatch
import shutil
import subprocess
import tomllib
import zipfile
from pathlib import Path

import numpy as np
import pytest

import orchestrate
from orchestrate import native_build
from orchestrate.compiler import pipeline
from orchestrate.compiler.cosim_wrap import EVENT_HEADERS, LAYERS
from orchestrate.compiler.fmu_writer import fmi_headers_dir
from orchestrate.controllers.dixon.compiled import kernel_sources

REPO = Path(__file__).resolve().parents[2]
PACKAGE = Path(orchestrate.__file__).resolve().parent
C_FILES = sorted(p for p in PACKAGE.glob("**/c/*") if p.suffix in (".c", ".h"))
BENCH_C_FILES = sorted((REPO / "benchmarks" / "c").glob("*.[ch]"))
DIXON_C = PACKAGE / "controllers" / "dixon" / "c"
STRICT = ("-Wall", "-Wextra", "-Werror", "-fsyntax-only")

needs_gcc = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc not on PATH")


def _rel(path: Path) -> str:
    return str(path.relative_to(REPO))


def _include_flags(path: Path) -> list[str]:
    """``-I`` folders a C file needs: its own, the Dixon kernel's, the FMI headers, Python.h, NumPy."""
    folders = [path.parent, DIXON_C, fmi_headers_dir()]
    if native_build.python_include() is not None:
        folders += [Path(native_build.python_include()), Path(np.get_include())]
    return [f"-I{f}" for f in folders]


def _gcc(args: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run(["gcc", *args], capture_output=True, text=True, timeout=120)


def _needs_python_h(path: Path) -> bool:
    return "#include <Python.h>" in path.read_text()


def test_the_c_files_exist():
    names = {p.name for p in C_FILES}
    assert {"dixon_kernel.h", "dixon_kernel.c", "dixon_extension.c", "native_loop.c", "wmr_standalone.h",
            "wmr_dopri5.h", "wmr_dopri5_events.h", "wmr_cs_memory.h", "wmr_fmi2_common.h", "cs3_layer.c",
            "cs2_layer.c", "me2_layer.c"} <= names
    for layer, headers in LAYERS.items():
        assert {layer, *headers} <= names


@needs_gcc
@pytest.mark.parametrize("path", C_FILES + BENCH_C_FILES, ids=_rel)
def test_compiles_on_its_own_without_warnings(path):
    if _needs_python_h(path) and native_build.python_include() is None:
        pytest.skip("Python.h not found (Python development headers)")
    language = ["-x", "c"] if path.suffix == ".h" else []
    run = _gcc([*STRICT, "-std=gnu99", *_include_flags(path), *language, str(path)])
    assert run.returncode == 0, run.stderr


@needs_gcc
def test_the_me2_layer_without_directional_derivatives_is_warning_free():
    path = PACKAGE / "compiler" / "c" / "me2_layer.c"
    run = _gcc([*STRICT, "-DWMR_DIRECTIONAL=0", *_include_flags(path), str(path)])
    assert run.returncode == 0, run.stderr


@needs_gcc
def test_a_warning_fails_the_check(tmp_path):
    """The check can fail: an unused variable in a copy of the kernel is an error under -Werror."""
    for name, text in kernel_sources().items():
        (tmp_path / name).write_text(text)
    kernel = tmp_path / "dixon_kernel.c"
    kernel.write_text(kernel.read_text().replace("    int status = 0;\n", "    int status = 0, unused;\n", 1))
    run = _gcc([*STRICT, *_include_flags(kernel), str(kernel)])
    assert run.returncode != 0 and "unused" in run.stderr


@needs_gcc
@pytest.mark.parametrize("plant", ["Kinematic", "MotorDrivenFriction"])      # without and with events
@pytest.mark.parametrize("variant, layer", [("CS3", "cs3"), ("CS2", "cs2"), ("ME2", "me2")])
def test_the_fmu_sources_as_built_are_warning_free(built_fmus, tmp_path, plant, variant, layer):
    """The layer in its FMU translation unit (generated head + patched CasADi wrapper + layer), from
    the FMU's ``sources/``: ``-Wall`` clean (CasADi's code is too), and the shipped headers suffice."""
    with zipfile.ZipFile(built_fmus[plant][variant]) as archive:
        names = [n for n in archive.namelist() if n.startswith("sources/")]
        archive.extractall(tmp_path, members=names)
    sources = tmp_path / "sources"
    unit = next(sources.glob(f"*_{layer}.c"))
    events = set(EVENT_HEADERS) if plant == "MotorDrivenFriction" and layer != "me2" else set()
    assert {p.name for p in sources.glob("wmr_*.h")} == set(LAYERS[f"{layer}_layer.c"]) | events
    run = _gcc(["-Wall", "-Werror", "-fsyntax-only", "-std=gnu99", f"-I{fmi_headers_dir()}", f"-I{sources}",
                str(unit)])
    assert run.returncode == 0, run.stderr


def test_every_c_file_is_package_data():
    config = tomllib.loads((REPO / "pyproject.toml").read_text())
    package_data = config["tool"]["setuptools"]["package-data"]
    assert package_data["orchestrate.scenario"] == ["data/*.toml"]
    for path in C_FILES:
        rel = path.relative_to(PACKAGE.parent)
        owner = ".".join(rel.parent.parent.parts)      # orchestrate/cosim/c/x.c -> orchestrate.cosim
        patterns = package_data.get(owner, [])
        assert any(fnmatch.fnmatch(f"c/{path.name}", pat) for pat in patterns), f"{rel} not in package-data"
        assert native_build.read_c_source(owner, path.name) == path.read_text()


def test_no_c_left_in_python_strings():
    """The C lives in .c/.h files: no Python string in the package or the benchmarks holds an #include."""
    offenders = []
    for py in [*PACKAGE.glob("**/*.py"), *(REPO / "benchmarks").glob("*.py")]:
        for node in ast.walk(ast.parse(py.read_text())):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) and "\n#include" in node.value:
                offenders.append(f"{_rel(py)}:{node.lineno}")
    assert not offenders, offenders


def test_the_fmu_build_hash_covers_the_c_layers(tmp_path, monkeypatch):
    compiler = tmp_path / "compiler"
    shutil.copytree(PACKAGE / "compiler", compiler, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(pipeline, "__file__", str(compiler / "pipeline.py"))
    before = pipeline._code_version()
    assert pipeline._code_version() == before
    for name in ("cs3_layer.c", "wmr_dopri5.h", "wmr_dopri5_events.h", "wmr_cs_memory.h"):
        path = compiler / "c" / name
        path.write_text(path.read_text() + "\n/* edited */\n")
        after = pipeline._code_version()
        assert after != before, f"editing c/{name} does not trigger a rebuild"
        before = after


@needs_gcc
def test_a_library_of_several_files_and_its_cache_key(tmp_path, monkeypatch):
    """``library_path`` compiles every .c of ``{name: text}`` with the headers beside them; a header
    edit gives another library."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    files = {"k.h": "int twice(int x);\n#define OFFSET 1\n",
             "k.c": '#include "k.h"\nint twice(int x) { return 2 * x; }\n',
             "m.c": '#include "k.h"\nint api(int x) { return twice(x) + OFFSET; }\n'}
    path = native_build.library_path(files, "two_units")
    assert ctypes.CDLL(str(path)).api(20) == 41
    assert native_build.library_path(dict(files), "two_units") == path          # cached
    edited = native_build.library_path(files | {"k.h": files["k.h"].replace("OFFSET 1", "OFFSET 2")}, "two_units")
    assert edited != path and ctypes.CDLL(str(edited)).api(20) == 42
    with pytest.raises(ValueError, match="plain"):
        native_build.library_path({"../k.c": "int x;"}, "bad")
