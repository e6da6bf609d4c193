"""The project's error family, and how every ``wmr-cosim`` command reports an exception.

:class:`WmrCosimError` is the base of every error wmr-cosim raises on purpose (bad input, a
broken FMU, a failed run, a missing compiler). Subclasses keep a builtin base where one fits, so
``except ValueError`` in a user's script still catches e.g. ``GainError(WmrCosimError, ValueError)``.

Commands report through one function, :func:`run_command` (or the :func:`reports_errors`
decorator for an entry point that takes ``argv``)::

    @reports_errors
    def cli_x(argv=None) -> int:
        args = parse_args(parser, argv)
        if isinstance(args, int):
            return args                  # --help (0) or an argparse usage error (2), already printed
        ...                              # raise a WmrCosimError on bad input

- a :class:`WmrCosimError`: one line ``wmr-cosim: error: <first line>``, exit code 2;
- an :class:`Interrupted` (Ctrl-C, SIGTERM or SIGHUP with the work done so far kept):
  ``wmr-cosim: <message>``, exit code 128 + the signal number (130 SIGINT, 143 SIGTERM, 129 SIGHUP);
  a bare ``KeyboardInterrupt`` or :class:`SignalReceived`: ``wmr-cosim: interrupted``, the same codes.

While a command runs, :func:`run_command` turns SIGINT, SIGTERM and SIGHUP alike into a
:class:`SignalReceived` raised in the main thread (a ``KeyboardInterrupt``, so ``except Exception``
does not swallow it and every ``finally`` runs: temporary folders go, results are saved).
- anything else is a bug in wmr-cosim: the traceback, then :data:`BUG_HINT`, exit code 1.

An ``OSError`` that reaches a command (a file or folder the user named cannot be read or written,
e.g. ``--out`` on a read-only disk) is converted there, at the command's boundary, into a
:class:`FileAccessError` with the same message.
"""

from __future__ import annotations

import argparse
import contextlib
import contextvars
import difflib
import functools
import re
import signal
import sys
import traceback
from pathlib import Path
from typing import Callable, Iterable, Sequence, TypeVar

__all__ = [
    "WmrCosimError",
    "Interrupted",
    "SignalReceived",
    "HANDLED_SIGNALS",
    "signal_exit_code",
    "signals_as_interrupts",
    "signals_blocked",
    "UsageError",
    "ArgumentParser",
    "folder_argument",
    "ParameterTypeError",
    "FileAccessError",
    "BUG_HINT",
    "first_line",
    "unknown_key_message",
    "parse_args",
    "report_error",
    "report_exception",
    "run_command",
    "reports_errors",
]

#: The line printed under the traceback of an exception that is not a :class:`WmrCosimError`.
BUG_HINT = "wmr-cosim: internal error: this is a bug in wmr-cosim; please report it with the traceback above"


class WmrCosimError(Exception):
    """Base of every error wmr-cosim raises on purpose; the CLI prints its first line and exits with 2."""


class Interrupted(WmrCosimError):
    """Work stopped by a signal with what was done so far kept; the CLI prints ``wmr-cosim: <message>``.

    ``signum`` is the signal (default SIGINT, Ctrl-C); the exit code is ``128 + signum``.
    """

    signum: int = signal.SIGINT

    @classmethod
    def kept(cls, exc: KeyboardInterrupt, where: str) -> "Interrupted":
        """The interruption ``exc`` (Ctrl-C or a :class:`SignalReceived`) as an error saying the
        finished work is kept in ``where``, with the signal's exit code."""
        stop = cls(f"{getattr(exc, 'word', 'interrupted')}; finished runs are in {where}")
        stop.signum = getattr(exc, "signum", cls.signum)
        return stop


class SignalReceived(KeyboardInterrupt):
    """SIGINT, SIGTERM or SIGHUP arrived (raised by the handler of :func:`signals_as_interrupts`).

    A ``KeyboardInterrupt`` (not an ``Exception``): it is a request to stop, not an error, and code that
    handles Ctrl-C handles it. ``signum`` says which signal; ``word`` is ``"interrupted"`` for SIGINT,
    ``"terminated"`` for the others (the ``status`` a result store records).
    """

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = int(signum)

    @property
    def word(self) -> str:
        return "interrupted" if self.signum == signal.SIGINT else "terminated"


#: The signals a command handles alike: stop, keep and save what was done, exit 128 + signum.
HANDLED_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def signal_exit_code(exc: BaseException) -> int:
    """``128 + signum`` of the signal behind ``exc`` (SIGINT for a plain ``KeyboardInterrupt``)."""
    return 128 + int(getattr(exc, "signum", signal.SIGINT))


