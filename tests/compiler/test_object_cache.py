"""The object cache of :func:`~orchestrate.compiler.fmu_package.compile_shared_library` is keyed by content,
not by file name: a source, or a header it includes, edited under the same name is compiled again and the
new object linked; the same text is reused; other flags are another object. The four FMUs of a model
compile its CasADi code once (all with hidden visibility) and export the FMI functions only.

Reference: the C the test writes -- the library is loaded with ctypes and its function returns the number
the edited text says (``gcc`` and the C compiler's semantics, not the project's), and the cache folder's
objects are counted.
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess
import zipfile
from pathlib import Path

import pytest

from fmu_testing import build_variants
from orchestrate.compiler.fmu_package import compile_shared_library
from orchestrate.studies.compiler_compare import PROJECT_LIBRARY

SOURCE = '#include "k.h"\nint value(void) { return OFFSET + %d; }\n'


def _build(tmp: Path, cache: Path, tag: str, header: str, source: str, optimise: str = "-O2") -> int:
    """Write ``src/k.h`` and ``src/k.c`` (always the same names), build ``lib<tag>.so`` through the cache and
    return what its ``value()`` gives."""
    src = tmp / "src"
    src.mkdir(exist_ok=True)
    (src / "k.h").write_text(header)
    (src / "k.c").write_text(source)
    lib = compile_shared_library([src / "k.c"], tmp / f"lib{tag}.so", optimise=optimise, include_dirs=[src],
                                 model="cache", object_cache=cache)
    return ctypes.CDLL(str(lib)).value()      # a new path each build: dlopen would hand back a loaded one


def _objects(cache: Path) -> list[Path]:
    return sorted(cache.glob("*.o"))


def test_an_edited_source_or_header_under_the_same_name_is_compiled_again(tmp_path):
    cache = tmp_path / "objects"
    assert _build(tmp_path, cache, "a", "#define OFFSET 10\n", SOURCE % 1) == 11
    assert len(_objects(cache)) == 1
    assert _build(tmp_path, cache, "b", "#define OFFSET 10\n", SOURCE % 2) == 12     # the .c edited
    assert len(_objects(cache)) == 2
    assert _build(tmp_path, cache, "c", "#define OFFSET 20\n", SOURCE % 2) == 22     # the header edited
    assert len(_objects(cache)) == 3
    first = _objects(cache)
    assert _build(tmp_path, cache, "d", "#define OFFSET 10\n", SOURCE % 1) == 11     # the first text again
    assert _objects(cache) == first                                                  # its object reused


def test_other_compiler_flags_are_another_object(tmp_path):
    """``-fno-inline`` changes no line of the preprocessed text (its macro ``__NO_INLINE__`` is not used):
    only the flags in the key tell the two objects apart."""
    cache = tmp_path / "objects"
    assert _build(tmp_path, cache, "a", "#define OFFSET 0\n", SOURCE % 3) == 3
    assert _build(tmp_path, cache, "b", "#define OFFSET 0\n", SOURCE % 3, optimise="-O2 -fno-inline") == 3
    assert len(_objects(cache)) == 2


def _exported(fmu: Path, where: Path) -> set[str]:
    """The functions the FMU's shared library exports, by binutils' ``nm -D`` (not the project's reading)."""
    with zipfile.ZipFile(fmu) as z:
        so = next(n for n in z.namelist() if n.endswith(".so"))
        lib = Path(z.extract(so, where / fmu.stem))
    out = subprocess.run(["nm", "-D", "--defined-only", str(lib)], capture_output=True, text=True, check=True).stdout
    return {line.split()[-1] for line in out.splitlines() if line.strip()}


@pytest.mark.skipif(shutil.which("nm") is None, reason="binutils' nm reads the exports")
def test_a_models_four_fmus_compile_its_model_code_once_and_export_only_fmi_functions(tmp_path):
    """One object for the CasADi model code, one for the ME3 wrapper, one for each of the three layers
    (ME2, CS3, CS2): five. Compiled with other flags for some variant (visibility), the model code
    would be two objects and the ME3/CS3 libraries would export CasADi's functions too."""
    cache = tmp_path / "objects"
    fmus = build_variants(PROJECT_LIBRARY.parent, "WMR.Plants.Kinematic", tmp_path,
                          object_cache=cache)
    assert len(_objects(cache)) == 5
    for variant, fmu in fmus.items():
        names = _exported(fmu, tmp_path / "x")
        prefix = "fmi3" if variant.endswith("3") else "fmi2"
        assert names and all(n.startswith(prefix) for n in names), (variant, sorted(names - {n for n in names
                                                                                   if n.startswith(prefix)}))
        assert {f"{prefix}Instantiate" if prefix == "fmi2" else "fmi3InstantiateModelExchange",
                f"{prefix}GetVersion"} <= names, variant
