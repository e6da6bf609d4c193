"""The result store: a run's files streamed into its output folder, locked, and committed as one set.

    with ResultStore(out, plots=True) as store:          # locks out/, opens out/.wmr-run-<pid>/
        store.add_text("scenario.toml", text)
        res = simulate(plant, controller, ..., sink=store, keep=False)   # rows arrive chunk by chunk
        store.finish(res.status, res.meta)                # summary.json, plots; then the set replaces the old one

What it guarantees (issue 15):

* **Streaming.** :meth:`write` appends each chunk of rows to ``result.csv`` in the staging folder
  ``out/.wmr-run-<pid>/`` as it arrives (one ``os.write`` per chunk); the summary statistics
  (:class:`~orchestrate.results.summary.RunningSummary`) and the plot record
  (:class:`~orchestrate.results.decimate.Decimator`) are accumulated on the way, so the memory a run needs does not grow with its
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
with ``simulate`` and the studies; the files written in whole rows :mod:`orchestrate.results.append_file`;
the plot record :mod:`orchestrate.results.decimate`; the warm-up thread and the drawing of the
plots :mod:`orchestrate.results.plot_runner`. This module puts them together for one run.
"""

from __future__ import annotations

import contextlib
import json
import os
import threading
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from orchestrate.errors import WmrCosimError, first_line, signals_blocked
from orchestrate.results.csvfile import header_text, rows_bytes
from orchestrate.results.outdir import (LOCK_NAME, STAGING_PREFIX, FileKinds, OutputFolder, OutputLock,
                                        OutputLockedError, StaleRunWarning)
from orchestrate.results.append_file import AppendFile, ShortWrite, raw_bytes
from orchestrate.results.decimate import Decimator
from orchestrate.results.plot_runner import draw_plots, start_warming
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


class ResultStore:
    """A run's output folder: lock, staging folder, streamed CSV, summary and the commit (module docstring).

    Parameters
    ----------
    out_dir : path
        The output folder (created).
    plots : bool
        Write the PNG plots at :meth:`finish` (from the :class:`~orchestrate.results.decimate.Decimator` rows).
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
        self._streams: list[AppendFile] = []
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
            self._warming = start_warming()     # matplotlib's import while the run computes
        row_bytes = 8 * len(self.names)
        try:
            if "csv" in self.formats:
                self._streams.append(AppendFile(self.staging / "result.csv", rows_bytes))
                self._streams[-1].append(header_text(self.names).encode(), header=True)
            if "mat" in self.formats:
                self._streams.append(AppendFile(self.staging / RAW_RECORD, raw_bytes, row_bytes))
        except (OSError, ShortWrite) as exc:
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
            except ShortWrite as short:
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
        """The PNGs (and the animation) into the staging folder, in this process: each panel is drawn once and
        ``overview.png`` is composed of their pixels (:func:`~orchestrate.results.plot_runner.draw_plots`)."""
        files = draw_plots(res, self.staging, animate=self.animate, warming=self._warming)
        return {k: self.out / p.name for k, p in files.items()}

    def _commit(self) -> None:
        self._guard(self._folder.commit)


def _reason(exc: BaseException) -> str:
    exc = getattr(exc, "error", exc)
    return getattr(exc, "strerror", None) or first_line(exc)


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