_deferring = 0                   # depth of signals_blocked() blocks in progress
_pending: list[int] = []         # a signal that arrived inside one, raised when the outermost ends


def _raise_signal(signum, frame) -> None:
    if _deferring:
        _pending.append(signum)
        return
    raise SignalReceived(signum)


@contextlib.contextmanager
def signals_blocked():
    """SIGINT, SIGTERM and SIGHUP held back while inside, delivered on exit: a piece of work that must
    not stop half done (a chunk of rows written and counted, the renames of a commit) finishes first.

    Two layers: the signals are blocked (``pthread_sigmask``), and one that the kernel delivered just
    before -- whose Python handler would run at the next bytecode inside the block -- is recorded by
    the handler of :func:`signals_as_interrupts` and raised as :class:`SignalReceived` when the
    outermost block ends.
    """
    global _deferring
    old = signal.pthread_sigmask(signal.SIG_BLOCK, HANDLED_SIGNALS)
    _deferring += 1
    try:
        yield
    finally:
        _deferring -= 1
        signal.pthread_sigmask(signal.SIG_SETMASK, old)   # a signal blocked meanwhile is handled here
        if not _deferring and _pending:
            signum = _pending[0]
            _pending.clear()
            raise SignalReceived(signum)


@contextlib.contextmanager
def signals_as_interrupts():
    """While inside: SIGINT, SIGTERM and SIGHUP raise :class:`SignalReceived` in the main thread.

    Outside the main thread (where Python cannot install handlers) this does nothing. The previous
    handlers come back on exit.
    """
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {s: signal.signal(s, _raise_signal) for s in HANDLED_SIGNALS}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


class UsageError(WmrCosimError, ValueError):
    """A command-line value argparse cannot check by itself (e.g. an unknown model name)."""


class ParameterTypeError(WmrCosimError, TypeError):
    """An object of the wrong type where parameters are expected (e.g. gains of another controller)."""


class FileAccessError(WmrCosimError, OSError):
    """A file or folder the user named cannot be read or written (an ``OSError``, same message)."""

    @classmethod
    def from_os_error(cls, exc: OSError) -> FileAccessError:
        """The :class:`FileAccessError` with ``exc``'s arguments, errno, strerror and file names.

        Parameters
        ----------
        exc : OSError
            The error raised by the operating system (or a library) on a user's path.

        Returns
        -------
        FileAccessError
            ``str()`` of it is ``str(exc)``.
        """
        if exc.filename is None:
            return cls(*exc.args)
        return cls(exc.errno, exc.strerror, exc.filename, None, exc.filename2)


class ArgumentParser(argparse.ArgumentParser):
    """The ``argparse`` parser of every ``wmr-cosim`` command.

    Two differences from :class:`argparse.ArgumentParser`: a usage error is one line,
    ``<prog>: error: <message> (see <prog> --help)``, exit code 2, instead of the whole usage
    text; and a negative number in exponent form (``--delta-min -1e-3``, ``--initial -1 -2e-1 0``)
    is read as a value, not as an unknown option (argparse's own pattern knows only ``-1`` and
    ``-1.5``). Subparsers made by :meth:`add_subparsers` are of this class too.
    """

    _NEGATIVE_NUMBER = re.compile(r"^-(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?$|^-inf(?:inity)?$", re.IGNORECASE)

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = self._NEGATIVE_NUMBER   # the attribute argparse consults

    def error(self, message: str):
        """Print the one-line usage error and exit with code 2."""
        self.exit(2, f"{self.prog}: error: {first_line(ValueError(message))} (see {self.prog} --help)\n")


def folder_argument(text: str) -> Path:
    """An argparse ``type`` for an output folder: the path, or a usage error for an empty one.

    ``Path("")`` is ``Path(".")``, so ``--out ""`` would write into the current folder; the
    empty value is refused (one line, exit code 2) instead.
    """
    if not text.strip():
        raise argparse.ArgumentTypeError("the output folder is an empty path")
    if "\x00" in text:
        raise argparse.ArgumentTypeError("the output folder has a NUL character")
    return Path(text)


def first_line(exc: BaseException, default: str | None = None) -> str:
    """The first line of ``exc``'s message (``default``, else the exception's type name, when it is empty)."""
    text = str(exc)
    return text.splitlines()[0] if text else (default or type(exc).__name__)


