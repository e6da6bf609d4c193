"""Run ``wmr-cosim`` as a user does, stderr on a pseudo-terminal: what it printed there and when.

Shared by ``tests/cli/test_feedback.py`` and ``tests/cli/test_study_progress.py`` (what the bars and
messages say) and ``benchmarks/bench_feedback.py`` (how soon the first byte comes).
"""

from __future__ import annotations

import fcntl
import os
import pty
import select
import struct
import subprocess
import sys
import termios
import time
from dataclasses import dataclass
from pathlib import Path

CLI = [sys.executable, "-m", "orchestrate.cli"]


@dataclass(frozen=True)
class TerminalRun:
    """One command's exit code, its stderr (the terminal's bytes) and stdout, and its timing."""

    rc: int
    stderr: str
    stdout: str
    #: Seconds from the start to the first byte on stderr (None: nothing came).
    first_stderr: float | None
    #: Seconds from the start to the command's end.
    total: float


def run_on_terminal(argv: list[str], *, timeout: float = 240.0, columns: int = 100,
                    cwd: Path | None = None) -> TerminalRun:
    """Run ``wmr-cosim argv`` with stderr on a pseudo-terminal of ``columns`` columns, stdout on a pipe.

    Parameters
    ----------
    argv
        The command's arguments.
    timeout
        Seconds without a byte on stderr after which the command is killed.
    columns
        The terminal's width (tqdm sizes its bars to it).
    cwd
        The command's working directory (None: this process's).

    Returns
    -------
    TerminalRun
        Both streams are read as they come, so a long stdout cannot stall the command.
    """
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, columns, 0, 0))
    t0 = time.perf_counter()
    proc = subprocess.Popen(CLI + argv, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=slave,
                            close_fds=True, cwd=cwd)
    os.close(slave)
    out_fd = proc.stdout.fileno()
    chunks: dict[int, list[bytes]] = {master: [], out_fd: []}
    open_fds, first = [master, out_fd], None
    while master in open_fds:                       # until the command closes its stderr
        ready, _, _ = select.select(open_fds, [], [], timeout)
        if not ready:
            proc.kill()
            break
        for fd in ready:
            try:
                data = os.read(fd, 65536)
            except OSError:                         # EIO: the pty's other end is closed
                data = b""
            if not data:
                open_fds.remove(fd)
                continue
            if fd == master and first is None:
                first = time.perf_counter() - t0
            chunks[fd].append(data)
    os.close(master)
    chunks[out_fd].append(proc.stdout.read())
    proc.stdout.close()
    rc = proc.wait(timeout=60)
    return TerminalRun(rc, b"".join(chunks[master]).decode(errors="replace"),
                       b"".join(chunks[out_fd]).decode(errors="replace"), first, time.perf_counter() - t0)
