"""Where the standard plots put their axes, in pixels, and the rows a plot needs: the exact min/max
envelope per pixel column of every time axis (no matplotlib here, so the result store can decimate a
run's rows while they stream, before any plot exists).

    lay = Layout.for_names(names)                   # which panels, the figures' sizes and axes boxes
    keep = lay.envelope_rows(rows, setpoint, t0, t1)   # indices of the rows that draw every column's extremes

The layout is fixed (margins in figure fractions, no ``tight_layout``): the axes of
:mod:`orchestrate.results.plots` are placed with ``fig.add_axes(rect)`` from these rectangles and
their time axes span :func:`time_limits`, so the pixel columns are known before a figure is drawn.
A curve drawn through the first and last row of each pixel column and, for every drawn series, the
rows of its minimum and maximum in that column covers, column by column, the same vertical extent as
the curve through all rows: no peak disappears. The drawn series are the record's columns and the
quantities the panels derive from them: ``|x - x*|``, ``|y - y*|``, ``|theta - theta*|`` (pose errors
(7), drawn on a log axis, where a zero crossing is a downward peak) and ``||zd||`` (21).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from orchestrate.controllers.dixon.bounds import input_norm

__all__ = ["Layout", "PANEL_DPI", "OVERVIEW_TITLE_PX", "TIME_MARGIN", "time_limits", "pixel_columns", "column_envelope",
           "PANEL_NEEDS"]

PANEL_DPI = 110
#: Height of the overview's title band [px].
OVERVIEW_TITLE_PX = 44
#: Fraction of the run's duration left blank at each end of a time axis (matplotlib's default margin).
TIME_MARGIN = 0.05

#: The panels of plot_result in order, each with the column it needs (a panel without it is not drawn).
PANEL_NEEDS: dict[str, str] = {"path": "x", "errors": "x", "lyapunov": "V", "commands": "v", "oscillator": "zd1",
                               "torques": "tau_R", "motors": "V_R"}
#: Panels with a second y axis on the right (room for its label).
TWIN = ("commands", "torques", "motors")

_PANEL_SIZE = (7.0, 4.0)
_PATH_SIZE = (6.4, 4.8)
# single-panel axes boxes (left, bottom, width, height) in figure fractions
_PANEL_RECT = (0.105, 0.12, 0.865, 0.80)
_TWIN_RECT = (0.105, 0.12, 0.775, 0.80)
_PATH_RECT = (0.13, 0.10, 0.84, 0.83)


def time_limits(t0: float, t1: float) -> tuple[float, float]:
    """The x limits of a time axis for a run from ``t0`` to ``t1`` (s): the span plus :data:`TIME_MARGIN` each side."""
    span = (t1 - t0) if t1 > t0 else 1.0
    return t0 - TIME_MARGIN * span, t1 + TIME_MARGIN * span


def pixel_columns(t: np.ndarray, limits: tuple[float, float], x0_px: float, width_px: float) -> np.ndarray:
    """The pixel column (display x, floored) of each time in ``t`` on an axis from ``x0_px`` spanning ``width_px``."""
    lo, hi = limits
    return np.floor(x0_px + (t - lo) * (width_px / (hi - lo))).astype(np.int64)


def column_envelope(starts: np.ndarray, series: np.ndarray) -> np.ndarray:
    """Indices (sorted, unique) of the first and last row of each group of rows and, for every
    column of ``series`` (rows x series), of its minimum and maximum in the group (the first such row).

    The groups are consecutive: group ``i`` is ``starts[i]`` up to ``starts[i + 1]`` (``starts[0] == 0``).
    A NaN is never an extreme (it is not drawn).
    """
    n = len(series)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    ends = np.r_[starts[1:], n]
    pick = [starts, ends - 1]
    nan = np.isnan(series)
    lo = np.where(nan, np.inf, series) if nan.any() else series
    hi = np.where(nan, -np.inf, series) if nan.any() else series
    if len(starts) <= 64:       # few wide groups (a long run): argmin/argmax of each, one pass over the rows
        for a, b in zip(starts.tolist(), ends.tolist()):
            pick += [a + lo[a:b].argmin(axis=0), a + hi[a:b].argmax(axis=0)]
    else:                       # many narrow groups: the same in whole-array operations
        lens, pos = ends - starts, np.arange(n)[:, None]
        for red, v in ((np.minimum, lo), (np.maximum, hi)):
            ext = np.repeat(red.reduceat(v, starts, axis=0), lens, axis=0)
            pick.append(np.minimum.reduceat(np.where(v == ext, pos, n), starts, axis=0).ravel())
    idx = np.unique(np.concatenate(pick))
    return idx[idx < n]


@dataclass(frozen=True)
class Layout:
    """The panels drawn for a record's columns, the figures' sizes and the axes boxes of each.

    ``panels`` are the names of :data:`PANEL_NEEDS` whose column the record has; the overview puts them
    row by row into a 2 x ``ncol`` grid of cells, the last cell holding the summary; a cell shows the
    single panel's own pixels (:func:`orchestrate.results.plots.plot_result`), so the time axes whose
    pixel columns count are the single panels'.
    """

    panels: tuple[str, ...]

    @classmethod
    def for_names(cls, names: Sequence[str]) -> "Layout":
        have = set(names)
        return cls(tuple(p for p, need in PANEL_NEEDS.items() if need in have))

    # -- the figures ----------------------------------------------------------------------
    @staticmethod
    def panel_size(name: str) -> tuple[float, float]:
        return _PATH_SIZE if name == "path" else _PANEL_SIZE

    @staticmethod
    def panel_rect(name: str) -> tuple[float, float, float, float]:
        return _PATH_RECT if name == "path" else _TWIN_RECT if name in TWIN else _PANEL_RECT

    @property
    def ncol(self) -> int:
        return 3 if len(self.panels) < 6 else 4     # one cell is left for the summary

    def overview_cell_px(self) -> tuple[int, int]:
        """Width and height [px] of one cell of the overview: room for the largest single panel."""
        sizes = [self.panel_size(n) for n in self.panels] or [_PANEL_SIZE]
        return (round(max(w for w, _ in sizes) * PANEL_DPI), round(max(h for _, h in sizes) * PANEL_DPI))

    def overview_px(self) -> tuple[int, int]:
        """Width and height [px] of ``overview.png``: the title band over the 2 x ncol grid of cells."""
        w, h = self.overview_cell_px()
        return self.ncol * w, OVERVIEW_TITLE_PX + 2 * h

    def overview_size(self) -> tuple[float, float]:
        """The overview figure's size [in] at :data:`PANEL_DPI` (a whole number of pixels each way)."""
        w, h = self.overview_px()
        return w / PANEL_DPI, h / PANEL_DPI

    def title_fraction(self) -> float:
        """The title band's share of the overview's height."""
        return OVERVIEW_TITLE_PX / self.overview_px()[1]

    def overview_cells(self) -> list[tuple[int, int, int, int]]:
        """``(x, y, width, height)`` [px, from the top left] of the overview's cells, row by row: one
        per panel, in the order of :attr:`panels`, the last one for the summary."""
        w, h = self.overview_cell_px()
        return [(j * w, OVERVIEW_TITLE_PX + i * h, w, h) for i in range(2) for j in range(self.ncol)]

    def overview_rects(self) -> list[tuple[float, float, float, float]]:
        """The cells of :meth:`overview_cells` as axes boxes (left, bottom, width, height) in figure fractions."""
        W, H = self.overview_px()
        return [(x / W, 1.0 - (y + h) / H, w / W, h / H) for x, y, w, h in self.overview_cells()]

    # -- pixel columns of the time axes -----------------------------------------------------
    def time_axes(self) -> list[tuple[float, float]]:
        """``(x0_px, width_px)`` of every distinct time axis drawn (single panels and overview cells)."""
        boxes = set()
        for name in self.panels:
            if name == "path":
                continue
            left, _, width, _ = self.panel_rect(name)
            fig_px = self.panel_size(name)[0] * PANEL_DPI
            boxes.add((left * fig_px, width * fig_px))
        return sorted(boxes)        # the overview shows these panels' own pixels: no axes of its own

    def envelope_rows(self, rows: np.ndarray, names: Sequence[str], setpoint: Sequence[float],
                      limits: tuple[float, float]) -> np.ndarray:
        """Indices of ``rows`` (time first, columns ``names``, time non-decreasing) that hold every time
        axis's exact per-pixel-column envelope of every drawn series, for time limits ``limits``.

        The rows are grouped where the pixel column of any of the time axes changes (a partition finer
        than each axis's columns), and each group's envelope is kept: every axis's column is a union of
        groups, so its extremes are among them.
        """
        n = len(rows)
        if n == 0 or not self.time_axes():
            return np.arange(n)
        t = rows[:, 0]
        change = np.zeros(n, dtype=bool)
        change[0] = True
        for x0, w in self.time_axes():
            cols = pixel_columns(t, limits, x0, w)
            change[1:] |= cols[1:] != cols[:-1]
        return column_envelope(np.flatnonzero(change), drawn_series(rows, names, setpoint))


def drawn_series(rows: np.ndarray, names: Sequence[str], setpoint: Sequence[float]) -> np.ndarray:
    """The series the panels draw against time (rows x series): every column, the pose errors'
    magnitudes, ``||zd||`` and ``||u||`` of (9) (``commands.png``'s lower axis)."""
    col = {n: j for j, n in enumerate(names)}
    out = [rows[:, j] for j in range(1, rows.shape[1])]
    for k, n in enumerate(("x", "y", "theta")):
        if n in col:
            out.append(np.abs(rows[:, col[n]] - setpoint[k]))
    if "zd1" in col and "zd2" in col:
        out.append(np.hypot(rows[:, col["zd1"]], rows[:, col["zd2"]]))
    if all(n in col for n in ("x", "y", "theta", "v", "omega")):
        err = np.column_stack([rows[:, col[n]] - setpoint[k] for k, n in enumerate(("x", "y", "theta"))])
        out.append(input_norm(rows[:, col["v"]], rows[:, col["omega"]], err, rows[:, col["theta"]]))
    return np.column_stack(out) if out else np.zeros((len(rows), 0))

