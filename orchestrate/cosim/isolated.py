"""A run in a child process: an FMU that hangs, crashes or calls ``exit()`` cannot take the run with it.

    res = simulate_isolated(plant, controller, stop_time=20.0, step=1e-3, sink=store, keep=False)

:func:`simulate_isolated` takes the arguments of :func:`~orchestrate.cosim.master.simulate` and gives
its result and its exceptions; :func:`run_isolated` does the same for any function that streams a
record into a sink (the compiled engine of ``run``). The simulation -- master, plant and controller
-- runs in a child forked for the run; this process keeps the sink (the result store, its files and
its lock) and receives the rows in the chunks the master hands its sink. The ``wmr-cosim`` commands
``run`` and ``simulate`` run this way; a script calling :func:`~orchestrate.scenario.run.run_scenario`
or :func:`~orchestrate.cosim.open_loop.simulate_fmu` chooses with ``isolate=True``.

What it guarantees (issue 26):

* **Signals.** SIGINT, SIGTERM and SIGHUP here are relayed to the child, which stops as ``simulate``
  does (its rows handed over, its report sent). A child stuck inside an FMU call, where no Python
  signal handler can run, gets :data:`GRACE` seconds, is asked for its Python stack (SIGUSR1,
  :mod:`faulthandler`) and is killed; the run ends interrupted or terminated with every row it
  completed and one line naming the FMU and the FMI function it did not return from.
* **Crashes.** A child that dies from a signal (SIGSEGV, SIGABRT, ...) or ends without its report (an
  FMU calling ``exit()``) ends the run as a :class:`~orchestrate.cosim.master.SimulationError`
  (status failed) with every row it completed and one line naming the FMU and the FMI function:
  ``faulthandler`` writes the child's Python stack on a fatal signal, a C ``atexit`` hook writes it
  when the FMU calls ``exit()``, and :func:`~orchestrate.plant.fmi_calls.fmi_function_in` (or, for
  the native loop, its live call slot) reads the function off it. The extracted FMU folder belongs to
  this process (the child leaves by ``os._exit``), so nothing is left in TMPDIR.
* **Rows.** The record's buffer (one chunk, as ``simulate(keep=False)`` uses it) lives in memory
  shared with the child (a ``memfd``), and a shared slot holds the rows complete (kept by the
  master's :class:`~orchestrate.cosim.master.RecordRows` row by row, by the C loop row by row): the
  rows of a chunk the child could not hand over are read from there.

What it costs: one ``fork`` per run (about 10 ms with the child's start; with its copy-on-write page
faults and its own load of the FMU's library, +20 ms on the default ``run`` and +40 to +75 ms on a
500-row ``simulate``, measured on a loaded machine) and, per row, one store of the row count into
shared memory; the rows cross a pipe once per chunk (4096 rows). No FMI call pays anything (the stack is
only read when something went wrong). ``benchmarks/bench_isolated.py`` measures it.
"""

from __future__ import annotations

import contextlib
import mmap
import os
import pickle
import select
import signal
import sys
import time
from pathlib import Path
from typing import Any, Callable, NoReturn

import numpy as np

from orchestrate.cosim import isolated_child
from orchestrate.cosim.isolated_child import (DUMP_SIGNAL, END, EXIT_MARK, FAIL, HEAD, IN_MAPPING, ROWS, RING_COLS,
                                              RING_ROWS, RING_WHERE, START, child_main)
from orchestrate.cosim.master import SimulationConfigError, SimulationError, SimulationInterrupted, simulate
from orchestrate.cosim.native_loop import native_call_name
from orchestrate.errors import SignalReceived, WmrCosimError, first_line, signals_blocked
from orchestrate.plant.fmi_calls import Frame, fmi_function_in, parse_stack
from orchestrate.results.result import SimulationResult

__all__ = ["simulate_isolated", "run_isolated", "SimulationProcessError", "GRACE", "DUMP_SIGNAL"]

#: Seconds a child has to stop after a relayed signal before it is killed.
GRACE = 0.5
#: Seconds the child's stack dump may take before the child is killed anyway.
_DUMP_WAIT = 0.2
#: Rows per chunk without a sink (the result store's default).
_CHUNK_ROWS = 4096

# The shared page of int64 slots (its slots: orchestrate.cosim.isolated_child).
_PAGE = mmap.PAGESIZE
#: Columns the shared mapping made before the fork holds at least (a wider record uses a memfd).
_MIN_COLUMNS = 64
_F_SETPIPE_SZ = 1031          # Linux fcntl: a pipe of 1 MiB holds a whole chunk