def unknown_key_message(key: str, known: Iterable[str]) -> str:
    """``unknown key 'stop_tme' (did you mean 'stop_time'?)``, or the known keys when none is close.

    Parameters
    ----------
    key : str
        The key the user wrote.
    known : iterable of str
        The keys that are accepted where it was written.

    Returns
    -------
    str
        One line; the closest known key is the one :func:`difflib.get_close_matches` ranks first
        (similarity ratio >= 0.6).
    """
    known = sorted(known)
    close = difflib.get_close_matches(str(key), known, n=1, cutoff=0.6)
    hint = f"did you mean '{close[0]}'?" if close else f"known: {', '.join(known)}"
    return f"unknown key {str(key)!r} ({hint})"


def parse_args(parser: argparse.ArgumentParser, argv: Sequence[str] | None) -> argparse.Namespace | int:
    """``parser.parse_args(argv)``, or the exit code when argparse exits (0 after --help, 2 on a usage error)."""
    try:
        return parser.parse_args(argv)
    except SystemExit as exc:
        return 0 if exc.code in (0, None) else 2


def report_error(exc: BaseException) -> int:
    """Print ``wmr-cosim: error: <first line>`` on stderr; return the exit code 2."""
    print(f"wmr-cosim: error: {first_line(exc)}", file=sys.stderr)
    return 2


def report_exception(exc: BaseException) -> int:
    """Print on stderr what ``wmr-cosim`` says about ``exc``; return the command's exit code.

    Parameters
    ----------
    exc : BaseException
        The exception that ended a command.

    Returns
    -------
    int
        ``128 + signum`` for :class:`Interrupted` (``wmr-cosim: <message>``) and ``KeyboardInterrupt``
        (``wmr-cosim: interrupted``): 130 for Ctrl-C, 143 for SIGTERM, 129 for SIGHUP; 2 for any other :class:`WmrCosimError` (one line, see
        :func:`report_error`); 1 for anything else, a bug: the traceback, then :data:`BUG_HINT`.
    """
    if isinstance(exc, Interrupted):
        print(f"wmr-cosim: {exc}", file=sys.stderr)
        return signal_exit_code(exc)
    if isinstance(exc, KeyboardInterrupt):
        print(f"wmr-cosim: {getattr(exc, 'word', 'interrupted')}", file=sys.stderr)
        return signal_exit_code(exc)
    if isinstance(exc, WmrCosimError):
        return report_error(exc)
    traceback.print_exception(exc)
    print(BUG_HINT, file=sys.stderr)
    return 1


#: Whether the command being run shows tracebacks (``--debug``); nested :func:`run_command` calls inherit it.
_DEBUG: contextvars.ContextVar[bool] = contextvars.ContextVar("wmr_cosim_debug", default=False)


def run_command(command: Callable[[], int], *, debug: bool | None = None) -> int:
    """``command()``, or the exit code :func:`report_exception` gives for what it raised.

    The one place where a ``wmr-cosim`` command's exception becomes an exit code. An ``OSError``
    that is not a :class:`WmrCosimError` is a path the user named (read or written by the OS or a
    library): it is reported as the :class:`FileAccessError` with the same message.

    Parameters
    ----------
    command : callable
        The command's body, returning its exit code.
    debug : bool or None
        Re-raise every ``Exception`` (``--debug``: show the traceback); a signal still exits with 128 + signum.
        ``None``: as the enclosing :func:`run_command` (so a subcommand's own handler, e.g. one
        made by :func:`reports_errors`, follows ``wmr-cosim --debug``), else ``False``.

    Returns
    -------
    int
        The exit code.
    """
    debug = _DEBUG.get() if debug is None else debug
    token = _DEBUG.set(debug)
    try:
        with signals_as_interrupts():
            return command()
    except (Exception, KeyboardInterrupt) as exc:
        if debug and isinstance(exc, Exception):
            raise
        if isinstance(exc, OSError) and not isinstance(exc, WmrCosimError):
            exc = FileAccessError.from_os_error(exc)
        return report_exception(exc)
    finally:
        _DEBUG.reset(token)


_Entry = TypeVar("_Entry", bound=Callable[..., int])


def reports_errors(entry: _Entry) -> _Entry:
    """Decorate a command entry point (``cli_x(argv) -> int``) so that it reports by :func:`run_command`.

    Parameters
    ----------
    entry : callable
        The entry point; it raises on bad input instead of printing.

    Returns
    -------
    callable
        The entry point returning the exit code of :func:`run_command` instead of raising.
    """
    @functools.wraps(entry)
    def wrapper(*args, **kwargs) -> int:
        return run_command(functools.partial(entry, *args, **kwargs))

    return wrapper  # type: ignore[return-value]
