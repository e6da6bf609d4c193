"""The result of one co-simulation run: time plus named signals, SI units.

    res = simulate(plant, controller, ...)
    res["theta"], res.time                   # numpy arrays by column name
    res.save("results/default")              # result.csv, summary.json (+ plots)

In the spirit of python-control's ``TimeResponseData``: one object, arrays by name,
methods that write and plot it. One row per communication point.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from orchestrate.errors import WmrCosimError
from orchestrate.results.csvfile import header_text, read_csv, rows_bytes
from orchestrate.results.summary import SETTLING_HEADING, SETTLING_POSITION, RunningSummary, jsonable

#: Rows formatted per write.
_CHUNK = 4096

__all__ = ["ColumnError", "SimulationResult", "SETTLING_POSITION", "SETTLING_HEADING", "settling_time", "fitted_rate"]

def settling_time(time: np.ndarray, position_error: np.ndarray, heading_error: np.ndarray,
                  position_band: float = SETTLING_POSITION, heading_band: float = SETTLING_HEADING) -> float | None:
    """First time after which ``|position error| <= position_band`` and ``|heading error| <= heading_band``
    hold to the end of the run (s); ``None`` if the run ends outside the band."""
    inside = (np.abs(position_error) <= position_band) & (np.abs(heading_error) <= heading_band)
    if len(inside) == 0 or not inside[-1]:
        return None
    outside = np.flatnonzero(~inside)
    return float(time[0] if len(outside) == 0 else time[outside[-1] + 1])


def fitted_rate(time: np.ndarray, magnitude: np.ndarray, floor: float = 1e-300) -> float:
    """Least-squares decay rate β1 (1/s) of ``magnitude ≈ β0·exp(-β1 t)`` over the samples above ``floor``."""
    keep = np.isfinite(magnitude) & (magnitude > floor)
    if keep.sum() < 2:
        return float("nan")
    slope = np.polyfit(time[keep], np.log(magnitude[keep]), 1)[0]
    return float(-slope)


class ColumnError(WmrCosimError, KeyError):
    """A result has no column of that name (a ``KeyError``, as for a mapping)."""


@dataclass
class SimulationResult:
    """Time and named signals of one run.

    ``data`` has one row per communication point and one column per name in
    ``names`` (``names[0] == "time"``). ``meta`` holds what produced it (plant,
    controller, gains, setpoint, mode, step) and ``status`` is ``"completed"`` or the
    one-line reason the run stopped early.

    Attributes
    ----------
    names : tuple of str
        The column names, ``"time"`` first.
    data : ndarray
        ``(rows, len(names))``, SI units.
    meta : dict
        What produced the record.
    status : str
        ``"completed"``, or why the run stopped.
    totals : dict or None
        The whole record's summary when the rows were streamed to disk (``run_scenario(keep=False)``).
    """

    names: tuple[str, ...]
    data: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)
    status: str = "completed"
    #: The summary of the whole record when the rows were streamed to disk instead of kept
    #: (``run_scenario(keep=False)``); :meth:`summary` returns it.
    totals: dict[str, Any] | None = None

    def __post_init__(self) -> None:
        self._index = {n: i for i, n in enumerate(self.names)}

    # -- access ---------------------------------------------------------------------
    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.data[:, self._index[name]]
        except KeyError:
            raise ColumnError(f"no column {name!r}; columns: {', '.join(self.names)}") from None

    def __contains__(self, name: str) -> bool:
        return name in self._index

    def __len__(self) -> int:
        return self.data.shape[0]

    @property
    def time(self) -> np.ndarray:
        return self["time"]

    @property
    def setpoint(self) -> np.ndarray:
        return np.asarray(self.meta.get("setpoint", (0.0, 0.0, 0.0)), dtype=float)

    def errors(self) -> dict[str, np.ndarray]:
        """Pose errors (7) ``x_err, y_err, theta_err`` and the position error norm (m, rad).

        Returns
        -------
        dict of str to ndarray
            ``x_err, y_err, theta_err, position_err`` per row.
        """
        sp = self.setpoint
        ex, ey, et = self["x"] - sp[0], self["y"] - sp[1], self["theta"] - sp[2]
        return {"x_err": ex, "y_err": ey, "theta_err": et, "position_err": np.hypot(ex, ey)}

    # -- summary ----------------------------------------------------------------------
    def summary(self) -> dict[str, Any]:
        """Final errors, settling time to 1 cm and 1°, peak |v| and |ω|, decay rate (:class:`RunningSummary`
        over the whole record: the numbers a streamed run writes into summary.json).

        Returns
        -------
        dict
            The ``summary.json`` entries (``totals`` when the rows were streamed).
        """
        if self.totals is not None:
            return self.totals
        acc = self.running_summary()
        acc.update(self.data)
        return acc.summary(self.status, self.meta)

    def running_summary(self) -> RunningSummary:
        """An empty :class:`RunningSummary` for this result's columns, setpoint and decay floor.

        Returns
        -------
        RunningSummary
            To be fed the rows chunk by chunk.
        """
        return RunningSummary.for_meta(self.names, self.meta)

    # -- files ------------------------------------------------------------------------
    def to_csv(self, path: str | Path) -> Path:
        """Write one row per communication point, header = column names (SI units); see
        :mod:`orchestrate.results.csvfile` for the format.

        Parameters
        ----------
        path : str or Path
            The CSV file (replaced whole; a link, FIFO or device as ``textfile`` handles them).

        Returns
        -------
        Path
            ``path``.
        """
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "wb") as f:
            f.write(header_text(self.names).encode())
            for i in range(0, len(self.data), _CHUNK):
                f.write(rows_bytes(self.data[i:i + _CHUNK]))
        return path

    @classmethod
    def from_csv(cls, path: str | Path, meta: dict[str, Any] | None = None) -> "SimulationResult":
        """Read a file written by :meth:`to_csv` (or streamed by a run: up to its last complete row).

        Parameters
        ----------
        path : str or Path
            The CSV file.
        meta : dict, optional
            The metadata to attach (e.g. from the run's ``summary.json``).

        Returns
        -------
        SimulationResult
        """
        names, data = read_csv(path)
        return cls(names, data, meta or {})

    def save(self, out_dir: str | Path, plots: bool = True) -> dict[str, Path]:
        """Write ``result.csv``, ``summary.json`` and (unless ``plots=False``) the plots into ``out_dir``.

        Through the result store, as a run of the CLI (:class:`~orchestrate.results.store.ResultStore`):
        the folder is locked, the files are written in a staging folder and replace an earlier set as
        one, and ``summary.json`` (``status``, ``rows``) always tells what ``result.csv`` holds -- a
        failure or a signal during the save commits the rows written so far with the status it means
        (``failed: ...``, ``interrupted``, ``terminated``) and is re-raised; never a mixed or cut set.

        Parameters
        ----------
        out_dir : str or Path
            The output folder (created if missing).
        plots : bool
            Draw the PNG plots too.

        Returns
        -------
        dict of str to Path
            The files of the set, by name.
        """
        from orchestrate.results.store import ResultStore

        with ResultStore(out_dir, plots=plots and len(self) > 1, record=type(self)) as store:
            store.start(self.names, self.meta, len(self))
            for i in range(0, len(self), _CHUNK):
                store.write(self.data[i:i + _CHUNK])
            return store.finish(self.status, self.meta)

    def plot(self, out_dir: str | Path) -> dict[str, Path]:
        """Save the standard plots as PNG files into ``out_dir`` (see :mod:`orchestrate.results.plots`).

        Parameters
        ----------
        out_dir : str or Path
            The folder.

        Returns
        -------
        dict of str to Path
            Each plot's name and file.
        """
        from orchestrate.results.plots import plot_result

        return plot_result(self, Path(out_dir))


#: The JSON conversion of summary.json (kept under its old name for scripts that import it).
_jsonable = jsonable
