"""What a command says while it works: progress bars and log messages, all on stderr.

Every ``wmr-cosim`` command takes the same three flags (:func:`add_feedback_arguments`):

- ``--quiet``: no bar, no message below a warning (warnings and errors still print);
- ``--verbose``: also the debug messages of the ``orchestrate.*`` loggers;
- ``--progress``: draw the bars even when stderr is not a terminal (a CI log that wants them).

:func:`configure` reads them once per command: it sets the level of the ``orchestrate`` logger
(the library logs through ``logging.getLogger(__name__)`` and never configures logging itself) and
returns the :class:`Feedback` that makes the bars. A bar is tqdm on stderr, never on stdout (a
command's stdout is its result: a pipe into another program stays clean); without ``--progress``
tqdm draws nothing when stderr is not a terminal (``disable=None``).

:func:`entry_point` is what every command parsing its own arguments does before its own work,
written once: its parser, these flags, the parse (``--help`` and usage errors as exit codes),
:func:`configure`, and the error reporting and logging restore around the body.
"""

from __future__ import annotations

import argparse
import functools
import logging
import sys
from dataclasses import dataclass
from typing import Callable, Self, Sequence, TypeVar

from orchestrate.errors import ArgumentParser, parse_args, reports_errors

__all__ = ["Feedback", "RunCounter", "TimeBar", "add_feedback_arguments", "configure", "entry_point", "restores_logging",
           "LOGGER"]

_F = TypeVar("_F", bound=Callable)

#: The root of the project's logger hierarchy (``orchestrate.studies.tuning``, ...).
LOGGER = "orchestrate"

#: Seconds a bar waits before it is drawn: a shorter run or stage shows nothing (no flicker), a longer
#: one shows its bar well within the 2 s the issue asks for.
BAR_DELAY = 0.5


def add_feedback_arguments(p: argparse.ArgumentParser) -> None:
    """``--quiet``, ``--verbose`` and ``--progress``, spelled and explained the same in every command."""
    g = p.add_mutually_exclusive_group()
    g.add_argument("--quiet", action="store_true",
                   help="no progress bar and no messages but warnings and errors (the result on stdout stays)")
    g.add_argument("--verbose", action="store_true", help="also the debug messages of the orchestrate.* loggers")
    p.add_argument("--progress", action="store_true",
                   help="draw progress bars on stderr even when it is not a terminal (default: on a terminal only)")


class _StderrHandler(logging.Handler):
    """``wmr-cosim: <message>`` on the stderr of the moment (pytest's capsys swaps it), written through
    tqdm when a bar may be drawn, so the line does not tear the bar."""

    def emit(self, record: logging.LogRecord) -> None:
        try:
            prefix = "wmr-cosim: " if record.levelno < logging.WARNING else f"wmr-cosim: {record.levelname.lower()}: "
            line = prefix + record.getMessage()
            tqdm = sys.modules.get("tqdm")
            if tqdm is not None:
                tqdm.tqdm.write(line, file=sys.stderr)
            else:
                print(line, file=sys.stderr, flush=True)
        except Exception:                  # noqa: BLE001 -- logging's own contract: never raise from emit
            self.handleError(record)


