"""Text files in and out: read a small file the user named with one-line errors; write one atomically.

    text = read_text_file("run.toml", "scenario", ScenarioError)
    atomic_write_text(out / "report.md", text)                  # a name the project chose
    atomic_write_text(args.output_file, text, named=True)       # a file the user named

Reading: the file must be a regular file (not ``/dev/zero``, a folder or a pipe); at
most ``max_bytes`` + 1 bytes are read, so a huge or endless file costs neither time nor memory;
it must be UTF-8 text. Each refusal is the caller's error class with a message naming the file.

Writing never replaces what is not a regular file. What is at the path decides (``lstat``):

* nothing, or a regular file: written under a temporary name in the same folder (``mkstemp``:
  ``O_CREAT | O_EXCL``, and ``O_NOFOLLOW`` where the platform has it) and renamed over it;
* a symbolic link, a FIFO, a device, a folder or a socket at a name *the project chose*: refused
  with :class:`OutputFileError` (one line), nothing written;
* at a name *the user gave* (``named=True``, e.g. ``simulate --output-file``): a symbolic link is
  followed (the link stays; the regular file it points to is replaced as above), a character device
  (``/dev/null``, ``/dev/stdout`` on a terminal) or a FIFO is written through -- opened for writing
  without ``O_CREAT`` or ``O_TRUNC``, like the shell's ``>`` (a FIFO waits for its reader) -- and a
  folder, a block device, a socket or a link to nothing is refused.
"""

from __future__ import annotations

import io
import os
import stat
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Callable

from orchestrate.docstrings import fill_doc
from orchestrate.errors import WmrCosimError

__all__ = ["MAX_TEXT_BYTES", "OutputFileError", "open_regular_file", "read_text_file", "atomic_write_text", "atomic_write_file",
           "output_target"]

#: Default bound on the size of a configuration file (scenarios and interfaces are a few hundred bytes).
MAX_TEXT_BYTES = 1 << 20

#: What the two atomic writers share: their parameters but the content, what they return and raise
#: (:func:`orchestrate.docstrings.fill_doc`).
_WRITE_DOC = {
    "path": """
    path : str or Path
        The file; its folder is created if missing.
""",
    "mode_named": """
    mode : int
        Permission bits of the file (``mkstemp`` would leave it readable by the owner only).
    named : bool
        The user named ``path`` (a link is followed, a device or a FIFO written through).
""",
    "returns": """
    Path
        ``path``.
""",
    "raises": """
    OutputFileError
        ``path`` is not a regular file and cannot be written through (:func:`output_target`).
""",
}


class OutputFileError(WmrCosimError, ValueError):
    """An output path holds something that is not a regular file and is not replaced (one line)."""


