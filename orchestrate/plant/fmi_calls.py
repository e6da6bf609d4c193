"""Which FMI function a Python stack is inside: how a crash or a hang inside an FMU is named.

    fmi_function_in([("/.../orchestrate/plant/adapter.py", 776, "do_step"), ...], fmi3=False)
    # -> "fmi2DoStep"

The adapter calls the per-step FMI functions through raw ctypes pointers (:data:`RAW_CALLS`, the
table it binds them from) and everything else through fmpy, whose methods are named after the FMI
functions (``fmi2EnterInitializationMode``, ...). A stack taken while the FMU runs (``faulthandler``
on a fatal signal or on request, innermost frame first) therefore ends either in an fmpy method of
that name or on the line of an adapter method that makes a raw call; the line is read back from the
adapter's source (:mod:`ast`; the modules of :data:`ADAPTER_FILES`), so nothing is recorded while the run
goes -- the hot path pays nothing.
"""

from __future__ import annotations

import ast
import functools
import re
from pathlib import Path
from typing import Iterable, Sequence

__all__ = ["RAW_CALLS", "NATIVE_CALLS", "ADAPTER_FILES", "Frame", "fmi_function_in", "parse_stack"]

#: The adapter's raw ctypes calls: attribute -> (FMI 2 function, FMI 3 function). The adapter binds
#: them from this table (``Plant._bind_hot_calls``), so the names here are the functions it calls.
RAW_CALLS: dict[str, tuple[str, str]] = {
    "_raw_set_in": ("fmi2SetReal", "fmi3SetFloat64"),
    "_raw_get_out": ("fmi2GetReal", "fmi3GetFloat64"),
    "_raw_time": ("fmi2SetTime", "fmi3SetTime"),
    "_raw_set_x": ("fmi2SetContinuousStates", "fmi3SetContinuousStates"),
    "_raw_get_dx": ("fmi2GetDerivatives", "fmi3GetContinuousStateDerivatives"),
    "_raw_get_z": ("fmi2GetEventIndicators", "fmi3GetEventIndicators"),
    "_raw_step": ("fmi2DoStep", "fmi3DoStep"),
}

#: The modules of this package whose methods make the raw calls: :class:`~orchestrate.plant.adapter.Plant`'s
#: own and its Model Exchange base (:mod:`orchestrate.plant.model_exchange`).
ADAPTER_FILES = ("adapter.py", "model_exchange.py")

#: The FMI functions of the native master loop (:mod:`orchestrate.cosim.native_loop`), by the keys of
#: ``Plant.native_handles``: key -> (FMI 2 function, FMI 3 function).
NATIVE_CALLS: dict[str, tuple[str, str]] = {
    "set_inputs": RAW_CALLS["_raw_set_in"], "get_outputs": RAW_CALLS["_raw_get_out"],
    "do_step": RAW_CALLS["_raw_step"], "set_time": RAW_CALLS["_raw_time"], "set_states": RAW_CALLS["_raw_set_x"],
    "get_derivatives": RAW_CALLS["_raw_get_dx"],
    "completed": ("fmi2CompletedIntegratorStep", "fmi3CompletedIntegratorStep"),
}

#: ``TypedValues`` (:mod:`orchestrate.plant.typed_io`) methods and the kind of FMI call each makes.
_TYPED_CALLS = {"read": "Get", "refresh": "Get", "write": "Set"}

#: ``(file, line, function)`` of one stack frame.
Frame = tuple[str, int, str]

_HERE = Path(__file__).resolve().parent
_FMI_NAME = re.compile(r"^fmi[23][A-Z]\w*$")
_FRAME_LINE = re.compile(r'^\s*File "(?P<file>.+)", line (?P<line>\d+) in (?P<func>\S+)')


def parse_stack(text: str) -> list[Frame]:
    """The frames of the last stack in ``text`` (``faulthandler``'s format, innermost first).

    Parameters
    ----------
    text : str
        What ``faulthandler`` wrote (one or more dumps, each a header line ending in
        ``(most recent call first):`` followed by ``File "...", line N in name`` lines).

    Returns
    -------
    list of (file, line, function)
        The last dump's frames, innermost first; empty when ``text`` holds none.
    """
    frames: list[Frame] = []
    for line in text.splitlines():
        if line.rstrip().endswith("(most recent call first):"):
            frames = []
            continue
        m = _FRAME_LINE.match(line)
        if m:
            frames.append((m["file"], int(m["line"]), m["func"]))
    return frames


