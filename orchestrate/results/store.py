"""The result store: a run's files streamed into its output folder, locked, and committed as one set.

    with ResultStore(out, plots=True) as store:          # locks out/, opens out/.wmr-run-<pid>/
        store.add_text("scenario.toml", text)
        res = simulate(plant, controller, ..., sink=store, keep=False)   # rows arrive chunk by chunk
        store.finish(res.status, res.meta)                # summary.json, plots; then the set replaces the old one

What it guarantees (issue 15):

* **Streaming.** :meth:`write` appends each chunk of rows to ``result.csv`` in the staging folder
  ``out/.wmr-run-<pid>/`` as it arrives (one ``os.write`` per chunk); the summary statistics
  (:class:`~orchestrate.results.summary.RunningSummary`) and the plot record
  (:class:`Decimator`) are accumulated on the way, so the memory a run needs does not grow with its
  stop time. A process killed with SIGKILL leaves that ``result.csv`` readable up to its last
  complete row (:func:`~orchestrate.results.csvfile.read_csv`), and the earlier run's files in
  ``out/`` untouched.
* **One set.** Nothing in ``out/`` changes until :meth:`finish`: it writes ``summary.json`` (``status``
  completed | failed | interrupted | terminated, ``rows`` = the rows in ``result.csv``, ``files``)
  into the staging folder, then commits the set (:meth:`~orchestrate.results.outdir.OutputFolder.commit`,
  with SIGINT, SIGTERM and SIGHUP held back): the earlier run's files are removed (its ``summary.json``
  first), the new ones renamed in (``summary.json`` last), the staging folder removed. Old and new
  files never mix.
* **Only its own files.** An earlier run's file is removed or replaced only if the set record
  ``out/.wmr-set.json`` proves it (a file of :data:`RUN_FILES` by name, regular, with the size and
  nanosecond time recorded when it was committed); ``summary.json``'s ``files`` list proves nothing.
  A folder holding unproven files at those names is refused before the run (one line naming them).
* **Always a summary.** Leaving the ``with`` block by an exception (a failure, a signal, a full
  disk) commits what was written, with the status that exception means, then re-raises.
* **Disk full** (``ENOSPC``, ``EFBIG`` under ``ulimit -f``): the CSV is cut back to its last complete
  row and :class:`StoreWriteError` names the folder (exit 2).
* **Lock.** ``out/.wmr-lock`` is held with ``flock`` while the store is open (released by the kernel
  even after SIGKILL; opened ``O_NOFOLLOW``, regular files only); a second run into the folder gets
  :class:`OutputLockedError` naming the folder and the other run (pid, start time, command line).
  The lock file is removed when the run ends (the lock is taken again if its file was replaced
  meanwhile, so removing it opens no race); a run killed by SIGKILL leaves it.
* **A killed run's leftovers.** A run killed with SIGKILL leaves its staging folder (the lock goes
  with the process, so it blocks nobody) and its name in the lock file. The next store opened on
  the folder -- holding the lock, so no live run is writing there -- removes that folder (only the
  files of a run in it) with one :class:`StaleRunWarning` line (the CLI prints
  ``wmr-cosim: warning: ...``): whose it was, how many complete rows its ``result.csv`` had, and
  where the last complete set is. A ``.wmr-run-*`` entry that no lock file names is not touched.

The folder machinery (lock, staging, record, commit) is :mod:`orchestrate.results.outdir`, shared
with ``simulate`` and the studies.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import threading
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from orchestrate.errors import HANDLED_SIGNALS, WmrCosimError, first_line, signals_blocked
from orchestrate.results.csvfile import header_text, rows_bytes
from orchestrate.results.outdir import (LOCK_NAME, STAGING_PREFIX, FileKinds, OutputFolder, OutputLock,
                                        OutputLockedError, StaleRunWarning)
from orchestrate.results.plot_layout import Layout, time_limits
from orchestrate.results.summary import RunningSummary, jsonable, status_word

__all__ = ["ResultStore", "OutputLockedError", "StoreWriteError", "StaleRunWarning", "Decimator", "LOCK_NAME", "STAGING_PREFIX",
           "RUN_FILES", "RUN_KINDS", "OutputLock"]

RAW_RECORD = "record.f64"
FORMATS = ("csv", "mat")

#: The files a run may leave in its folder (the set an earlier run's files are replaced as).
RUN_FILES = ("result.csv", "result.mat", "summary.json", "scenario.toml", "animation.gif", "animation.mp4",
             "overview.png", "path.png", "errors.png", "lyapunov.png", "commands.png", "oscillator.png",
             "torques.png", "motors.png")

#: A run's set for :class:`~orchestrate.results.outdir.OutputFolder`: ``summary.json`` renamed in last,
#: the raw record ``record.f64`` (the source of ``result.mat``) only in the staging folder.
RUN_KINDS = FileKinds.of_names(RUN_FILES, last="summary.json", scratch=(RAW_RECORD,))


class StoreFormatError(WmrCosimError, ValueError):
    """An unknown result format (not csv or mat)."""


class StoreConfigError(WmrCosimError, TypeError):
    """A result store set up to plot without the record class to draw from."""


class StoreWriteError(WmrCosimError, OSError):
    """A result file cannot be written (disk full, file size limit, I/O error); names the folder."""


class Decimator:
    """The rows a plot needs, in memory independent of the run length: the exact min/max envelope.

    Up to ``keep_all`` rows are kept as they are. Of a longer run (``expected_rows`` tells in advance)
    each chunk keeps, for every pixel column of every time axis the plots draw
    (:class:`~orchestrate.results.plot_layout.Layout`, time limits for ``[t0, stop_time]``), its first
    and last row and the rows of every drawn series' minimum and maximum (whole rows, in time order):
    a superset of each column's envelope over the whole run, so a curve drawn through them covers
    every column's true minimum and maximum -- no peak disappears. The columns are those of a run that
    reaches its stop time; the time axes of a run that failed early span only its rows, so there the
    kept rows are each planned column's extremes (coarser than the drawn pixels).
    """

    def __init__(self, names: Sequence[str], stop_time: float, expected_rows: int,
                 setpoint: Sequence[float] = (0.0, 0.0, 0.0), keep_all: int = 20000):
        self.names = tuple(names)
        self.thin = expected_rows > keep_all
        self.stop_time = float(stop_time)
        self.setpoint = tuple(float(v) for v in setpoint)
        self.layout = Layout.for_names(self.names)
        self.limits: tuple[float, float] | None = None
        self.parts: list[np.ndarray] = []

    def update(self, rows: np.ndarray) -> None:
        if len(rows) == 0:
            return
        if not self.thin:
            self.parts.append(np.array(rows))
            return
        if self.limits is None:     # the time axes span [first time, stop time] (plots._time_axis)
            t0 = float(rows[0, 0])
            self.limits = time_limits(t0, max(self.stop_time, t0))
        self.parts.append(rows[self.layout.envelope_rows(rows, self.names, self.setpoint, self.limits)])

    def result(self, record: type, meta: dict[str, Any], status: str):
        """The kept rows as a ``record`` (the result class, :class:`~orchestrate.results.result.SimulationResult`)."""
        data = np.concatenate(self.parts) if self.parts else np.zeros((0, len(self.names)))
        return record(self.names, data, meta, status)


class _ShortWrite(WmrCosimError):
    """Internal: a write stopped after ``rows`` complete rows (``error`` is the OSError)."""

    def __init__(self, rows: int, error: OSError):
        super().__init__(rows, error)
        self.rows, self.error = rows, error


class ResultStore:
    """A run's output folder: lock, staging folder, streamed CSV, summary and the commit (module docstring).

    Parameters
    ----------
    out_dir : path
        The output folder (created).
    plots : bool
        Write the PNG plots at :meth:`finish` (from the :class:`Decimator` rows).
    animate : bool
        Also write ``animation.gif``.
    chunk_rows : int
        Rows per chunk :func:`~orchestrate.cosim.master.simulate` hands to :meth:`write`.
    formats : sequence of ``"csv"``, ``"mat"``
        ``result.csv`` (streamed) and/or ``result.mat``: the MAT v4 result layout Dymola and
        OpenModelica write (``Aclass``, ``name``, ``description`` = the unit, ``dataInfo``,
        ``data_1``, ``data_2``; :func:`~orchestrate.results.reference_io.write_dymola_mat`), assembled
        at :meth:`finish` from the raw record streamed into the staging folder (so only writing the
        MAT file needs the record in memory).
    record : type
        The result class the plots are drawn from (:class:`~orchestrate.results.result.SimulationResult`,
        which imports this module: so it is handed in, not imported); needed with ``plots`` or ``animate``.
    """

    def __init__(self, out_dir: str | Path, *, plots: bool = True, animate: bool = False, chunk_rows: int = 4096,
                 formats: Sequence[str] = ("csv",), record: type | None = None):
        bad = [f for f in formats if f not in FORMATS]
        if bad or not formats:
            raise StoreFormatError(f"result formats are {', '.join(FORMATS)}, got {', '.join(formats) or 'none'}")
        if (plots or animate) and record is None:
            raise StoreConfigError("a result store that plots needs the record class (record=SimulationResult)")
        self.record = record
        self.out = Path(out_dir)
        self.plots, self.animate = plots, animate
        self.chunk_rows = int(chunk_rows)
        self._folder = OutputFolder(self.out, RUN_KINDS, note=_stale_note)
        self.formats = tuple(formats)
        self._streams: list[_AppendFile] = []
        self.names: tuple[str, ...] = ()
        self.meta: dict[str, Any] = {}
        self.acc: RunningSummary | None = None
        self.dec: Decimator | None = None
        self.files: dict[str, Path] = {}
        self.finished = False
        self._warming: threading.Thread | None = None

    @property
    def staging(self) -> Path:
        """The staging folder the set is written into (``out/.wmr-run-<pid>/``)."""
        return self._folder.staging

    # -- the with block -----------------------------------------------------------------
    def __enter__(self) -> "ResultStore":
        try:
            self._folder.open()
        except OSError as exc:
            if isinstance(exc, WmrCosimError):
                raise
            raise StoreWriteError(f"cannot write into output folder {self.out}: {exc.strerror or exc}") from exc
        return self

    def __exit__(self, etype, exc, tb) -> None:
        try:
            if exc is not None and not self.finished:
                self.finish(_status_of(exc), self.meta, plots=False)
        finally:
            self._close_files()
            self._folder.close()

    # -- what the run writes ----------------------------------------------------------------
    def add_text(self, name: str, text: str) -> Path:
        """Stage a text file of the set (e.g. ``scenario.toml``; a name of :data:`RUN_FILES`)."""
        if not RUN_KINDS.matches(name):
            raise StoreConfigError(f"{name!r} is not a file of a run's set ({', '.join(RUN_FILES)})")
        path = self.staging / name
        self._guard(lambda: path.write_text(text))
        self.files[Path(name).stem if name != "scenario.toml" else "scenario"] = self.out / name
        return path

    def start(self, names: Sequence[str], meta: dict[str, Any], expected_rows: int) -> None:
        """The run's columns and meta are known: open ``result.csv`` (header written) and, for
        ``result.mat``, the raw record ``record.f64`` it is assembled from at the end."""
        self.names, self.meta = tuple(names), meta
        self.acc = RunningSummary.for_meta(self.names, meta)
        self.dec = (Decimator(self.names, float(meta.get("stop_time", 0.0)), expected_rows, self.acc.setpoint)
                    if self.plots or self.animate else None)
        if self.dec is not None and self._warming is None:
            # matplotlib's import and first figure (~1 s) while the run computes: the engine and the
            # CSV formatter release the GIL, so the thread costs the run nothing on a second core
            self._warming = threading.Thread(target=_warm_plots, name="wmr-warm-plots", daemon=True)
            self._warming.start()
        row_bytes = 8 * len(self.names)
        try:
            if "csv" in self.formats:
                self._streams.append(_AppendFile(self.staging / "result.csv", rows_bytes))
                self._streams[-1].append(header_text(self.names).encode(), header=True)
            if "mat" in self.formats:
                self._streams.append(_AppendFile(self.staging / RAW_RECORD, _raw_bytes, row_bytes))
        except (OSError, _ShortWrite) as exc:
            raise StoreWriteError(f"cannot write the results into {self.out}: {_reason(exc)}") from None

    def write(self, rows: np.ndarray) -> None:
        """Append ``rows`` (the record's next rows) to the files; StoreWriteError if the disk refuses
        (each file then ends with the last row that fitted whole, and the summary counts the rows
        every file holds)."""
        if len(rows) == 0:
            return
        with signals_blocked():     # a chunk is written and counted whole, or not at all
            self._write(rows)

    def _write(self, rows: np.ndarray) -> None:
        for i, stream in enumerate(self._streams):
            try:
                stream.append(stream.encode(rows))
            except _ShortWrite as short:
                keep = short.rows
                for other in self._streams[:i]:     # the files written before took all rows: cut them back
                    other.cut_back(keep)
                self._count(rows[:keep])
                raise StoreWriteError(f"cannot write the results into {self.out}: {_reason(short.error)} "
                                      f"({self.acc.rows} rows written)") from short.error
        self._count(rows)

    def _count(self, rows: np.ndarray) -> None:
        self.acc.update(rows)
        if self.dec is not None:
            self.dec.update(rows)

    def _close_files(self) -> None:
        for stream in self._streams:
            stream.close()

    def _guard(self, fn):
        try:
            return fn()
        except OSError as exc:
            raise StoreWriteError(f"cannot write the results into {self.out}: {exc.strerror or exc}") from exc

    # -- the end ------------------------------------------------------------------------
    def finish(self, status: str, meta: dict[str, Any] | None = None, *, plots: bool | None = None) -> dict[str, Path]:
        """Close ``result.csv``, write ``summary.json`` (and the plots), commit the set into the folder.

        A signal during the plots stops them: the set is committed with status ``interrupted`` or
        ``terminated`` (the rows are all there) and the signal's exception is re-raised.
        """
        self.finished = True
        if meta is not None:
            self.meta = meta
        self._close_files()
        if self.acc is not None:
            self.files["csv"] = self.out / "result.csv"
        stopped: BaseException | None = None
        if (self.plots if plots is None else plots) and self.dec is not None and self.acc.rows > 1:
            try:
                res = self.dec.result(self.record, self.meta, status)
                res.totals = self.acc.summary(status, self.meta)   # the summary panel tells of every row
                self.files |= self._plot(res)
            except KeyboardInterrupt as exc:    # a plot may be half written: the set goes without plots
                stopped = exc
                status = f"{_status_of(exc)} while saving the plots (all {self.acc.rows} rows are in result.csv)"
                for p in self.staging.glob("*.png"):
                    p.unlink()
                self.files = {k: p for k, p in self.files.items() if p.suffix != ".png"}
        if "mat" in self.formats and self.acc is not None and self.acc.rows:
            self._guard(self._write_mat)
        with contextlib.suppress(FileNotFoundError):
            (self.staging / RAW_RECORD).unlink()
        summary = (self.acc.summary(status, self.meta) if self.acc is not None
                   else {"status": status_word(status), "status_detail": status, "rows": 0, "meta": self.meta})
        self.files["summary"] = self.out / "summary.json"
        summary["files"] = sorted({p.name for p in self.staging.iterdir()} | {"summary.json"})
        self._guard(lambda: (self.staging / "summary.json").write_text(json.dumps(jsonable(summary), indent=2) + "\n"))
        self._commit()
        if stopped is not None:
            raise stopped
        return self.files

    def _write_mat(self) -> None:
        from orchestrate.results.reference_io import write_dymola_mat
        from orchestrate.results.summary import UNITS

        raw = np.memmap(self.staging / RAW_RECORD, dtype=np.float64, mode="r").reshape(-1, len(self.names))
        write_dymola_mat(self.staging / "result.mat", raw[:, 0], {n: raw[:, j] for j, n in enumerate(self.names) if j},
                         descriptions={n: f"[{UNITS[n]}]" if n in UNITS else "" for n in self.names})
        self.files["mat"] = self.out / "result.mat"
        del raw

    def _plot(self, res) -> dict[str, Path]:
        """The PNGs (and the animation) into the staging folder, in this process: each panel is drawn
        once and ``overview.png`` is composed of their pixels (:func:`~orchestrate.results.plots.plot_result`)."""
        if self._warming is not None:
            self._warming.join()
        from orchestrate.results.plots import animate, plot_result

        files = plot_result(res, self.staging)
        if self.animate:
            files["animation"] = animate(res, self.staging / "animation.gif")
        return {k: self.out / p.name for k, p in files.items()}

    def _commit(self) -> None:
        self._guard(self._folder.commit)


def _warm_plots() -> None:
    """Import the plotting module and draw a first figure (a thread that takes no signals: they stay
    with the main thread, where :func:`~orchestrate.errors.signals_blocked` holds them back)."""
    signal.pthread_sigmask(signal.SIG_BLOCK, HANDLED_SIGNALS)
    try:
        from orchestrate.results.plots import warm_up

        warm_up()
    except Exception:       # noqa: BLE001 - the plots themselves report it, in the main thread
        pass


def _raw_bytes(rows: np.ndarray) -> bytes:
    return np.ascontiguousarray(rows, dtype=np.float64).tobytes()


def _reason(exc: BaseException) -> str:
    exc = getattr(exc, "error", exc)
    return getattr(exc, "strerror", None) or first_line(exc)


class _AppendFile:
    """A file of the staging folder written in whole rows: text lines (``row_bytes=None``) or raw
    float64 rows of ``row_bytes`` bytes. After a short write it ends with its last complete row."""

    def __init__(self, path: Path, encode, row_bytes: int | None = None):
        self.path, self.encode, self.row_bytes = path, encode, row_bytes
        self.fd: int | None = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        self.size = 0                       # bytes written, ending in a complete row
        self._last = (0, b"")               # (size before, data) of the last append

    def _end_of_rows(self, data: bytes, rows: int) -> int:
        """Bytes of ``data`` holding its first ``rows`` rows."""
        if self.row_bytes is not None:
            return rows * self.row_bytes
        at = 0
        for _ in range(rows):
            at = data.index(b"\n", at) + 1
        return at

    def append(self, data: bytes, header: bool = False) -> None:
        """Write ``data`` whole, or cut the file back to its last complete row and raise :class:`_ShortWrite`."""
        view, done = memoryview(data), 0
        try:
            while done < len(data):
                done += os.write(self.fd, view[done:])
        except OSError as exc:
            rows = (0 if header else done // self.row_bytes if self.row_bytes is not None
                    else data.count(b"\n", 0, done))
            keep = 0 if header else self._end_of_rows(data, rows)
            os.ftruncate(self.fd, self.size + keep)
            self.size += keep
            raise _ShortWrite(rows, exc) from exc
        self._last = (self.size, data)
        self.size += len(data)

    def cut_back(self, rows: int) -> None:
        """Keep only the first ``rows`` rows of the last append (another file could not take more)."""
        before, data = self._last
        self.size = before + self._end_of_rows(data, rows)
        os.ftruncate(self.fd, self.size)
        os.lseek(self.fd, self.size, os.SEEK_SET)

    def close(self) -> None:
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None


def _stale_note(folder: Path, out: Path) -> tuple[str, str]:
    """What a killed run's staging folder held (whose, its complete rows) and where the last complete set is."""
    pid = folder.name[len(STAGING_PREFIX):]
    alive = pid.isdigit() and _pid_alive(int(pid))
    who = f"run {pid} ({'that pid is now another process' if alive else 'no longer running'})"
    try:
        with open(folder / "result.csv", "rb") as f:
            lines = sum(block.count(b"\n") for block in iter(lambda: f.read(1 << 20), b""))
        rows = f"{max(lines - 1, 0)} complete rows in its result.csv"
    except OSError:
        rows = "no result.csv"
    try:
        earlier = json.loads((out / "summary.json").read_text())
        last = f"the last complete set in {out} is the earlier run's ({earlier.get('status')}, {earlier.get('rows')} rows)"
    except (OSError, ValueError, AttributeError):
        last = f"{out} holds no complete set"
    return f"{folder} was left by {who}, killed before it finished ({rows})", last


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _status_of(exc: BaseException) -> str:
    """The status line a store records for the exception that ended a run."""
    if isinstance(exc, KeyboardInterrupt):
        return getattr(exc, "word", "interrupted")
    result = getattr(exc, "result", None)
    if isinstance(getattr(result, "status", None), str):
        return result.status
    return f"failed: {first_line(exc)}"
