"""How every panel's axes look: log-axis labels and minor ticks, only the ticks in view, the time axis,
axis labels and titles, twin axes with aligned zeros (used by :mod:`orchestrate.results.plots`).

The pieces here change matplotlib's defaults only where they cost time without changing what is seen
(mathtext for log labels, minor ticks on an axis of many decades, tick artists outside the view), and
put the panels' shared set-up in one place: :func:`time_panel` (hide a panel without its column, or set
its time axis before drawing), :func:`label_axes` and :func:`zeros_aligned`.
"""

from __future__ import annotations

import math
import re

import numpy as np
from matplotlib.ticker import Locator, LogFormatterSciNotation, LogLocator, NullLocator

from orchestrate.results.plot_layout import time_limits

__all__ = ["LogLabels", "SparseMinor", "InView", "ticks_in_view", "MINOR_DECADES", "log_y", "time_axis",
           "time_panel", "label_axes", "zeros_aligned"]

_SUPERSCRIPT = str.maketrans("0123456789-+.", "⁰¹²³⁴⁵⁶⁷⁸⁹⁻⁺·")


class LogLabels(LogFormatterSciNotation):
    """matplotlib's log-axis tick labels (10⁻³, 2×10⁻³) as plain text instead of mathtext: the same
    labels, without parsing a TeX string for every tick of every figure."""

    def __call__(self, x, pos=None):
        label = super().__call__(x, pos)
        m = re.fullmatch(r"\$\\mathdefault\{(.*)\}\$", label)
        if not m:
            return label
        body = re.sub(r"\^\{([^{}]*)\}", lambda g: g.group(1).translate(_SUPERSCRIPT), m.group(1).replace(r"\times", "×"))
        return label if any(c in body for c in "\\{}$^_") else body.replace("-", "\N{MINUS SIGN}")


class SparseMinor(LogLocator):
    """matplotlib's minor log ticks (2..9 per decade) on an axis of at most :data:`MINOR_DECADES` decades,
    none on a wider one: there they are a dense grey band that carries no label, and each tick is an
    artist matplotlib builds and draws (most of a figure's cost on a V axis of 18 decades)."""

    def __call__(self):
        lo, hi = self.axis.get_view_interval()
        if lo > 0 and hi > 0 and abs(math.log10(hi / lo)) > MINOR_DECADES:
            return []
        return super().__call__()


class InView(Locator):
    """The ticks of ``base`` that matplotlib draws: those inside the view (within its tolerance,
    ``transforms._interval_contains_close``, 1e-10 of the span in the axis's scale). matplotlib makes a
    tick (three lines, two texts) for every location a locator returns, one or two beyond each end
    included, then draws the ones inside; asking only for those draws the same ticks with ~20 % fewer
    tick artists."""

    def __init__(self, base: Locator):
        self.base = base

    def set_axis(self, axis) -> None:
        super().set_axis(axis)
        self.base.set_axis(axis)

    def __call__(self):
        locs = np.asarray(self.base(), dtype=float)
        if locs.size == 0:
            return locs
        tr = self.axis.get_transform()
        with np.errstate(invalid="ignore", divide="ignore"):
            lo, hi = np.sort(tr.transform(np.asarray(self.axis.get_view_interval(), dtype=float)))
            at = tr.transform(locs)
        tol = 1e-10 * (hi - lo)
        return locs[np.isfinite(at) & (at >= lo - tol) & (at <= hi + tol)]

    def tick_values(self, vmin, vmax):
        return self.base.tick_values(vmin, vmax)

    def nonsingular(self, v0, v1):
        return self.base.nonsingular(v0, v1)

    def view_limits(self, vmin, vmax):
        return self.base.view_limits(vmin, vmax)


def ticks_in_view(fig) -> None:
    """Every axis of ``fig`` asks its locators for the ticks in view only (:class:`InView`).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure, its panels drawn (a locator already wrapped, or a :class:`~matplotlib.ticker.NullLocator`, is left).
    """
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            for ticker in (axis.major, axis.minor):     # a shared axis shares its tickers: wrapped once
                if not isinstance(ticker.locator, (InView, NullLocator)):
                    wrapped = InView(ticker.locator)
                    wrapped.set_axis(axis)
                    ticker.locator = wrapped


#: The widest log axis (decades) that gets minor ticks.
MINOR_DECADES = 4


def log_y(ax) -> None:
    """A log y axis with plain-text labels (:class:`LogLabels`) and minor ticks only where they help (:class:`SparseMinor`).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The panel.
    """
    ax.set_yscale("log")
    ax.yaxis.set_minor_locator(SparseMinor(10.0, subs="auto"))
    ax.yaxis.set_major_formatter(LogLabels())
    ax.yaxis.set_minor_formatter(LogLabels(labelOnlyBase=False, minor_thresholds=(1, 0.4)))


def time_axis(ax, res) -> None:
    """The time axis spans the rows (with matplotlib's default 5 % margins), set before drawing so the
    pixel columns are those the envelope was taken for.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The panel.
    res : SimulationResult
        The run (its ``time``).
    """
    t = res.time
    ax.set_xlim(*time_limits(float(t[0]), float(t[-1])))


def time_panel(ax, res, column: str, *, log: bool = False) -> np.ndarray | None:
    """Make ``ax`` a panel of ``res``'s signals against time, or hide it when the run has no ``column`` (a law
    or plant without those signals).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The panel.
    res : SimulationResult
        The run.
    column : str
        The column the panel draws.
    log : bool
        A log y axis (:func:`log_y`).

    Returns
    -------
    numpy.ndarray or None
        The run's time, its axis set before drawing (:func:`time_axis`); None when the panel was hidden
        (nothing to draw).
    """
    if column not in res:
        ax.set_visible(False)
        return None
    if log:
        log_y(ax)
    time_axis(ax, res)
    return res.time


def label_axes(ax, ylabel: str, title: str | None = None, *, xlabel: str = "time [s]") -> None:
    """A panel's axis labels, its title (at the fixed height ``y=1.0``, see the module docstring) and its
    grid (major and minor lines where the y axis is already logarithmic).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The panel.
    ylabel : str
        The y axis label.
    title : str, optional
        The title (None: none, e.g. the lower axes of a split panel).
    xlabel : str
        The x axis label.
    """
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title is not None:
        ax.set_title(title, y=1.0)
    ax.grid(True, which="both" if ax.get_yscale() == "log" else "major", alpha=0.3)


def zeros_aligned(*axes) -> None:
    """Symmetric y limits on each of ``axes`` (an axis and its ``twinx``): both zeros on one line.

    Parameters
    ----------
    *axes : matplotlib.axes.Axes
        The axes sharing the panel.
    """
    for a in axes:
        lim = max(abs(v) for v in a.get_ylim())
        a.set_ylim(-lim, lim)
