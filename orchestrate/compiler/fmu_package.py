"""Compiling and packaging an FMU: the FMI headers, gcc (with an object cache), the atomic zip, validation.

Shared by :mod:`.fmu_writer` (FMI 3.0 ME) and the wrappers (:mod:`.cosim_wrap`, :mod:`.me2_wrap`);
every failure is an :class:`FMUBuildError` with a one-line message naming the model.
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import tempfile
import zipfile
from pathlib import Path

from orchestrate.errors import WmrCosimError

__all__ = ["FMUBuildError", "build_error", "fmi_headers_dir", "compile_shared_library", "atomic_write_fmu",
           "validate_fmu", "STRUCTURED_NAME", "PLATFORM_FMI3", "PLATFORM_FMI2"]

#: Binary directory of the shared library inside an FMI 3 / FMI 2 FMU (Linux x86-64 only).
PLATFORM_FMI3 = "x86_64-linux"
PLATFORM_FMI2 = "linux64"


class FMUBuildError(WmrCosimError, RuntimeError):
    """An FMU could not be built; the one-line message names the model and the cause."""


def fmi_headers_dir() -> Path:
    """Directory with the FMI 2.0 and 3.0 C headers (the copies shipped with fmpy)."""
    import fmpy

    path = Path(fmpy.__file__).resolve().parent / "c-code"
    if not (path / "fmi3Functions.h").is_file() or not (path / "fmi2Functions.h").is_file():
        raise FMUBuildError(f"FMI C headers not found in {path}")
    return path


def build_error(model: str, cause: str) -> FMUBuildError:
    """The :class:`FMUBuildError` ``"<model>: <cause>"``, the cause's whitespace folded to one line.

    Parameters
    ----------
    model : str
        The model's name.
    cause : str
        What went wrong.

    Returns
    -------
    FMUBuildError
        The error to raise.
    """
    return FMUBuildError(f"{model}: {' '.join(cause.split())}")


def compile_shared_library(sources: list[Path], output: Path, *, optimise: str, include_dirs: list[Path],
                           defines: dict[str, str] | None = None, model: str = "model",
                           object_cache: Path | None = None, hidden: bool = False) -> Path:
    """Compile C ``sources`` into the shared library ``output`` with gcc (``-Wall``: the project's C
    layers are warning-free, ``tests/architecture/test_c_sources.py``); :class:`FMUBuildError` on failure.

    Parameters
    ----------
    sources : list of Path
        The C files.
    output : Path
        The shared library to write.
    optimise : str
        gcc's optimisation flags.
    include_dirs : list of Path
        ``-I`` folders.
    defines : dict, optional
        ``-D`` macros.
    model : str
        Names the model in an error message.
    object_cache : Path, optional
        A folder of objects compiled before (one build of a model's four FMUs compiles the same
        CasADi model code four times): each source is compiled on its own, keyed by the SHA-256 of
        its preprocessed text (``gcc -E -P``: every header it includes, the macros) and the
        compiler's flags, the object reused when the key is found, then the objects are linked. The
        library's code is that of one ``gcc`` call on all the sources (gcc compiles each file on its
        own either way).
    hidden : bool
        Compile every source with ``-fvisibility=hidden``: the library exports only the functions its
        C marks for export (``FMI3_Export``/``FMI2_Export``: the FMI functions). The FMU builds pass it
        for all four variants of a model, so its CasADi code is compiled with one set of flags and
        ``object_cache`` compiles it once.

    Returns
    -------
    Path
        ``output``.
    """
    compiler = shutil.which("gcc") or shutil.which("cc")
    if compiler is None:
        raise build_error(model, "no C compiler (gcc) on PATH")
    flags = [*shlex.split(optimise), *(["-fvisibility=hidden"] if hidden else []), "-std=gnu99", "-Wall", "-fPIC"]
    flags += [f"-I{d}" for d in include_dirs]
    flags += [f"-D{k}={v}" for k, v in (defines or {}).items()]
    if object_cache is None:
        _gcc(model, [compiler, *flags, "-shared", "-o", str(output), *(str(s) for s in sources), "-lm"], output)
        return output
    object_cache.mkdir(parents=True, exist_ok=True)
    objects = [_cached_object(compiler, flags, Path(s), object_cache, model) for s in sources]
    _gcc(model, [compiler, *shlex.split(optimise), "-fPIC", "-shared", "-o", str(output), *map(str, objects), "-lm"],
         output)
    return output


def _gcc(model: str, command: list[str], output: Path) -> str:
    """Run one gcc ``command`` that writes ``output``; its standard output, or :class:`FMUBuildError`."""
    try:
        run = subprocess.run(command, capture_output=True, text=True, timeout=600)
    except subprocess.TimeoutExpired as exc:
        raise build_error(model, "gcc timed out after 600 s") from exc
    if run.returncode != 0 or (output is not None and not output.is_file()):
        lines = [line for line in run.stderr.splitlines() if line.strip()]
        first = next((line for line in lines if "error" in line.lower()), lines[0] if lines else "no output")
        raise build_error(model, f"gcc failed: {first}")
    return run.stdout


def _cached_object(compiler: str, flags: list[str], source: Path, cache: Path, model: str) -> Path:
    """The object of ``source`` compiled with ``flags``, from ``cache`` or compiled into it."""
    import hashlib

    text = _gcc(model, [compiler, *flags, "-E", "-P", str(source)], None)
    key = hashlib.sha256("\0".join([compiler, *(f for f in flags if not f.startswith("-I")), text]).encode())
    obj = cache / f"{key.hexdigest()[:32]}.o"
    if not obj.is_file():
        part = cache / f".{obj.stem}.{os.getpid()}.part.o"
        _gcc(model, [compiler, *flags, "-c", "-o", str(part), str(source)], part)
        os.replace(part, obj)
    return obj


def atomic_write_fmu(files: dict[str, Path], out_path: Path, *, validate: bool = True, model: str = "model") -> Path:
    """Zip ``{archive name: local file}`` into ``out_path`` atomically (validated first, :func:`validate_fmu`)."""
    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{out_path.stem}.", suffix=".fmu.part", dir=out_path.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as archive:
            for arcname in sorted(files, key=lambda n: (n != "modelDescription.xml", n)):
                archive.write(files[arcname], arcname)
        if validate:
            problems = validate_fmu(tmp)
            if problems:
                raise build_error(model, f"the FMU does not validate ({len(problems)} problems): {problems[0]}")
        os.chmod(tmp, 0o644)  # mkstemp made it private
        os.replace(tmp, out_path)
    finally:
        tmp.unlink(missing_ok=True)
    return out_path


# FMI 3.0 section 2.4.7.5.1 (FMI 2.0 section 2.2.9): the grammar of a "structured" variable name as
# fmpy's validation writes it for lark; it is regular, so it is this regular expression. lark reads the
# grammar's escape literals its own way: "\\" is one backslash, "\"" a quote, "\f" "\n" "\r" "\t"
# the control characters, and "\'" "\?" "\a" "\b" "\v" stay two characters (a backslash then a
# character: of these only "\'" is not already a backslash followed by a qchar).
_QCHAR = r"[_a-zA-Z0-9!#$%&()*+,\-./:;<>=?@\[\]^{}|~ \\\"\f\n\r\t]"
_QNAME = rf"'(?:{_QCHAR}|\\')+'"
_BNAME = rf"(?:[_a-zA-Z][_a-zA-Z0-9]*|{_QNAME})"
_INDICES = r"(?:\[[0-9]+(?:,[0-9]+)*\])"
_IDENTIFIER = rf"{_BNAME}{_INDICES}?(?:\.{_BNAME}{_INDICES}?)*"
STRUCTURED_NAME = re.compile(rf"(?:{_IDENTIFIER}|der\({_IDENTIFIER}(?:,[0-9]+)?\))")


def validate_fmu(path: Path) -> list[str]:
    """The problems fmpy's ``validate_fmu`` finds in the FMU ``path`` (empty: none), in linear time.

    fmpy checks every name of a ``structured`` naming convention with an Earley parser
    (lark), 2 ms a name: 2 s for a model of 500 states, once per FMU. The same grammar is checked
    here with :data:`STRUCTURED_NAME` (``tests/compiler/test_fmu_writer_me.py`` holds the two to the
    same verdicts); everything else is fmpy's own validation (schema, uniqueness, ModelStructure,
    start values, causality and variability, units) and its check of the archive's paths.
    """
    from fmpy import read_model_description
    from fmpy.model_description import ValidationError

    with zipfile.ZipFile(path) as archive:
        problems = [f'The file path "{f.orig_filename}" contains a backslash.'
                    for f in archive.filelist if "\\" in f.orig_filename]
    try:
        description = read_model_description(str(path), validate=True, validate_variable_names=False,
                                             validate_model_structure=True)
    except ValidationError as exc:
        return exc.problems
    except Exception as exc:  # fmpy's reader raises what its XML and schema libraries raise
        return [str(exc)]
    structured = description.variableNamingConvention != "flat"
    for v in description.modelVariables:
        if structured and not STRUCTURED_NAME.fullmatch(v.name):
            problems.append(f'"{v.name}" (line {v.sourceline}) is not a legal variable name for naming convention '
                            f'"structured".')
        elif not structured and any(c in v.name for c in "\r\n\t"):
            problems.append(f'Variable "{v.name}" (line {v.sourceline}) contains an illegal character (CR, LF or tab).')
    return problems
