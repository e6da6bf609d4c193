"""The child's side of an isolated run (:mod:`orchestrate.cosim.isolated`): its sink, its report, the wire format.

:func:`child_main` runs in the process :func:`orchestrate.cosim.isolated.run_isolated` forks: it runs the
work into a :class:`ChildSink` (chunks and reports down the pipe, the record's buffer in shared
memory, the live slots in the shared page), sends the report the parent rebuilds the result or the
exception from, and leaves by ``os._exit``. The ``run`` it is handed is the parent's run object
(:mod:`orchestrate.cosim.isolated`), made before the fork: its pipe, shared page (``slots``),
mapping and ``memfd`` s. The message kinds, the header and the slots of the shared page are defined
here, for both sides.
"""

from __future__ import annotations

import contextlib
import ctypes
import faulthandler
import mmap
import os
import pickle
import signal
import struct
import sys
import traceback
from typing import NoReturn

import numpy as np

from orchestrate.cosim.master import SimulationError
from orchestrate.errors import HANDLED_SIGNALS, first_line, signals_as_interrupts, signals_blocked

__all__ = ["ChildSink", "child_main", "run_work", "write_all", "exit_hook", "die_with_parent", "DUMP_SIGNAL",
           "HEAD", "START", "ROWS", "END", "FAIL", "EXIT_MARK", "RING_ROWS", "RING_COLS", "RING_WHERE",
           "IN_MAPPING", "IN_MEMFD"]

#: The signal that asks the child for its Python stack (``faulthandler.register``).
DUMP_SIGNAL = signal.SIGUSR1
# The shared page of int64 slots: 0 rows complete and 1 the native loop's FMI call (the live slots of
# RecordSink), 2 and 3 the rows and columns of the shared record buffer, 4 where it is (IN_*).
RING_ROWS, RING_COLS, RING_WHERE = 2, 3, 4
IN_MAPPING, IN_MEMFD = 1, 2
# Messages child -> parent: kind (1 byte), payload length (uint64), payload.
HEAD = struct.Struct("<cQ")
START, ROWS, END, FAIL = b"S", b"R", b"E", b"F"
#: Written by the atexit hook before the stack: the FMU called exit().
EXIT_MARK = b"wmr-cosim: exit() called in the simulation process\n"


# -- the child's sink ------------------------------------------------------------------------------------------
class ChildSink:
    """The sink ``work`` streams into in the child: chunks and reports down the pipe, the record's
    buffer in the shared ``memfd``, the live slots in the shared page (RecordSink's optional members)."""

    def __init__(self, run):
        self.chunk_rows = run.chunk_rows
        self.live = run.slots
        self._run = run
        self._ring: mmap.mmap | None = None

    def record_buffer(self, rows: int, cols: int) -> np.ndarray:
        """The record's buffer in memory the parent reads: the mapping made before the fork, else a
        ``memfd`` of the size (a file: a file size limit may refuse it), else private memory (the rows
        not handed over are then lost with a crash)."""
        size = rows * cols * 8
        where, memory = IN_MAPPING, self._run.mapping
        if size > len(memory):
            try:
                os.ftruncate(self._run.ring_fd, size)
                self._ring = memory = mmap.mmap(self._run.ring_fd, size)
                where = IN_MEMFD
            except OSError:
                return np.full((rows, cols), np.nan)
        data = np.frombuffer(memory, dtype=np.float64, count=rows * cols).reshape(rows, cols)
        data.fill(np.nan)
        self.live[RING_ROWS], self.live[RING_COLS], self.live[RING_WHERE] = rows, cols, where
        return data

    def start(self, names, meta, expected_rows: int) -> None:
        self.send(START, pickle.dumps((tuple(names), meta, int(expected_rows))))

    def write(self, rows: np.ndarray) -> None:
        self.send(ROWS, memoryview(np.ascontiguousarray(rows, dtype=np.float64)).cast("B"))

    def send(self, kind: bytes, payload) -> None:
        with signals_blocked():         # a message goes whole or not at all
            write_all(self._run.wfd, [memoryview(HEAD.pack(kind, len(payload))), memoryview(payload)])


