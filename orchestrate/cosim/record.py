"""The record of a run: its column layout, the row checks both loops share (the Python loops of
:mod:`orchestrate.cosim.loops` and the C loop of :mod:`orchestrate.cosim.native_loop`), and the rows
complete and handed to the sink (:class:`RecordRows`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from orchestrate.errors import WmrCosimError, signals_blocked

__all__ = ["NonFiniteError", "check_row", "Layout", "column_index", "RecordRows", "record_rows",
           "record_buffer"]


class NonFiniteError(WmrCosimError, ArithmeticError):
    """A recorded value, or the plant's state, is NaN or infinite."""


def check_row(row: np.ndarray, names: tuple[str, ...], t: float) -> None:
    """Raise :class:`NonFiniteError` naming the non-finite columns of ``row`` (time ``t``).

    Called when the row's sum is not finite: a NaN/Inf entry, or -- harmlessly -- finite entries
    whose sum overflows (then nothing is raised).
    """
    if not np.all(np.isfinite(row)):
        bad = [names[i] for i in np.flatnonzero(~np.isfinite(row))]
        raise NonFiniteError(f"non-finite value in {', '.join(bad)} at t = {t:.6g} s")


@dataclass
class Layout:
    """Column layout of the record: time, plant outputs, controller signals."""

    names: tuple[str, ...]
    meas_idx: np.ndarray | slice   # plant-output indices of the controller's measured roles
    cmd_perm: np.ndarray | slice   # controller-command indices in plant input order
    n_out: int
    n_sig: int


def column_index(idx: list[int]) -> np.ndarray | slice:
    """A slice (a view, no copy) when the indices are consecutive, else an index array."""
    if not idx:
        return slice(0, 0)
    if idx == list(range(idx[0], idx[0] + len(idx))):
        return slice(idx[0], idx[0] + len(idx))
    return np.array(idx)



class RecordRows:
    """How many record rows are complete (``n``), the chunks handed to the sink, and the progress
    display every 50 rows (``tick(t)``, or None). Row ``i`` lives in ``data[i % len(data)]``: the
    whole record, or a ring of one chunk (``len(data) == sink.chunk_rows``) that :meth:`flush`
    empties into the sink each time it is full; call :meth:`flush` once more at the end."""

    __slots__ = ("n", "_tick", "data", "sink", "flushed", "chunk", "broken", "live")

    def __init__(self, tick, data: np.ndarray, sink):
        self.n, self._tick, self.data, self.sink, self.flushed = 0, tick, data, sink, 0
        self.chunk = min(len(data), sink.chunk_rows) if sink is not None else len(data) + 1
        self.broken = False
        self.live = None        # the sink's live slots (:class:`_LiveRecordRows`)

    def row_done(self, i: int, t: float) -> None:
        """Row ``i`` (time ``t``) is complete."""
        self.n = i + 1
        if self.n - self.flushed >= self.chunk:
            self.flush()
        if self._tick is not None and i % 50 == 0:
            self._tick(t)

    def rows_done(self, n: int, t: float) -> None:
        """Rows ``0 .. n-1`` are complete, the last at time ``t`` (the native loop, once per chunk)."""
        self.n = n
        if self.n - self.flushed >= self.chunk:
            self.flush()
        if self._tick is not None:
            self._tick(t)

    def flush(self) -> None:
        """Hand the complete rows not yet handed to the sink (they never wrap around the buffer)."""
        if self.sink is None or self.broken or self.n == self.flushed:
            return
        a = self.flushed % len(self.data)
        with signals_blocked():     # a signal now would leave rows written but not counted: it waits
            try:
                self.sink.write(self.data[a:a + self.n - self.flushed])
            except BaseException:
                self.broken = True      # the sink failed: not again from the failure path
                raise
            self.flushed = self.n

    def close(self) -> None:
        if self._tick is not None:
            self._tick(None)


class _LiveRecordRows(RecordRows):
    """:class:`RecordRows` that also keeps the sink's live slot 0 at the rows complete (a sink with
    ``live``, :class:`RecordSink`): a separate class, so a run into any other sink pays nothing for it."""

    __slots__ = ()

    def __init__(self, tick, data: np.ndarray, sink):
        super().__init__(tick, data, sink)
        self.live = memoryview(sink.live).cast("B").cast("q")

    def row_done(self, i: int, t: float) -> None:
        self.n = n = i + 1
        self.live[0] = n
        if n - self.flushed >= self.chunk:
            self.flush()
        if self._tick is not None and i % 50 == 0:
            self._tick(t)

    def rows_done(self, n: int, t: float) -> None:
        self.live[0] = n
        super().rows_done(n, t)


def record_rows(tick, data: np.ndarray, sink) -> RecordRows:
    """The :class:`RecordRows` of a run into ``sink``: one that keeps the sink's live slots if it has them.

    Parameters
    ----------
    tick : callable or None
        The progress display (see :class:`RecordRows`).
    data : ndarray
        The record's buffer (:func:`record_buffer`).
    sink : RecordSink or None

    Returns
    -------
    RecordRows
    """
    return (_LiveRecordRows if getattr(sink, "live", None) is not None else RecordRows)(tick, data, sink)


def record_buffer(sink, rows: int, cols: int) -> np.ndarray:
    """The NaN-filled ``(rows, cols)`` float64 array a run records into: the sink's own when it has
    ``record_buffer`` (memory another process can read, :class:`RecordSink`), else a new one.

    Parameters
    ----------
    sink : RecordSink or None
    rows, cols : int
        The buffer's rows (the whole record or one chunk) and the record's columns.

    Returns
    -------
    ndarray
    """
    make = getattr(sink, "record_buffer", None)
    return make(rows, cols) if make is not None else np.full((rows, cols), np.nan)

