"""The rows a run's plots need, kept while the rows stream: the exact min/max envelope per pixel column.

    dec = Decimator(names, stop_time, expected_rows, setpoint)
    dec.update(chunk)                      # for every chunk the store is handed
    res = dec.result(SimulationResult, meta, status)

The result store (:class:`~orchestrate.results.store.ResultStore`) feeds it; the plots
(:mod:`orchestrate.results.plots`) draw from what it keeps.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from orchestrate.results.plot_layout import Layout, time_limits

__all__ = ["Decimator"]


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
        if self.limits is None:     # the time axes span [first time, stop time] (plot_axes.time_axis)
            t0 = float(rows[0, 0])
            self.limits = time_limits(t0, max(self.stop_time, t0))
        self.parts.append(rows[self.layout.envelope_rows(rows, self.names, self.setpoint, self.limits)])

    def result(self, record: type, meta: dict[str, Any], status: str):
        """The kept rows as a ``record`` (the result class, :class:`~orchestrate.results.result.SimulationResult`)."""
        data = np.concatenate(self.parts) if self.parts else np.zeros((0, len(self.names)))
        return record(self.names, data, meta, status)
