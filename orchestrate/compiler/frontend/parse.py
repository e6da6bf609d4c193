"""Loading and parsing the library; the declarations (descriptions and causality, which pymoca's
flattening loses)."""

from __future__ import annotations

import hashlib
import pickle
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

from ..modelica_ast import CONDITION, WHERE, ConditionalComponent, lookup, parse_modelica
from ..modelica_source import ModelicaBuildError, library_files, read_source, unescape_string
from .text import one_line


def model_source_files(modelica_dir: Path, model_name: str) -> list[Path]:
    """The ``.mo`` files of the top-level package (or class) of ``model_name``
    (:func:`~.modelica_source.library_files`).

    ``WMR.Plants.Kinematic`` -> every ``.mo`` file under ``modelica_dir/WMR/`` (or the
    single file ``modelica_dir/WMR.mo``), package files first.

    Parameters
    ----------
    modelica_dir : Path
        The folder holding the library (``WMR/`` or ``WMR.mo``).
    model_name : str
        A full class name; its first part names the library.

    Returns
    -------
    list of Path
        The library's ``.mo`` files, package files first.
    """
    return library_files(modelica_dir, model_name)


class ParseCache:
    """The files one build has parsed, so that its next model does not parse them again.

    Each model is loaded from its whole library (:func:`model_source_files`: the 42 files of ``WMR``),
    and pymoca's ANTLR parser takes about 0.6 CPU-s for them, some 90 % of loading a small model; a
    build of the ten project models parsed the same files ten times. One cache serves one build
    (``build_all`` makes it and passes it down; there is no global one). A file is parsed once per
    path and content (the SHA-256 of the text read, so a file changed between two models is parsed
    again), and every load gets a copy of its own -- a pickle made in memory at parse time (about
    0.01 s to load for the whole library) -- since the later stages change the tree they are given.
    A tree that cannot be pickled (nested too deep for it) is simply parsed each time.

    Attributes
    ----------
    parsed : int
        How many times a file was parsed (not served from the cache).
    """

    def __init__(self) -> None:
        self.parsed = 0
        self._trees: dict[tuple[str, str], bytes] = {}

    def parse(self, text: str, path: Path):
        """``parse_modelica(text, path)``, or a fresh copy of the tree it gave for the same path and text.

        Parameters
        ----------
        text : str
            The file's text, as read.
        path : Path
            The file (it is part of the key: the tree records it in each declaration's place).

        Returns
        -------
        pymoca.parser.ModelicaFile
            The parsed file, the caller's own to change.
        """
        key = (str(path), hashlib.sha256(text.encode("utf-8", "surrogatepass")).hexdigest())
        blob = self._trees.get(key)
        if blob is not None:
            return pickle.loads(blob)  # our own bytes, made in this process from our own tree
        self.parsed += 1
        modelica_file = parse_modelica(text, path)
        try:
            self._trees[key] = pickle.dumps(modelica_file, protocol=pickle.HIGHEST_PROTOCOL)
        except (RecursionError, pickle.PicklingError, TypeError, AttributeError):
            pass  # parsed again next time
        return modelica_file


def parse_library(files: list[Path], model_name: str, cache: ParseCache | None = None):
    """Parse every file (through ``cache`` when given); return the merged pymoca tree and ``{class full name: file}``."""
    from pymoca import parser

    tree, class_files, class_lines = None, {}, {}
    for path in files:
        text = read_source(path)
        try:
            modelica_file = parse_modelica(text, path) if cache is None else cache.parse(text, path)
        except RecursionError:
            raise
        except parser.ModelicaSyntaxError as exc:
            line, col = exc.args[1][1:3]
            raise ModelicaBuildError(f"{path}:{line}:{col}: syntax error (loading model "
                                     f"{model_name}): {one_line(exc.args[0])}") from None
        except Exception as exc:  # pymoca raises NotImplementedError and others
            raise ModelicaBuildError(f"{path}: cannot parse (loading model {model_name}): "
                                     f"{type(exc).__name__}: {one_line(exc)}") from None
        within = str(modelica_file.within[0]) + "." if modelica_file.within else ""
        for name, cls in modelica_file.classes.items():
            for full, node in _class_names(cls, within + name):
                if full in class_files:
                    first = class_lines[full]
                    line = _line_of(node)
                    raise ModelicaBuildError(f"{path}:{line}: class {full} is defined again (loading model "
                                             f"{model_name}); first defined at {first[0]}:{first[1]}; remove one")
                class_files[full] = path
                class_lines[full] = (path, _line_of(node))
        part = parser.file_to_tree(modelica_file)
        if tree is None:
            tree = part
        else:
            tree.extend(part)
    return tree, class_files