def write_all(fd: int, views: list[memoryview]) -> None:
    """Write the buffers ``views`` in order, whole (one ``writev`` when the pipe takes them)."""
    while views:
        done = os.writev(fd, views)
        while views and done >= len(views[0]):
            done -= len(views[0])
            views.pop(0)
        if views:
            views[0] = views[0][done:]


def child_main(work, run, parent: int) -> NoReturn:
    """The child: run ``work`` into a :class:`ChildSink`, send its report, leave by ``os._exit``
    (no finalizer of the parent's objects runs here: the extracted FMU folder stays the parent's)."""
    code = 1
    try:
        die_with_parent(parent)
        os.close(run.rfd)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, HANDLED_SIGNALS)
        faulthandler.enable(file=run.stack_fd, all_threads=False)
        faulthandler.register(DUMP_SIGNAL, file=run.stack_fd, all_threads=False, chain=False)
        hook = exit_hook(run.stack_fd)      # noqa: F841 -- alive until os._exit
        sink = ChildSink(run)
        with signals_as_interrupts():
            kind, report = run_work(work, sink)
            try:
                payload = pickle.dumps(report)
            except Exception as exc:         # noqa: BLE001 -- e.g. an unpicklable meta value
                payload = pickle.dumps({"kind": "exception", "class": type(exc).__name__,
                                        "message": first_line(exc), "traceback": traceback.format_exc()})
                kind = FAIL
            sink.send(kind, payload)
        code = 0
    except BaseException:                    # noqa: BLE001 -- the parent reports the missing report
        with contextlib.suppress(Exception):
            traceback.print_exc()
    finally:
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                stream.flush()
        os._exit(code)


def run_work(work, sink: ChildSink) -> tuple[bytes, dict]:
    """``work(sink)``'s result or exception as the report the parent rebuilds it from."""
    try:
        res = work(sink)
        return END, {"status": res.status, "meta": res.meta}
    except SimulationError as exc:
        return FAIL, {"kind": "simulation", "message": str(exc), "status": exc.result.status,
                       "meta": exc.result.meta, "signum": getattr(exc, "signum", None),
                       "traceback": traceback.format_exc()}
    except KeyboardInterrupt as exc:
        return FAIL, {"kind": "signal", "signum": int(getattr(exc, "signum", signal.SIGINT)), "meta": None}
    except BaseException as exc:             # noqa: BLE001 -- raised again in the parent
        report = {"kind": "exception", "class": type(exc).__name__, "message": first_line(exc),
                  "traceback": traceback.format_exc()}
        with contextlib.suppress(Exception):
            if isinstance(pickle.loads(pickle.dumps(exc)), type(exc)):
                report["exception"] = exc
        return FAIL, report


def exit_hook(fd: int):
    """A C ``atexit`` function that writes :data:`EXIT_MARK` and the Python stack into ``fd``: an FMU
    calling ``exit()`` runs it (``os._exit`` does not). Returns the callback (keep it alive)."""
    def on_exit(_arg) -> None:
        with contextlib.suppress(BaseException):
            os.write(fd, EXIT_MARK)
            faulthandler.dump_traceback(file=fd, all_threads=False)
    hook = ctypes.CFUNCTYPE(None, ctypes.c_void_p)(on_exit)
    with contextlib.suppress(OSError, AttributeError):   # glibc exports __cxa_atexit (atexit is a static stub)
        libc = ctypes.CDLL(None)
        libc.__cxa_atexit.argtypes = (ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p)
        libc.__cxa_atexit(ctypes.cast(hook, ctypes.c_void_p), None, None)
    return hook


def die_with_parent(parent: int) -> None:
    """Be killed when the parent dies (Linux ``PR_SET_PDEATHSIG``): a parent killed with SIGKILL
    leaves no simulation running on."""
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL), 0, 0, 0)     # PR_SET_PDEATHSIG = 1
    if os.getppid() != parent:
        os._exit(1)
