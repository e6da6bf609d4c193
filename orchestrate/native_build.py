"""Compile small C sources with gcc at first use and load them: the project's compiled kernels.

    files = {name: read_c_source("orchestrate.controllers.dixon", name)
             for name in ("dixon_kernel.h", "dixon_kernel.c", "dixon_extension.c")}
    extra, tag = python_extension_flags()
    path = library_path(files, "dixon_kernel_extension", extra=extra, tag=tag,
                        what="the compiled Dixon controller")
    module = load_extension("_wmr_dixon_kernel", path, what="the compiled Dixon controller")

The C sources are real files shipped as package data, in a ``c/`` folder next to the module that
uses them (``orchestrate/controllers/dixon/c/``, ``orchestrate/cosim/c/``), read with
:mod:`importlib.resources` (:func:`read_c_source`). A library is compiled from ``{file name: text}``:
the files are written into one temporary folder (so ``#include "x.h"`` finds the headers beside
them) and every ``.c`` file is a translation unit, with ``gcc -O2 -shared -fPIC -ffp-contract=off
-fno-fast-math -Wall`` (no fused multiply-add, so C reproduces the Python arithmetic bit for bit;
``tests/architecture/test_c_sources.py`` keeps the files free of ``-Wall -Wextra`` warnings) into
``$XDG_CACHE_HOME/wmr-cosim`` (default ``~/.cache/wmr-cosim``), the file name keyed by a hash of the
file names and texts, the flags, the platform and (extensions) the interpreter's version and ABI and the NumPy version (not the
interpreter's path: no rebuild for the same interpreter started as ``python`` or ``python3``);
written as a temporary file and renamed atomically, so concurrent builders never see half a file. If
that folder cannot be created or written: ``<tempdir>/wmr-cosim-<uid>``, then a fresh temporary
folder. Errors are one line (:class:`NativeBuildError`, or the subclass the caller passes) naming
gcc or the folder.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.machinery
import importlib.resources
import importlib.util
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path
from types import ModuleType
from typing import Mapping

import numpy as np
from orchestrate.errors import WmrCosimError, first_line

__all__ = ["NativeBuildError", "NativeSourceError", "CFLAGS", "read_c_source", "python_include",
           "python_extension_flags", "library_path", "load_extension"]

CFLAGS = ("-O2", "-shared", "-fPIC", "-ffp-contract=off", "-fno-fast-math", "-Wall")


class NativeBuildError(WmrCosimError, RuntimeError):
    """A C kernel could not be compiled or loaded (no gcc, compiler error, unloadable library)."""


class NativeSourceError(WmrCosimError, ValueError):
    """The sources given to :func:`library_path` are not plain ``.c``/``.h`` file names with a ``.c`` file."""


def read_c_source(package: str, name: str) -> str:
    """Text of the C file ``name`` in the ``c/`` folder of ``package`` (package data).

    Parameters
    ----------
    package : str
        Dotted name of the package holding the file, e.g. ``"orchestrate.controllers.dixon"``.
    name : str
        File name in the package's ``c/`` folder, e.g. ``"dixon_kernel.c"``.

    Returns
    -------
    str
        The file's text, read with :mod:`importlib.resources`.
    """
    return importlib.resources.files(package).joinpath("c").joinpath(name).read_text(encoding="utf-8")


@functools.lru_cache(maxsize=1)
def python_include() -> str | None:
    """The folder holding ``Python.h``, or None when the development headers are missing (cached:
    ``sysconfig.get_paths()`` costs ~0.14 ms, paid per ``simulate`` call otherwise)."""
    inc = sysconfig.get_paths().get("include")
    return inc if inc and os.path.isfile(os.path.join(inc, "Python.h")) else None


def python_extension_flags() -> tuple[tuple[str, ...], str]:
    """``(gcc include arguments, cache tag)`` of a CPython extension using the NumPy C API.

    The tag names the interpreter by what the binary depends on -- its version and build, the
    extension ABI suffix, the NumPy version -- not by the path it was started from, so
    ``.venv/bin/python``, ``.venv/bin/python3`` and the interpreter they link to share one build.
    """
    tag = "\0".join((sys.version, sysconfig.get_config_var("EXT_SUFFIX") or "", np.__version__))
    return (f"-I{python_include()}", f"-I{np.get_include()}"), tag


def _as_files(source: str | Mapping[str, str], stem: str) -> dict[str, str]:
    """``{file name: text}`` of a library: ``source`` itself, or one translation unit ``<stem>.c``."""
    files = {f"{stem}.c": source} if isinstance(source, str) else dict(source)
    for file_name in files:
        if os.path.basename(file_name) != file_name or not file_name.endswith((".c", ".h")):
            raise NativeSourceError(f"C source names are plain .c/.h file names, got {file_name!r}")
    if not any(file_name.endswith(".c") for file_name in files):
        raise NativeSourceError(f"no .c file among the sources of {stem}: {sorted(files)}")
    return files


def _file_name(files: Mapping[str, str], stem: str, extra: tuple[str, ...], tag: str) -> str:
    machine = os.uname().machine if hasattr(os, "uname") else ""
    texts = "\0".join(f"{file_name}\0{files[file_name]}" for file_name in sorted(files))
    key = "\0".join((texts, " ".join(CFLAGS + tuple(extra)), sys.platform, machine, tag))
    return f"{stem}_{hashlib.sha256(key.encode()).hexdigest()[:16]}.so"


def _cache_dirs() -> list[Path]:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    uid = os.getuid() if hasattr(os, "getuid") else "user"
    return [Path(base) / "wmr-cosim", Path(tempfile.gettempdir()) / f"wmr-cosim-{uid}"]


def _compile_into(folder: Path, files: Mapping[str, str], name: str, extra: tuple[str, ...], what: str,
                  error: type[NativeBuildError]) -> Path:
    """Compile into ``folder`` (temporary folder + atomic rename); OSError if the folder is unusable."""
    folder.mkdir(parents=True, exist_ok=True)
    target = folder / name
    if target.is_file():
        return target
    gcc = shutil.which("gcc")
    if gcc is None:
        raise error(f"cannot build {what}: gcc not found on PATH (install gcc, or use the pure-Python path)")
    work = Path(tempfile.mkdtemp(prefix=".wmr-", dir=folder))  # OSError if not writable
    tmp_so = work / name
    try:
        for file_name, text in files.items():
            (work / file_name).write_text(text, encoding="utf-8")
        units = [str(work / file_name) for file_name in files if file_name.endswith(".c")]
        proc = subprocess.run([gcc, *CFLAGS, *extra, "-o", str(tmp_so), *units, "-lm"], capture_output=True, text=True)
        if proc.returncode != 0:
            lines = proc.stderr.strip().splitlines()
            first = next((ln for ln in lines if "error" in ln), lines[0] if lines else f"exit code {proc.returncode}")
            raise error(f"cannot build {what}: gcc failed: {first}")
        os.replace(tmp_so, target)  # atomic: concurrent builders each rename a complete file
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return target


def library_path(source: str | Mapping[str, str], stem: str, *, extra: tuple[str, ...] = (), tag: str = "",
                 what: str = "a compiled kernel", error: type[NativeBuildError] = NativeBuildError) -> Path:
    """Path of the shared library compiled from ``source`` (compiled now unless cached).

    ``source`` is ``{file name: text}`` (plain ``.c``/``.h`` names, e.g. from :func:`read_c_source`:
    every ``.c`` file is compiled and linked, the headers are found beside them) or the text of a
    single translation unit. ``stem`` starts the file name; ``extra`` are further gcc arguments
    (include folders); ``tag`` keys the cache on anything else the binary depends on; ``what`` names
    the kernel in errors.
    """
    files = _as_files(source, stem)
    name = _file_name(files, stem, extra, tag)
    errors = []
    for folder in _cache_dirs():
        try:
            return _compile_into(folder, files, name, extra, what, error)
        except OSError as exc:  # folder not writable (or not creatable): try the next one
            errors.append(f"{folder}: {exc.strerror or exc}")
    try:  # last resort: a private temporary folder
        return _compile_into(Path(tempfile.mkdtemp(prefix="wmr-cosim-")), files, name, extra, what, error)
    except OSError as exc:
        errors.append(str(exc))
    raise error(f"cannot build {what}: no writable folder for gcc's output (" + "; ".join(errors) + ")")


def load_extension(module_name: str, path: Path, *, what: str = "a compiled kernel",
                   error: type[NativeBuildError] = NativeBuildError) -> ModuleType:
    """Import the CPython extension module ``module_name`` from the file ``path``."""
    try:
        loader = importlib.machinery.ExtensionFileLoader(module_name, str(path))
        spec = importlib.util.spec_from_file_location(module_name, str(path), loader=loader)
        module = importlib.util.module_from_spec(spec)
        loader.exec_module(module)
    except (OSError, ImportError) as exc:
        raise error(f"cannot load {what} {path}: {first_line(exc)}") from None
    return module
