"""Checks of the values a caller hands the project: one validator for numbers and one for sequences of
numbers, the strict reading of a number written as text, paths, mappings and the objects a function
expects, each failing with a one-line :class:`~orchestrate.errors.WmrCosimError`.

    step = check_number(step, "step", low=0, low_open=True)                  # a positive finite float
    pose = check_numbers(pose, "initial pose", n=3)                          # three finite floats
    n = check_number(n, "number of runs", integer=True, low=1, high=10**6)   # an int
    n = whole_steps(stop_time, step, "stop time")                            # 0.3 s of 0.1 s: 3 steps
    value = number_text("1.5e-3", "in.csv, line 4, column 'u'")              # text -> float

What is a number: an ``int`` or ``float`` (NumPy's numbers too), never a ``bool`` (``True`` is an
``int`` in Python, not a number of seconds) and never text (``"1"``, and ``"000"``, which
``tuple(float(c) for c in "000")`` turns into three zeros). A sequence of numbers is a list, a
tuple or a one-dimensional array, never a string or a mapping. Text is read as a number only by
:func:`number_text`: a decimal literal (``1``, ``-2.5``, ``1e-3``, ``inf``/``nan`` where allowed),
without Python's digit separators (``1_000``) that no CSV or TOML writer produces.

Each check raises the ``error`` class its caller passes (a :class:`WmrCosimError` subclass: the
caller's own family, e.g. ``SimulationConfigError``), by default :class:`ArgumentTypeError` for a
value of the wrong type and :class:`ArgumentValueError` for one out of range.
"""

from __future__ import annotations

import math
import numbers
import os
from pathlib import Path
from typing import Any, Iterable, Mapping

from orchestrate.errors import WmrCosimError

__all__ = ["ArgumentTypeError", "ArgumentValueError", "is_number", "check_number", "check_int", "check_numbers",
           "number_text", "check_path", "check_mapping", "check_names", "check_members", "shown",
           "step_count", "whole_steps", "WHOLE_STEPS_REL"]


class ArgumentTypeError(WmrCosimError, TypeError):
    """A value of the wrong type handed to the Python API (a string for a number, None for a plant, ...)."""


class ArgumentValueError(WmrCosimError, ValueError):
    """A value of the right type out of its range (a negative step, a NaN, a fractional count, ...)."""


def shown(value: Any, limit: int = 60) -> str:
    """``repr(value)`` cut to ``limit`` characters, for a one-line message."""
    text = repr(value).replace("\n", " ")
    return text if len(text) <= limit else text[:limit - 3] + "..."