@dataclass(frozen=True)
class Feedback:
    """How loud a command is, read from its flags by :func:`configure`.

    Parameters
    ----------
    quiet : no bar, messages from warnings up only.
    verbose : debug messages too.
    force : bars also when stderr is not a terminal.
    """

    quiet: bool = False
    verbose: bool = False
    force: bool = False

    @property
    def disable(self) -> bool | None:
        """tqdm's ``disable``: True (quiet), False (forced) or None (only on a terminal)."""
        return True if self.quiet else (False if self.force else None)

    def bar(self, **kwargs):
        """A tqdm bar on stderr with this feedback's ``disable`` (a closed, invisible one when quiet)."""
        from tqdm import tqdm          # imported when a bar is made: a quiet command pays nothing

        kwargs.setdefault("leave", False)
        kwargs.setdefault("delay", BAR_DELAY)
        kwargs.setdefault("dynamic_ncols", True)
        return tqdm(file=sys.stderr, disable=self.disable, **kwargs)

    def counter(self, label: str, unit: str = "run") -> "RunCounter":
        """A :class:`RunCounter` for ``progress(done, total)`` callbacks."""
        return RunCounter(label, unit=unit, feedback=self)

    def time_bar(self, total: float, label: str = "run") -> "TimeBar":
        """A :class:`TimeBar` for ``progress(t)`` callbacks (simulated time up to ``total`` seconds)."""
        return TimeBar(total, label, self)

    def starting(self, label: str):
        """A status line ``<label>: working ...`` on a terminal while a command loads its libraries (python-control
        and scipy take seconds); cleared when the command ends, and kept above by the lines logged meanwhile.
        A context manager (the tqdm bar itself)."""
        return self.bar(total=None, desc=label, delay=0, bar_format="{desc}: working ...")

    def say(self, message: str) -> None:
        """Log ``message`` at INFO on the CLI's logger (shown unless ``--quiet``)."""
        logging.getLogger(f"{LOGGER}.cli").info(message)


def configure(args: argparse.Namespace | None = None, *, quiet: bool = False, verbose: bool = False,
              force: bool = False) -> Feedback:
    """Set the ``orchestrate`` logger's level and handler from the command's flags; return its :class:`Feedback`.

    The one place the project configures logging (the CLI; a script that imports the library
    configures its own, or sees Python's default: warnings only). Called again (a second command in
    the same process, a test), it replaces its own handler, never another one.

    Parameters
    ----------
    args : the parsed flags (``quiet``, ``verbose``, ``progress``; missing ones are False), or None.
    quiet, verbose, force : the same, when there is no ``args``.

    Returns
    -------
    Feedback
    """
    if args is not None:
        quiet = bool(getattr(args, "quiet", False))
        verbose = bool(getattr(args, "verbose", False))
        force = bool(getattr(args, "progress", False))
    logger = logging.getLogger(LOGGER)
    for h in list(logger.handlers):
        if isinstance(h, _StderrHandler):
            logger.removeHandler(h)
    logger.addHandler(_StderrHandler())
    logger.setLevel(logging.WARNING if quiet else (logging.DEBUG if verbose else logging.INFO))
    logger.propagate = False            # one line per message, not a second one from a root handler
    return Feedback(quiet=quiet, verbose=verbose, force=force)


def restores_logging(entry: _F) -> _F:
    """Decorate a command's entry point: the ``orchestrate`` logger's handlers, level and propagation are
    put back as they were when it returns or raises, so a command run inside a program (a test, a
    notebook) leaves that program's logging as it found it."""
    @functools.wraps(entry)
    def wrapper(*args, **kwargs):
        logger = logging.getLogger(LOGGER)
        saved = (list(logger.handlers), logger.level, logger.propagate)
        try:
            return entry(*args, **kwargs)
        finally:
            logger.handlers[:] = saved[0]
            logger.setLevel(saved[1])
            logger.propagate = saved[2]
    return wrapper  # type: ignore[return-value]


#: A command's body: its parsed arguments and :class:`Feedback` -> its exit code.
Body = Callable[[argparse.Namespace, Feedback], int]
#: A command's entry point: its arguments (default ``sys.argv[1:]``) -> its exit code.
Entry = Callable[[Sequence[str] | None], int]


