"""Compile small C sources with gcc at first use and load them: the project's compiled kernels.

    path = library_path(source, "dixon_kernel_extension", extra=python_extension_flags(),
                        what="the compiled Dixon controller")
    module = load_extension("_wmr_dixon_kernel", path, what="the compiled Dixon controller")

The library is compiled with ``gcc -O2 -shared -fPIC -ffp-contract=off -fno-fast-math`` (no fused
multiply-add, so C reproduces the Python arithmetic bit for bit) into ``$XDG_CACHE_HOME/wmr-cosim``
(default ``~/.cache/wmr-cosim``), the file name keyed by a hash of the source, the flags, the
platform and (extensions) the interpreter and NumPy version; written as a temporary file and renamed
atomically, so concurrent builders never see half a file. If that folder cannot be created or
written: ``<tempdir>/wmr-cosim-<uid>``, then a fresh temporary folder. Errors are one line
(:class:`NativeBuildError`, or the subclass the caller passes) naming gcc or the folder.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.machinery
import importlib.util
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path
from types import ModuleType

import numpy as np
from orchestrate.errors import first_line

__all__ = ["NativeBuildError", "CFLAGS", "python_include", "python_extension_flags", "library_path",
           "load_extension"]

CFLAGS = ("-O2", "-shared", "-fPIC", "-ffp-contract=off", "-fno-fast-math")


class NativeBuildError(RuntimeError):
    """A C kernel could not be compiled or loaded (no gcc, compiler error, unloadable library)."""


@functools.lru_cache(maxsize=1)
def python_include() -> str | None:
    """The folder holding ``Python.h``, or None when the development headers are missing (cached:
    ``sysconfig.get_paths()`` costs ~0.14 ms, paid per ``simulate`` call otherwise)."""
    inc = sysconfig.get_paths().get("include")
    return inc if inc and os.path.isfile(os.path.join(inc, "Python.h")) else None


def python_extension_flags() -> tuple[tuple[str, ...], str]:
    """``(gcc include arguments, cache tag)`` of a CPython extension using the NumPy C API."""
    tag = "\0".join((sys.version, sysconfig.get_config_var("EXT_SUFFIX") or "", sys.executable, np.__version__))
    return (f"-I{python_include()}", f"-I{np.get_include()}"), tag


def _file_name(source: str, stem: str, extra: tuple[str, ...], tag: str) -> str:
    machine = os.uname().machine if hasattr(os, "uname") else ""
    key = "\0".join((source, " ".join(CFLAGS + tuple(extra)), sys.platform, machine, tag))
    return f"{stem}_{hashlib.sha256(key.encode()).hexdigest()[:16]}.so"


def _cache_dirs() -> list[Path]:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    uid = os.getuid() if hasattr(os, "getuid") else "user"
    return [Path(base) / "wmr-cosim", Path(tempfile.gettempdir()) / f"wmr-cosim-{uid}"]


def _compile_into(folder: Path, source: str, name: str, extra: tuple[str, ...], what: str,
                  error: type[NativeBuildError]) -> Path:
    """Compile into ``folder`` (temporary file + atomic rename); OSError if the folder is unusable."""
    folder.mkdir(parents=True, exist_ok=True)
    target = folder / name
    if target.is_file():
        return target
    gcc = shutil.which("gcc")
    if gcc is None:
        raise error(f"cannot build {what}: gcc not found on PATH (install gcc, or use the pure-Python path)")
    fd, tmp_c = tempfile.mkstemp(prefix=".wmr-", suffix=".c", dir=folder)  # OSError if not writable
    tmp_so = tmp_c[:-2] + ".so"
    try:
        with os.fdopen(fd, "w") as f:
            f.write(source)
        proc = subprocess.run([gcc, *CFLAGS, *extra, "-o", tmp_so, tmp_c, "-lm"], capture_output=True, text=True)
        if proc.returncode != 0:
            lines = proc.stderr.strip().splitlines()
            first = next((ln for ln in lines if "error" in ln), lines[0] if lines else f"exit code {proc.returncode}")
            raise error(f"cannot build {what}: gcc failed: {first}")
        os.replace(tmp_so, target)  # atomic: concurrent builders each rename a complete file
    finally:
        for leftover in (tmp_c, tmp_so):
            try:
                os.unlink(leftover)
            except FileNotFoundError:
                pass
    return target


def library_path(source: str, stem: str, *, extra: tuple[str, ...] = (), tag: str = "",
                 what: str = "a compiled kernel", error: type[NativeBuildError] = NativeBuildError) -> Path:
    """Path of the shared library compiled from ``source`` (compiled now unless cached).

    ``stem`` starts the file name; ``extra`` are further gcc arguments (include folders); ``tag``
    keys the cache on anything else the binary depends on; ``what`` names the kernel in errors.
    """
    name = _file_name(source, stem, extra, tag)
    errors = []
    for folder in _cache_dirs():
        try:
            return _compile_into(folder, source, name, extra, what, error)
        except OSError as exc:  # folder not writable (or not creatable): try the next one
            errors.append(f"{folder}: {exc.strerror or exc}")
    try:  # last resort: a private temporary folder
        return _compile_into(Path(tempfile.mkdtemp(prefix="wmr-cosim-")), source, name, extra, what, error)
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