def is_number(value: Any) -> bool:
    """``value`` is a real number: an int or a float (NumPy's too), not a bool and not text."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)   # NumPy's bool_ is no Real


def check_number(value: Any, what: str, *, low: float | None = None, high: float | None = None,
                 low_open: bool = False, high_open: bool = False, integer: bool = False,
                 error: type[WmrCosimError] | None = None) -> Any:
    """``value`` -- a finite real number -- as a float (an int with ``integer``), or a one-line error
    naming ``what``.

    Parameters
    ----------
    value : Any
        What the caller was given.
    what : str
        Its name in the message (``"step"``, ``"number of runs"``).
    low, high : float or None
        Bounds, inclusive unless ``low_open`` / ``high_open``.
    low_open, high_open : bool
        The bound ``low`` / ``high`` itself is refused (``low=0, low_open=True``: a positive number).
    integer : bool
        A whole number (an ``int``, or a float equal to one) is wanted; returned as ``int``.
    error : type or None
        The error class for both a wrong type and a value out of range; default
        :class:`ArgumentTypeError` / :class:`ArgumentValueError`.

    Returns
    -------
    float or int
        The checked value.

    Raises
    ------
    WmrCosimError
        ``<what> must be ..., got <value>``.
    """
    kind = "a whole number" if integer else "a real number"
    if not is_number(value):
        raise (error or ArgumentTypeError)(f"{what} must be {kind}, got {shown(value)}")
    v = float(value)
    if not math.isfinite(v):
        raise (error or ArgumentValueError)(f"{what} must be finite, got {shown(value)}")
    if integer and v != int(v):
        raise (error or ArgumentValueError)(f"{what} must be a whole number, got {shown(value)}")
    too_low = low is not None and (v <= low if low_open else v < low)
    too_high = high is not None and (v >= high if high_open else v > high)
    if too_low or too_high:
        lo = "" if low is None else f"{'>' if low_open else '>='} {low:g}"
        hi = "" if high is None else f"{'<' if high_open else '<='} {high:g}"
        raise (error or ArgumentValueError)(f"{what} must be {' and '.join(b for b in (lo, hi) if b)}, "
                                            f"got {shown(value)}")
    return int(value) if integer else v


def check_int(value: Any, what: str, *, low: int | None = None, high: int | None = None,
              error: type[WmrCosimError] | None = None) -> int:
    """``value`` -- an ``int`` (NumPy's too; not a bool, not a float even if whole) -- within ``[low,
    high]``, or a one-line error ``<what> must be a positive whole number, got <value>`` (``a
    non-negative whole number`` for ``low=0``, ``a whole number >= <low>`` otherwise).

    Parameters
    ----------
    value, what, error :
        As for :func:`check_number` (``what`` e.g. ``"number of runs"``).
    low, high : int or None
        Inclusive bounds.

    Returns
    -------
    int
    """
    kind = ({0: "a non-negative whole number", 1: "a positive whole number"}.get(low, f"a whole number >= {low}")
            if low is not None else "a whole number") + (f" <= {high}" if high is not None else "")
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise (error or ArgumentTypeError)(f"{what} must be {kind}, got {shown(value)}")
    v = int(value)
    if (low is not None and v < low) or (high is not None and v > high):
        raise (error or ArgumentValueError)(f"{what} must be {kind}, got {shown(value)}")
    return v


#: A span is a whole number of steps when ``n`` steps meet it within this fraction of the span (a
#: span that is one up to rounding, ``0.3 / 0.1`` = 2.9999999999999996, is one).
WHOLE_STEPS_REL = 1e-9


def step_count(span: float, step: float, what: str = "span", *,
               error: type[WmrCosimError] | None = None) -> int | None:
    """The number ``n`` of steps ``step`` that make up ``span`` (``|n step - span| <= 1e-9 span``), None
    when the span is no whole number of them; a one-line error for a span or step that is no number of
    seconds, or a span of more steps than a float counts (a subnormal step).

    Parameters
    ----------
    span : float
        A duration [s], finite and >= 0 (0 is zero steps).
    step : float
        The step [s], finite and > 0.
    what : str
        The span's name in the message (``"stop time"``, ``"sensor delay"``).
    error : type or None
        The error class (default :class:`ArgumentValueError`).

    Returns
    -------
    int or None
        ``n``, or None if ``span`` is not a whole number of steps.
    """
    check_number(step, f"the step of the {what}", low=0, low_open=True, error=error)
    check_number(span, what, low=0, error=error)
    ratio = span / step
    if not math.isfinite(ratio):    # a finite span of a subnormal step: round() would raise OverflowError
        raise (error or ArgumentValueError)(f"{what} {span:g} s is more steps h = {step:g} s than can be counted")
    n = round(ratio)
    return int(n) if abs(n * step - span) <= WHOLE_STEPS_REL * span else None


def whole_steps(span: float, step: float, what: str = "span", *,
                error: type[WmrCosimError] | None = None) -> int:
    """:func:`step_count` for a span that must be a whole number of steps (a sensor's delay, a study's
    stop time), or the one-line refusal ``<what> <span> s is not a whole number of communication
    steps h = <step> s (use a multiple of the step)``.

    Parameters
    ----------
    span, step, what, error :
        As for :func:`step_count`.

    Returns
    -------
    int
        The number of steps.
    """
    n = step_count(span, step, what, error=error)
    if n is None:
        raise (error or ArgumentValueError)(f"{what} {span:g} s is not a whole number of communication steps "
                                            f"h = {step:g} s (use a multiple of the step)")
    return n


def check_numbers(value: Any, what: str, *, n: int | None = None,
                  error: type[WmrCosimError] | None = None) -> tuple[float, ...]:
    """``value`` -- a list, tuple or one-dimensional array of finite numbers (``n`` of them, if given) -- as a
    tuple of floats; a string, a mapping, a scalar or a wrong count is a one-line error naming ``what``.

    Parameters
    ----------
    value, what, error :
        As for :func:`check_number` (``what`` e.g. ``"setpoint (x_d, y_d, theta_d)"``).
    n : int or None
        How many numbers are wanted.

    Returns
    -------
    tuple of float
    """
    count = f"{n} numbers" if n is not None else "numbers"
    if isinstance(value, (str, bytes, Mapping)) or not hasattr(value, "__iter__") or getattr(value, "ndim", 1) != 1:
        raise (error or ArgumentTypeError)(f"{what} must be {count}, got {shown(value)}")
    items = list(value)
    if n is not None and len(items) != n:
        raise (error or ArgumentValueError)(f"{what} must be {count}, got {len(items)}: {shown(value)}")
    if not all(is_number(v) for v in items):
        raise (error or ArgumentTypeError)(f"{what} must be {count}, got {shown(value)}")
    out = tuple(float(v) for v in items)
    if not all(math.isfinite(v) for v in out):
        raise (error or ArgumentValueError)(f"{what} must be finite, got {shown(out)}")
    return out


def number_text(text: str, where: str, *, booleans: bool = False,
                error: type[WmrCosimError] | None = None) -> float:
    """The finite number a text cell or word stands for, read strictly.

    Parameters
    ----------
    text : str
        The text; spaces around it are ignored.
    where : str
        What to name in a message (``"in.csv, line 4, column 'u'"``).
    booleans : bool
        ``true`` / ``false`` (any case) are 1 and 0.
    error : type or None
        The error class (default :class:`ArgumentValueError`).

    Returns
    -------
    float

    Raises
    ------
    WmrCosimError
        ``<where>: '<text>' is not a number`` (or ``... has digit separators '_'``, ``... is not finite``).
    """
    err = error or ArgumentValueError
    word = text.strip()
    if booleans and word.lower() in ("true", "false"):
        return float(word.lower() == "true")
    if "_" in word:
        raise err(f"{where}: '{_cut(text)}' is not a number (digit separators '_' are not allowed)")
    try:
        v = float(word)
    except ValueError:
        raise err(f"{where}: '{_cut(text)}' is not a number") from None
    if not math.isfinite(v):  # also a literal that overflows (1e400)
        raise err(f"{where}: '{_cut(text)}' is not a finite number")
    return v


def _cut(text: str, limit: int = 40) -> str:
    text = text.replace("\n", " ")
    return text if len(text) <= limit else text[:limit - 3] + "..."


def check_path(value: Any, what: str, *, error: type[WmrCosimError] | None = None) -> Path:
    """``value`` -- a ``str`` or ``os.PathLike``, not empty, without NUL -- as a :class:`~pathlib.Path`.

    Parameters
    ----------
    value, what, error :
        As for :func:`check_number` (``what`` e.g. ``"plant FMU"``).

    Returns
    -------
    Path
    """
    if not isinstance(value, (str, os.PathLike)):
        raise (error or ArgumentTypeError)(f"{what} must be a path (a str or a pathlib.Path), got {shown(value)}")
    text = os.fspath(value)
    if not isinstance(text, str):
        raise (error or ArgumentTypeError)(f"{what} must be a path (a str or a pathlib.Path), got {shown(value)}")
    if not text.strip():
        raise (error or ArgumentValueError)(f"{what} is an empty path")
    if "\x00" in text:
        raise (error or ArgumentValueError)(f"{what} has a NUL character")
    return Path(text)


def check_mapping(value: Any, what: str, *, optional: bool = True,
                  error: type[WmrCosimError] | None = None) -> dict:
    """``value`` -- a mapping with ``str`` keys (or None when ``optional``: ``{}``) -- as a dict.

    Parameters
    ----------
    value, what, error :
        As for :func:`check_number` (``what`` e.g. ``"start_values"``).
    optional : bool
        None is accepted as an empty mapping.

    Returns
    -------
    dict
    """
    if value is None and optional:
        return {}
    if not isinstance(value, Mapping):
        raise (error or ArgumentTypeError)(f"{what} must be a mapping (a dict of names), got {shown(value)}")
    bad = next((k for k in value if not isinstance(k, str)), None)
    if bad is not None:
        raise (error or ArgumentTypeError)(f"{what}: the names must be strings, got {shown(bad)}")
    return dict(value)


def check_names(value: Any, what: str, *, optional: bool = True,
                error: type[WmrCosimError] | None = None) -> list[str] | None:
    """``value`` -- a list or tuple of ``str`` (None when ``optional``) -- as a list; a single string
    (which Python would iterate letter by letter) is refused.

    Parameters
    ----------
    value, what, error :
        As for :func:`check_number` (``what`` e.g. ``"output"``).
    optional : bool
        None is accepted (returned as None).

    Returns
    -------
    list of str or None
    """
    if value is None and optional:
        return None
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Iterable):
        raise (error or ArgumentTypeError)(f"{what} must be a list of names, got {shown(value)}")
    items = list(value)
    if not all(isinstance(v, str) for v in items):
        raise (error or ArgumentTypeError)(f"{what} must be a list of names (strings), got {shown(items)}")
    return items


def check_members(obj: Any, members: Iterable[str], what: str, hint: str = "",
                  error: type[WmrCosimError] | None = None) -> Any:
    """``obj`` if it has every attribute in ``members`` (a protocol object: a plant, a controller block),
    else a one-line error naming ``what``, the type given and ``hint``.

    Parameters
    ----------
    obj : Any
    members : iterable of str
        The attributes (methods or fields) the caller will use.
    what : str
        What was expected (``"plant"``).
    hint : str
        How to make one (``"open it with orchestrate.open_plant(path)"``).
    error : type or None

    Returns
    -------
    Any
        ``obj``.
    """
    missing = [m for m in members if not hasattr(obj, m)]
    if missing:
        kind = "a path" if isinstance(obj, (str, os.PathLike)) else f"a {type(obj).__name__}"
        raise (error or ArgumentTypeError)(f"{what} must be {hint or 'an object with ' + ', '.join(missing)}, "
                                           f"got {kind} ({shown(obj, 40)})")
    return obj