def open_regular_file(path: str | Path, what: str, error: type[WmrCosimError], max_bytes: int,
                      missing: str | None = None) -> int:
    """A read-only file descriptor of ``path`` if it is a regular file of at most ``max_bytes``.

    Opened without blocking (a FIFO with no writer does not hang) and checked with ``fstat`` on the
    descriptor, so what was checked is what is read (no stat-then-open race).

    Parameters
    ----------
    path : str or Path
        The file.
    what : str
        What to call it in a message (``input file``, ``scenario``).
    error : type
        The :class:`~orchestrate.errors.WmrCosimError` subclass to raise.
    max_bytes : int
        Largest size accepted.
    missing : str, optional
        The message when there is no such file (default ``<what> file not found: <path>``).

    Returns
    -------
    int
        The descriptor (the caller closes it).

    Raises
    ------
    WmrCosimError
        (of class ``error``) missing, not a regular file (naming what it is), larger than ``max_bytes``
        or unreadable; one line.
    """
    path = Path(path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise error(missing or f"{what} file not found: {path}") from None
    except IsADirectoryError:
        raise error(f"{what} {path} is not a regular file (a folder)") from None
    except OSError as exc:
        raise error(f"cannot read {what} {path}: {exc.strerror or exc}") from None
    st = os.fstat(fd)
    problem = None
    if not stat.S_ISREG(st.st_mode):
        problem = f"{what} {path} is not a regular file ({_kind(st.st_mode)})"
    elif st.st_size > max_bytes:
        problem = f"{what} {path} is larger than {max_bytes} bytes ({st.st_size})"
    if problem is not None:
        os.close(fd)
        raise error(problem)
    return fd


def read_text_file(path: str | Path, what: str, error: type[WmrCosimError],
                   max_bytes: int = MAX_TEXT_BYTES) -> str:
    """The text of a small UTF-8 file, read only up to ``max_bytes``.

    Parameters
    ----------
    path : str or Path
        The file.
    what : str
        What to call it in a message (``scenario``, ``interface``).
    error : type
        The :class:`~orchestrate.errors.WmrCosimError` subclass to raise.
    max_bytes : int
        Largest size accepted.

    Returns
    -------
    str
        The file's text.

    Raises
    ------
    WmrCosimError
        (of class ``error``) the file is missing, not a regular file, larger than ``max_bytes``,
        unreadable or not UTF-8 text.
    """
    path = Path(path)
    fd = open_regular_file(path, what, error, max_bytes)
    try:
        with os.fdopen(fd, "rb") as fh:
            data = fh.read(max_bytes + 1)
    except OSError as exc:
        raise error(f"cannot read {what} {path}: {exc.strerror or exc}") from None
    if len(data) > max_bytes:
        raise error(f"{what} {path} is larger than {max_bytes} bytes (not a {what} file?)")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{what} {path} is not UTF-8 text (byte {exc.start}: {exc.reason})") from None


def _kind(mode: int) -> str:
    for test, word in ((stat.S_ISLNK, "a symbolic link"), (stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return word
    return "not a regular file"


def output_target(path: str | Path, named: bool = False) -> tuple[str, Path]:
    """How a file is written at ``path``: ``("replace", file)`` -- temporary name and rename onto
    ``file`` (``path``, or the regular file a named link points to) -- or ``("through", path)`` (a
    character device or a FIFO the user named, opened for writing as it is).

    Parameters
    ----------
    path : str or Path
        The output file.
    named : bool
        The user gave this path (links followed, devices and FIFOs written through); else the
        project chose the name and anything but a regular file (or nothing) is refused.

    Returns
    -------
    tuple of (str, Path)
        The way and the path to write.

    Raises
    ------
    OutputFileError
        ``path`` is a folder, a block device, a socket, a link to nothing, or (``named`` false) a
        link, a FIFO or a device.
    """
    path = Path(path)
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return "replace", path
    except OSError as exc:
        raise OutputFileError(f"cannot write {path}: {exc.strerror or exc}") from None
    if stat.S_ISREG(st.st_mode):
        return "replace", path
    if not named:
        raise OutputFileError(f"{path} is {_kind(st.st_mode)}, not a file this program wrote: not replaced "
                              f"(move it away)")
    if stat.S_ISLNK(st.st_mode):
        try:
            target = os.stat(path)
        except OSError:
            raise OutputFileError(f"{path} is a symbolic link to nothing: not written (give the file itself)") from None
        if stat.S_ISREG(target.st_mode):
            return "replace", Path(os.path.realpath(path))
        st = target
    if stat.S_ISCHR(st.st_mode) or stat.S_ISFIFO(st.st_mode):
        return "through", path
    raise OutputFileError(f"{path} is {_kind(st.st_mode)}: not written")


def _write_through(path: Path, data: bytes) -> None:
    """Write ``data`` into the device or FIFO ``path`` (no ``O_CREAT``, no ``O_TRUNC``: nothing is replaced)."""
    try:
        fd = os.open(path, os.O_WRONLY | os.O_NOCTTY | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise OutputFileError(f"cannot write {path}: {exc.strerror or exc}") from None
    try:
        view, done = memoryview(data), 0
        while done < len(data):
            done += os.write(fd, view[done:])
    except OSError as exc:
        raise OutputFileError(f"cannot write {path}: {exc.strerror or exc}") from None
    finally:
        os.close(fd)


@contextmanager
def _renamed_onto(target: Path, mode: int, prefix: str, suffix: str) -> Iterator[tuple[int, str]]:
    """``(fd, name)`` of a new temporary file beside ``target`` (``mkstemp``), for the block to write and close.

    When the block ends normally the file gets ``mode`` and is renamed onto ``target``; on every
    way out it is removed if still there, so ``target`` holds the old content or the new, never a cut file.
    """
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=prefix, suffix=suffix, dir=target.parent)
    try:
        yield fd, tmp
        os.chmod(tmp, mode)
        os.replace(tmp, target)
    finally:
        Path(tmp).unlink(missing_ok=True)


@fill_doc(_WRITE_DOC)
def atomic_write_text(path: str | Path, text: str | Callable[[io.StringIO], None], mode: int = 0o644, *,
                      named: bool = False) -> Path:
    """Write ``text`` to ``path`` under a temporary name in the same folder, then rename it.

    A reader (or a crash, a signal, a full disk) never sees half a file: ``path`` holds the old
    content or the new, and the temporary file is removed on every failure. What is not a regular
    file is never replaced (module docstring; :func:`output_target`).

    Parameters
    ----------
    %(path)s
    text : str or callable
        The content, or a function that writes it into a :class:`io.StringIO` (e.g. a
        :func:`csv.writer` on it).
    %(mode_named)s

    Returns
    -------
    %(returns)s

    Raises
    ------
    %(raises)s
    """
    path = Path(path)
    if callable(text):
        buf = io.StringIO(newline="")
        text(buf)
        text = buf.getvalue()
    way, target = output_target(path, named)
    if way == "through":
        _write_through(target, text.encode())
    else:
        with _renamed_onto(target, mode, f".{target.name}.", ".part") as (fd, _):
            with os.fdopen(fd, "w", newline="") as f:
                f.write(text)
    return path


@fill_doc(_WRITE_DOC)
def atomic_write_file(path: str | Path, write: Callable[[Path], None], mode: int = 0o644, *,
                      named: bool = False) -> Path:
    """Have ``write`` write the file ``path`` under a temporary name (same folder, same suffix, so a
    writer that picks its format by the extension -- ``Figure.savefig`` -- still does), then rename it.

    The binary counterpart of :func:`atomic_write_text` (the PNGs of the studies and of ``simulate``):
    ``path`` holds the old content or the new, never a cut file, and the temporary is removed on
    every failure. What is not a regular file is never replaced; a device or FIFO the user named
    gets the bytes ``write`` wrote into a temporary file of the system's temporary folder.

    Parameters
    ----------
    %(path)s
    write : callable
        Called with the temporary path; writes the whole file there.
    %(mode_named)s

    Returns
    -------
    %(returns)s

    Raises
    ------
    %(raises)s
    """
    path = Path(path)
    way, target = output_target(path, named)
    prefix = f".{target.stem}."
    if way == "replace":
        with _renamed_onto(target, mode, prefix, target.suffix) as (fd, tmp):
            os.close(fd)
            write(Path(tmp))
        return path
    fd, tmp = tempfile.mkstemp(prefix=prefix, suffix=target.suffix)   # the system's folder: nothing to rename
    os.close(fd)
    try:
        write(Path(tmp))
        _write_through(target, Path(tmp).read_bytes())
    finally:
        Path(tmp).unlink(missing_ok=True)
    return path