def fmi_function_in(frames: Sequence[Frame], fmi3: bool, skip: Iterable[str] = ()) -> str | None:
    """The FMI function the innermost frames of a stack are inside, or None if they are not in one.

    Parameters
    ----------
    frames : sequence of (file, line, function)
        Innermost first (:func:`parse_stack`).
    fmi3 : bool
        The FMU is an FMI 3 one (names the raw calls' FMI 3 functions).
    skip : iterable of str
        Files whose frames are passed over (e.g. the hook that took the stack).

    Returns
    -------
    str or None
        E.g. ``"fmi2DoStep"``, ``"fmi3GetContinuousStateDerivatives"``, ``"fmi2Get<type>"`` (the
        typed getters of :mod:`~orchestrate.plant.typed_io`); None when the innermost frame that is
        not fmpy's dispatcher is neither an fmpy FMI method nor a raw call of the adapter.
    """
    skipped = {str(Path(f).resolve()) for f in skip}
    for file, line, func in frames:
        path = Path(file)
        if str(path.resolve()) in skipped:
            continue
        if "fmpy" in path.parts:
            if _FMI_NAME.match(func):
                return func
            if func == "_call":         # fmpy's dispatcher under each fmiX method
                continue
            return None
        if path.parent.resolve() == _HERE and path.name in ADAPTER_FILES:
            return _adapter_call(str(path), line, fmi3)
        if path.parent.resolve() == _HERE and path.name == "typed_io.py" and func in _TYPED_CALLS:
            return f"{'fmi3' if fmi3 else 'fmi2'}{_TYPED_CALLS[func]}<type>"
        return None
    return None


def _adapter_call(file: str, line: int, fmi3: bool) -> str | None:
    """The FMI function of the raw call on ``line`` of the adapter's source ``file``, or None."""
    attr = _raw_calls_by_line(file).get(line)
    return None if attr is None else RAW_CALLS[attr][int(fmi3)]


@functools.lru_cache(maxsize=4)
def _raw_calls_by_line(file: str) -> dict[int, str]:
    """``line -> RAW_CALLS attribute`` for every raw call in ``file``: ``self._raw_x(...)``, or
    ``f(...)`` where ``f`` was bound by ``f, args = self._raw_x`` (or ``f = self._raw_x[0]``) earlier
    in the same function."""
    tree = ast.parse(Path(file).read_text(encoding="utf-8"), file)
    found: dict[int, str] = {}
    for fn in ast.walk(tree):
        if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
            continue
        bound: list[tuple[int, str, str]] = []          # (line, local name, attribute)
        for node in ast.walk(fn):
            if isinstance(node, ast.Assign) and (attr := _raw_attribute(node.value)) is not None:
                for target in node.targets:
                    first = target.elts[0] if isinstance(target, ast.Tuple) and target.elts else target
                    if isinstance(first, ast.Name):
                        bound.append((node.lineno, first.id, attr))
        for node in ast.walk(fn):
            if not isinstance(node, ast.Call):
                continue
            attr = _raw_attribute(node.func)
            if attr is None and isinstance(node.func, ast.Name):
                earlier = [a for ln, name, a in bound if name == node.func.id and ln < node.lineno]
                attr = earlier[-1] if earlier else None
            if attr is not None:
                for ln in range(node.lineno, (node.end_lineno or node.lineno) + 1):
                    found[ln] = attr
    return found


def _raw_attribute(node: ast.AST) -> str | None:
    """``_raw_x`` for ``self._raw_x`` or ``self._raw_x[0]`` (an entry of :data:`RAW_CALLS`), else None."""
    if isinstance(node, ast.Subscript):
        node = node.value
    if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id == "self"
            and node.attr in RAW_CALLS):
        return node.attr
    return None
