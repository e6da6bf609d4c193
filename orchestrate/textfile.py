"""Text files in and out: read a small file the user named with one-line errors; write one atomically.

    text = read_text_file("run.toml", "scenario", ScenarioError)

The file must be a regular file (not ``/dev/zero``, a folder or a pipe); at
most ``max_bytes`` + 1 bytes are read, so a huge or endless file costs neither time nor memory;
it must be UTF-8 text. Each refusal is the caller's error class with a message naming the file.
"""

from __future__ import annotations

import io
import os
import stat
import tempfile
from pathlib import Path
from typing import Callable

from orchestrate.errors import WmrCosimError

__all__ = ["MAX_TEXT_BYTES", "read_text_file", "atomic_write_text", "atomic_write_file"]

#: Default bound on the size of a configuration file (scenarios and interfaces are a few hundred bytes).
MAX_TEXT_BYTES = 1 << 20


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
    try:
        # stat before open: opening a FIFO for reading would block until a writer comes
        if not stat.S_ISREG(os.stat(path).st_mode):
            raise error(f"{what} {path} is not a regular file")
        with open(path, "rb") as fh:
            data = fh.read(max_bytes + 1)
    except FileNotFoundError:
        raise error(f"{what} file not found: {path}") from None
    except IsADirectoryError:
        raise error(f"{what} {path} is not a regular file") from None
    except OSError as exc:
        raise error(f"cannot read {what} {path}: {exc.strerror or exc}") from None
    if len(data) > max_bytes:
        raise error(f"{what} {path} is larger than {max_bytes} bytes (not a {what} file?)")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{what} {path} is not UTF-8 text (byte {exc.start}: {exc.reason})") from None


def atomic_write_text(path: str | Path, text: str | Callable[[io.StringIO], None], mode: int = 0o644) -> Path:
    """Write ``text`` to ``path`` under a temporary name in the same folder, then rename it.

    A reader (or a crash, a signal, a full disk) never sees half a file: ``path`` holds the old
    content or the new, and the temporary file is removed on every failure.

    Parameters
    ----------
    path : str or Path
        The file; its folder is created if missing.
    text : str or callable
        The content, or a function that writes it into a :class:`io.StringIO` (e.g. a
        :func:`csv.writer` on it).
    mode : int
        Permission bits of the file (``mkstemp`` would leave it readable by the owner only).

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    if callable(text):
        buf = io.StringIO(newline="")
        text(buf)
        text = buf.getvalue()
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    try:
        with os.fdopen(fd, "w", newline="") as f:
            f.write(text)
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    finally:
        Path(tmp).unlink(missing_ok=True)
    return path


def atomic_write_file(path: str | Path, write: Callable[[Path], None], mode: int = 0o644) -> Path:
    """Have ``write`` write the file ``path`` under a temporary name (same folder, same suffix, so a
    writer that picks its format by the extension -- ``Figure.savefig`` -- still does), then rename it.

    The binary counterpart of :func:`atomic_write_text` (the PNGs of the studies and of ``simulate``):
    ``path`` holds the old content or the new, never a cut file, and the temporary is removed on
    every failure.

    Parameters
    ----------
    path : str or Path
        The file; its folder is created if missing.
    write : callable
        Called with the temporary path; writes the whole file there.
    mode : int
        Permission bits of the file.

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        write(Path(tmp))
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    finally:
        Path(tmp).unlink(missing_ok=True)
    return path