class SimulationProcessError(WmrCosimError, RuntimeError):
    """The simulation process ended before its first row, or could not be started."""


def simulate_isolated(plant, controller, *, sink=None, keep: bool = True, progress=False,
                      **options: Any) -> SimulationResult:
    """:func:`~orchestrate.cosim.master.simulate` in a child process (module docstring).

    Parameters
    ----------
    plant, controller :
        As for ``simulate``; the plant is opened (extracted) here and initialized in the child.
        The ``plant`` object here is not advanced: its FMU instance lives and ends in the child.
    sink : RecordSink or None
        Receives the rows here, in the chunks ``simulate`` hands its sink.
    keep : bool
        The whole record in the result (gathered here from the chunks), else its last row.
    progress : bool or callable
        ``True``: the tqdm bar (drawn by the child on stderr); a callable is called here with the
        time of the last row of each chunk.
    **options :
        The other keywords of ``simulate`` (``stop_time``, ``step``, ``mode``, ...).

    Returns
    -------
    SimulationResult
        As ``simulate``.

    Raises
    ------
    SimulationError
        As ``simulate``, and for a crash or an ``exit()`` inside the FMU (status failed).
    SimulationInterrupted
        A signal stopped the run (also when the FMU did not return: its process was killed).
    SimulationProcessError
        The child ended before its first row, or could not be started.
    """
    if not keep and sink is None:
        raise SimulationConfigError("keep=False needs a sink to receive the rows")
    in_child = bool(progress) and not callable(progress)

    def work(proxy) -> SimulationResult:
        return simulate(plant, controller, sink=proxy, keep=False, progress=in_child, **options)
    columns = 1 + len(plant.output_roles) + len(controller.signal_names)     # time, outputs, signals
    try:
        return run_isolated(work, sink=sink, keep=keep, fmu=plant.path.name,
                            fmi3=str(plant.fmi_version).startswith("3"),
                            progress=progress if callable(progress) else None, columns=columns,
                            bar=in_child)
    finally:
        plant.close()


def run_isolated(work: Callable[[Any], SimulationResult], *, sink=None, keep: bool = True, fmu: str = "the FMU",
                 fmi3: bool = False, progress: Callable[[float], None] | None = None,
                 columns: int | None = None, bar: bool = False) -> SimulationResult:
    """``work(proxy)`` in a forked child, the rows it streams into ``proxy`` handed to ``sink`` here.

    Parameters
    ----------
    work : callable
        Runs the simulation into the sink it is given (a :class:`~orchestrate.cosim.master.RecordSink`
        with ``record_buffer`` and ``live``) and returns its result (status and meta; its rows are
        the ones it streamed); it raises as ``simulate`` does.
    sink : RecordSink or None
        Receives ``start`` and the chunks here.
    keep : bool
        Gather every row into the result (else the last row only).
    fmu : str
        The FMU's name, for the one-line reports.
    fmi3 : bool
        The FMU is an FMI 3 one (names its functions).
    progress : callable or None
        Called here with the time of the last row of each chunk.
    columns : int or None
        The record's columns, if known: the shared buffer is mapped before the fork for them (an
        anonymous mapping, which no file size limit applies to); a wider record gets a ``memfd``.
    bar : bool
        ``work`` draws a progress bar on stderr: a child that ends without closing it (killed,
        crashed) leaves its line, which is cleared on a terminal before the one-line report.

    Returns
    -------
    SimulationResult
        The record (``keep``) or its last row, with ``work``'s status and meta.
    """
    run = _Run(sink, keep, fmu, fmi3, progress, max(columns or 0, _MIN_COLUMNS))
    run.bar = bar
    for stream in (sys.stdout, sys.stderr):     # not written twice by the child
        with contextlib.suppress(Exception):
            stream.flush()
    parent = os.getpid()
    try:
        pid = os.fork()
    except OSError as exc:
        run.close()
        raise SimulationProcessError(f"cannot start the simulation process: {exc.strerror or exc}") from None
    if pid == 0:
        child_main(work, run, parent)
    run.pid = pid
    try:
        return run.relay()
    finally:
        run.close()