def entry_point(name: str, description: str, arguments: Callable[[argparse.ArgumentParser], None], *,
                feedback: bool = True) -> Callable[[Body], Entry]:
    """Decorator: the entry point ``cli_x(argv) -> int`` of the command whose work is the decorated
    ``body(args, feedback) -> int`` (in the manner of click's ``@command``: the function defined is the body,
    the name it gets is the entry point).

    The entry point makes the command's :class:`~orchestrate.errors.ArgumentParser` (one-line usage
    errors, negative numbers in exponent form read as values), adds ``arguments`` and then the feedback
    flags, parses ``argv`` -- after ``--help`` it returns 0, after a usage error 2 (its line already
    printed) -- reads the flags with :func:`configure` and returns what the body returns; what the
    body raises is reported by :func:`~orchestrate.errors.reports_errors`, and the ``orchestrate``
    logger is left as it was found (:func:`restores_logging`).

    Parameters
    ----------
    name : str
        The subcommand as typed after ``wmr-cosim`` (``"sweep"``, ``"compare --engines"``): the parser's ``prog``.
    description : str
        What ``--help`` says the command does.
    arguments : callable
        ``arguments(parser)`` adds the command's own options.
    feedback : bool
        Add ``--quiet``/``--verbose``/``--progress`` and configure logging from them; False for a command
        without them (the body is given a default :class:`Feedback`, and logging is left unconfigured).

    Returns
    -------
    callable
        The decorator; the entry point it returns has the body's name and docstring.
    """
    def decorate(body: Body) -> Entry:
        def entry(argv: Sequence[str] | None = None) -> int:
            p = ArgumentParser(prog=f"wmr-cosim {name}", description=description)
            arguments(p)
            if feedback:
                add_feedback_arguments(p)
            args = parse_args(p, argv)
            if isinstance(args, int):
                return args
            return body(args, configure(args) if feedback else Feedback())

        functools.update_wrapper(entry, body, assigned=("__module__", "__name__", "__qualname__", "__doc__"),
                                 updated=())
        del entry.__wrapped__          # inspect.signature shows the entry point's (argv), not the body's
        return reports_errors(restores_logging(entry))

    return decorate


class _Bar:
    """What :class:`RunCounter` and :class:`TimeBar` share: ``feedback``, the tqdm bar (None until drawn, or
    when quiet), the ``callback`` property and the context manager that closes the bar."""

    feedback: Feedback
    _bar = None

    @property
    def callback(self) -> Callable[..., None] | None:
        """``self``, or None when quiet (the study then skips the call)."""
        return None if self.feedback.quiet else self

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc) -> None:
        if self._bar is not None:
            self._bar.close()


class RunCounter(_Bar):
    """``progress(done, total)`` drawn as a tqdm bar of runs on stderr; a context manager that closes it.

    Parameters
    ----------
    label : what is counted (the bar's description), e.g. ``"sweep"``.
    unit : the counted thing (tqdm's ``unit``).
    feedback : the command's :class:`Feedback` (default: not quiet, drawn on a terminal only); its
        ``quiet`` means no bar at all.
    """

    def __init__(self, label: str, *, unit: str = "run", feedback: Feedback | None = None):
        self.label = label
        self.unit = unit
        self.feedback = feedback or Feedback()
        self._bar = None

    def __call__(self, done: int, total: int) -> None:
        if self.feedback.quiet:
            return
        if self._bar is None:
            # delay 0: the first finished run is drawn at once (a study's feedback within 2 s)
            self._bar = self.feedback.bar(total=total, desc=self.label, unit=self.unit, delay=0)
        if total != self._bar.total:     # a search that adds a round
            self._bar.total = total
        self._bar.update(done - self._bar.n)


class TimeBar(_Bar):
    """``progress(t)`` (simulated time [s]) drawn as a tqdm bar up to ``total`` seconds; a context manager.

    Parameters
    ----------
    total : the stop time [s].
    label : the bar's description.
    feedback : the command's :class:`Feedback`.
    """

    def __init__(self, total: float, label: str = "run", feedback: Feedback | None = None):
        self.total = float(total)
        self.label = label
        self.feedback = feedback or Feedback()
        self._bar = None
        if not self.feedback.quiet:
            # made now, drawn after BAR_DELAY: its clock starts with the run, not at the first chunk
            self._bar = self.feedback.bar(total=round(self.total, 6), desc=label, unit="s",
                                          bar_format="{desc}: {percentage:3.0f}%|{bar}| t={n:.2f}/{total:.2f} s "
                                                     "[{elapsed}<{remaining}]")

    def __call__(self, t: float) -> None:
        if self._bar is not None and t is not None:
            self._bar.update(min(float(t), self.total) - self._bar.n)
