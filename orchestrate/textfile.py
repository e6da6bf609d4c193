"""Read a small text file the user named (a scenario, an interface file) with one-line errors.

    text = read_text_file("run.toml", "scenario", ScenarioError)

The file must be a regular file (not ``/dev/zero``, a folder or a pipe); at
most ``max_bytes`` + 1 bytes are read, so a huge or endless file costs neither time nor memory;
it must be UTF-8 text. Each refusal is the caller's error class with a message naming the file.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from orchestrate.errors import WmrCosimError

__all__ = ["MAX_TEXT_BYTES", "read_text_file"]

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