class _Run:
    """This process's side of an isolated run: the shared memory, the pipe, the child and what it sent."""

    def __init__(self, sink, keep: bool, fmu: str, fmi3: bool, progress, columns: int):
        self.sink, self.keep, self.fmu, self.fmi3, self.progress = sink, keep, fmu, fmi3, progress
        self.chunk_rows = int(getattr(sink, "chunk_rows", _CHUNK_ROWS))
        self.page = mmap.mmap(-1, _PAGE)                         # MAP_SHARED: the child writes, we read
        self.slots = memoryview(self.page).cast("q")
        self.mapping = mmap.mmap(-1, self.chunk_rows * columns * 8)   # pages cost only once touched
        self.ring_fd = os.memfd_create("wmr-record", os.MFD_CLOEXEC)
        self.stack_fd = os.memfd_create("wmr-stack", os.MFD_CLOEXEC)
        self.rfd, self.wfd = os.pipe2(os.O_CLOEXEC)
        with contextlib.suppress(OSError):
            import fcntl

            fcntl.fcntl(self.wfd, _F_SETPIPE_SZ, 1 << 20)
        self.pid = 0
        self.head = bytearray(HEAD.size)          # the message being received: its header,
        self.payload: np.ndarray | None = None     # then its payload,
        self.got = 0                               # bytes of the one or the other read so far
        self.kind = b""
        self.eof = False
        self.names: tuple[str, ...] | None = None
        self.meta: dict[str, Any] = {}
        self.received = 0
        self.parts: list[np.ndarray] = []
        self.last: np.ndarray | None = None
        self.final: tuple[bytes, Any] | None = None
        self.signum: int | None = None
        self.killed = False
        self.sink_error: BaseException | None = None
        self.sink_started = False
        self.exit_status: int | None = None
        self.bar = False

    # -- the parent's loop ---------------------------------------------------------------------
    def relay(self) -> SimulationResult:
        """Receive until the child's report (or its end); relay a signal; reap; the outcome."""
        os.close(self.wfd)
        self.wfd = -1
        try:
            try:
                self._receive(None)
            except KeyboardInterrupt as exc:
                self._stop(getattr(exc, "signum", signal.SIGINT))
            if self.sink_error is not None:
                self._kill()
            with signals_blocked():
                self._reap()
                self._recover_rows()
            if self.bar and self.final is None:          # the child's bar was left on the terminal
                with contextlib.suppress(Exception):
                    if sys.stderr.isatty():
                        sys.stderr.write("\r\x1b[K")
                        sys.stderr.flush()
        except BaseException:
            self._kill()
            raise
        return self._outcome()

    def _receive(self, deadline: float | None) -> None:
        """Handle the child's messages until its report, the end of the pipe, a sink error or ``deadline``
        (None: block)."""
        while self.final is None and not self.eof and self.sink_error is None:
            left = None if deadline is None else deadline - time.monotonic()
            if left is not None and left <= 0:
                return
            if not select.select([self.rfd], [], [], left)[0]:      # a signal may stop the wait here
                return
            with signals_blocked():     # but not between the read and the bookkeeping of what it read
                self._read_some()

    def _read_some(self) -> None:
        """One read from the pipe into the message being received (its header, then its payload,
        read straight into the array it becomes); a complete message is handled. Called with the
        signals blocked (a chunk is written to the sink and counted, or neither)."""
        target = self.head if self.payload is None else self.payload
        n = os.readv(self.rfd, [memoryview(target)[self.got:]])
        if n == 0:
            self.eof = True             # a message cut short (the child died writing it) is dropped
            return
        self.got += n
        if self.payload is None and self.got == len(self.head):
            self.kind, size = HEAD.unpack(self.head)
            self.payload, self.got = np.empty(size, dtype=np.uint8), 0
        if self.payload is not None and self.got == len(self.payload):
            kind, payload = self.kind, self.payload
            self.payload, self.got = None, 0
            self._handle(kind, payload)

    def _handle(self, kind: bytes, payload: np.ndarray) -> None:
        if kind == START:
            self.names, self.meta, expected = pickle.loads(payload)
            self.sink_started = self._to_sink(lambda: self.sink.start(self.names, self.meta, expected))
        elif kind == ROWS:
            self._deliver(payload.view(np.float64).reshape(-1, len(self.names)))
        else:
            self.final = (kind, pickle.loads(payload))

    def _to_sink(self, call) -> bool:
        if self.sink is None:
            return True
        try:
            call()
            return True
        except Exception as exc:    # noqa: BLE001 -- the run ends with it (see _outcome)
            self.sink_error = exc
            return False

    def _deliver(self, rows: np.ndarray) -> None:
        """Rows that follow the ones received: to the sink, counted, kept."""
        if len(rows) == 0 or not self._to_sink(lambda: self.sink.write(rows)):
            return
        self.received += len(rows)
        self.last = rows[-1].copy()
        if self.keep:
            self.parts.append(rows)     # an array of its own (a message's payload, or copied from the buffer)
        if self.progress is not None:
            self.progress(float(rows[-1, 0]))

    def _stop(self, signum: int) -> None:
        """A signal here: relay it, take what the child sends for :data:`GRACE` s, then dump and kill it."""
        self.signum = signum
        with contextlib.suppress(ProcessLookupError):
            os.kill(self.pid, signum)
        with contextlib.suppress(KeyboardInterrupt):   # a second signal meanwhile: already stopping
            with signals_blocked():
                self._receive(time.monotonic() + GRACE)
                if self.final is None and not self.eof and self._alive():
                    self._dump_stack()
                    self._kill()

    def _dump_stack(self) -> None:
        """Ask the child for its Python stack (written into the stack file) and wait until it is there."""
        before = os.fstat(self.stack_fd).st_size
        with contextlib.suppress(ProcessLookupError):
            os.kill(self.pid, DUMP_SIGNAL)
        end, size, stable = time.monotonic() + _DUMP_WAIT, before, 0
        while time.monotonic() < end and stable < 3:
            time.sleep(0.005)
            now = os.fstat(self.stack_fd).st_size
            stable = stable + 1 if now == size and now > before else 0
            size = now

    def _alive(self) -> bool:
        if self.exit_status is not None:
            return False
        pid, status = os.waitpid(self.pid, os.WNOHANG)
        if pid:
            self.exit_status = status
        return not pid

    def _kill(self) -> None:
        if self.pid and self._alive():
            with contextlib.suppress(ProcessLookupError):
                os.kill(self.pid, signal.SIGKILL)
            self.killed = True

    def _reap(self) -> None:
        """Wait for the child (killed if it does not end within :data:`GRACE` s of its report), then read
        what is left in the pipe."""
        end = time.monotonic() + GRACE
        while self._alive():
            if time.monotonic() > end:
                self._kill()
                self.exit_status = os.waitpid(self.pid, 0)[1]
                break
            time.sleep(0.002)
        if not self.eof:
            os.set_blocking(self.rfd, False)
            with contextlib.suppress(BlockingIOError):
                while self.final is None and self.sink_error is None and not self.eof:
                    self._read_some()

    def _recover_rows(self) -> None:
        """Rows the child completed but did not hand over (it was killed or crashed): from the shared buffer."""
        live, cap, cols = self.slots[0], self.slots[RING_ROWS], self.slots[RING_COLS]
        if self.names is None or self.sink_error is not None or live <= self.received or not cap:
            return
        if cols != len(self.names) or live - self.received > cap:
            return                  # not a buffer this record's rows can be read from
        a = self.received % cap
        if self.slots[RING_WHERE] == IN_MAPPING:
            data = np.frombuffer(self.mapping, dtype=np.float64, count=cap * cols).reshape(cap, cols)
            self._deliver(np.array(data[a:a + live - self.received]))
            del data
            return
        with mmap.mmap(self.ring_fd, cap * cols * 8, prot=mmap.PROT_READ) as ring:
            data = np.frombuffer(ring, dtype=np.float64).reshape(cap, cols)
            self._deliver(np.array(data[a:a + live - self.received]))
            del data

    # -- the outcome ---------------------------------------------------------------------------------
    def _result(self, status: str, meta: dict | None = None) -> SimulationResult:
        names = self.names or ("time",)
        if self.keep and self.parts:
            data = np.concatenate(self.parts)
        elif self.last is not None:
            data = self.last.reshape(1, -1)
        else:
            data = np.zeros((0, len(names)))
        return SimulationResult(names, data, self.meta if meta is None else meta, status)

    def _t_last(self) -> float:
        return float(self.last[0]) if self.last is not None else 0.0

    def _outcome(self) -> SimulationResult:
        if self.sink_error is not None:
            if not self.sink_started:       # as simulate: an error of sink.start is raised as it is
                raise self.sink_error
            msg = first_line(self.sink_error)
            raise SimulationError(msg, self._result(f"failed: {msg}")) from self.sink_error
        kind, report = self.final if self.final is not None else (None, {})
        if self.signum is not None:
            return self._interrupted(report)
        if kind == END:
            return self._result(report["status"], report["meta"])
        if kind == FAIL:
            raise self._rebuilt(report)
        raise self._ended_early()

    def _interrupted(self, report: dict) -> NoReturn:
        word = SignalReceived(self.signum).word
        status = f"{word} at t = {self._t_last():.6g} s"
        msg = f"{status}; {self.received} rows kept"
        if self.killed:
            fn, where = self._where()
            stuck = (f"{self.fmu} did not return from {fn}" if fn else
                     f"the simulation did not stop{f' ({where})' if where else ''}")
            msg += f" ({stuck} within {GRACE:g} s of the signal: its process was killed)"
        raise SimulationInterrupted(msg, self._result(status, report.get("meta")), self.signum)

    def _rebuilt(self, report: dict) -> BaseException:
        """The exception the child reported, raised here."""
        meta = report.get("meta")
        if report["kind"] == "simulation":
            res = self._result(report["status"], meta)
            if report["signum"] is not None:
                exc = SimulationInterrupted(report["message"], res, report["signum"])
            else:
                exc = SimulationError(report["message"], res)
        elif report["kind"] == "signal":     # stopped by a signal sent to it, not relayed from here
            word = SignalReceived(report["signum"]).word
            status = f"{word} at t = {self._t_last():.6g} s"
            exc = SimulationInterrupted(f"{status}; {self.received} rows kept", self._result(status, meta),
                                        report["signum"])
        else:
            exc = report.get("exception")
            if not isinstance(exc, BaseException):
                exc = SimulationError(f"{report['class']}: {report['message']}", self._result(
                    f"failed: {report['class']}: {report['message']}", meta))
        with contextlib.suppress(AttributeError):
            exc.add_note(f"raised in the simulation process:\n{report.get('traceback', '')}")
        return exc

    def _ended_early(self) -> BaseException:
        """The child died from a signal or exited without its report: one line naming the FMU and function."""
        status = self.exit_status or 0
        fn, where = self._where()
        at = f"after t = {self._t_last():.6g} s" if self.last is not None else "before the first row"
        text = self._stack_text()
        if os.WIFSIGNALED(status):
            sig = os.WTERMSIG(status)
            how = f"{signal.Signals(sig).name}: {signal.strsignal(sig)}"
            msg = (f"{self.fmu} crashed in {fn} ({how}) {at}" if fn else
                   f"the simulation process of {self.fmu} crashed ({how}){f' in {where}' if where else ''} {at}")
        else:
            code = os.WEXITSTATUS(status) if os.WIFEXITED(status) else status
            if EXIT_MARK.decode() in text:
                msg = (f"{self.fmu} called exit({code}) in {fn} {at}" if fn else
                       f"{self.fmu} or a library called exit({code}){f' in {where}' if where else ''} {at}")
            else:
                msg = f"the simulation process of {self.fmu} ended (exit code {code}) without its report {at}"
            msg += ": the run is not complete"
        if self.names is None:
            return SimulationProcessError(msg)
        return SimulationError(msg, self._result(f"failed: {msg}"))

    def _stack_text(self) -> str:
        size = os.fstat(self.stack_fd).st_size
        return os.pread(self.stack_fd, size, 0).decode("utf-8", "replace") if size else ""

    def _where(self) -> tuple[str | None, str | None]:
        """``(FMI function, innermost frame)`` the child was in when it crashed, exited or was stopped."""
        frames = [f for f in parse_stack(self._stack_text()) if not _is_here(f)]
        slot = int(self.slots[1])
        where = f"{frames[0][2]}, {Path(frames[0][0]).name}:{frames[0][1]}" if frames else None
        if not frames or Path(frames[0][0]).name == "native_loop.py":
            return native_call_name(slot, self.fmi3), where
        return fmi_function_in(frames, self.fmi3), where

    def close(self) -> None:
        if self.pid and self.exit_status is None:      # never leave the child running or a zombie
            self._kill()
            with contextlib.suppress(ChildProcessError):
                self.exit_status = os.waitpid(self.pid, 0)[1]
        for fd in (self.rfd, self.wfd, self.ring_fd, self.stack_fd):
            if fd >= 0:
                with contextlib.suppress(OSError):
                    os.close(fd)
        self.rfd = self.wfd = self.ring_fd = self.stack_fd = -1
        self.slots.release()
        self.page.close()
        self.mapping.close()



def _is_here(frame: Frame) -> bool:
    """Whether a frame is this module's or the child's (the atexit hook that took the stack, the child's
    own frames)."""
    return Path(frame[0]).resolve() in (Path(__file__).resolve(), Path(isolated_child.__file__).resolve())