def _class_names(cls, full: str) -> Iterator[tuple[str, object]]:
    yield full, cls
    for name, sub in cls.classes.items():
        yield from _class_names(sub, f"{full}.{name}")


def raise_at(where: tuple | None, model_name: str, msg: str, fail) -> None:
    """Raise :class:`ModelicaBuildError` ``"file:line: model M: msg"``; ``fail(msg)`` when ``where`` is None."""
    if where is None:
        fail(msg)
    raise ModelicaBuildError(f"{where[0]}:{where[1]}: model {model_name}: {one_line(msg)}")


def _line_of(node) -> int:
    """The line a class or component is declared on (1 when the parser did not record it)."""
    return getattr(node, WHERE, (None, 1))[1]


def dependency_files(used: set[str], class_files: dict[str, Path],
                      files: list[Path]) -> list[Path]:
    """The files defining the used classes and the packages enclosing them, in load order."""
    deps = set()
    for name in used:
        parts = name.split(".")
        for k in range(1, len(parts) + 1):
            path = class_files.get(".".join(parts[:k]))
            if path is not None:
                deps.add(path)
    return [f for f in files if f in deps]


def find_class(tree, model_name: str):
    cls = tree
    for part in model_name.split("."):
        cls = cls.classes.get(part)
        if cls is None:
            return None
    return cls


@dataclass
class Declaration:
    comment: str
    prefixes: list[str]
    top_level: bool
    order: int
    where: tuple | None = None     # (file, line) of the declaration


def declarations(cls, prefix: str = "", out: dict | None = None, used: dict | None = None,
                  path: tuple = (), conditionals: list | None = None) -> dict:
    """``{flat name: Declaration}`` for every variable declared in ``cls`` and its components.

    ``used`` collects ``{full name: class}`` of the classes visited (the model's dependencies),
    ``conditionals`` the conditional components (:class:`~.modelica_ast.ConditionalComponent`,
    outer ones first). ``path`` holds the classes being expanded above ``cls``: a class met again
    on it (an enumeration's literals are components of the enumeration's own type; a class
    containing itself) is not expanded a second time, so the walk visits each declaration once.
    """
    from pymoca import ast
    from pymoca.tree import find_name

    out = {} if out is None else out
    used = {} if used is None else used
    conditionals = [] if conditionals is None else conditionals
    used[cls.full_name] = cls
    if any(c is cls for c in path):
        return out
    path = (*path, cls)
    for ext in cls.extends:
        base = lookup(find_name, cls, ext.component)
        if isinstance(base, ast.Class):
            declarations(base, prefix, out, used, path, conditionals)
    for name, sym in cls.symbols.items():
        full = prefix + name
        out.setdefault(full, Declaration(unescape_string(sym.comment or ""), list(sym.prefixes), not prefix, len(out),
                                   getattr(sym, WHERE, None)))
        condition = getattr(sym, CONDITION, None)
        if condition is not None:
            conditionals.append(ConditionalComponent(full, prefix, condition))
        if sym.type.name in ast.Class.BUILTIN:
            continue
        typ = lookup(find_name, cls, sym.type)
        if not isinstance(typ, ast.Class):
            continue
        if typ.type == "type":
            declarations(typ, full + ".", {}, used, path, [])  # record the type chain
        else:
            declarations(typ, full + ".", out, used, path, conditionals)
    return out
