"""The plotting of a run's set: a thread warming matplotlib up while the run computes, then the panels
drawn once in this process (``overview.png`` composed of their pixels).

    warming = start_warming()                                 # at the run's start
    files = draw_plots(res, staging, animate=False, warming=warming)   # at its end

What is drawn is :mod:`orchestrate.results.plots`; this module only runs it (the warm-up thread,
which takes no signals). The result store (:class:`~orchestrate.results.store.ResultStore`) calls both.
"""

from __future__ import annotations

import signal
import threading
from pathlib import Path

from orchestrate.errors import HANDLED_SIGNALS

__all__ = ["start_warming", "warm_plots", "draw_plots"]


def start_warming() -> threading.Thread:
    """Start the thread of :func:`warm_plots`: matplotlib's import and its fonts (~0.4 s of CPU) while the run
    computes (the engine and the CSV formatter release the GIL, so it costs the run nothing on a
    second core).

    Returns
    -------
    threading.Thread
        The started daemon thread; :func:`draw_plots` joins it.
    """
    thread = threading.Thread(target=warm_plots, name="wmr-warm-plots", daemon=True)
    thread.start()
    return thread


def draw_plots(res, folder: Path, *, animate: bool = False,
               warming: threading.Thread | None = None) -> dict[str, Path]:
    """The PNGs (and the animation) of ``res`` into ``folder``, in this process: each panel is drawn
    once and ``overview.png`` is composed of the panels' own pixels
    (:func:`~orchestrate.results.plots.plot_result`), so no second drawing and no child process.

    Parameters
    ----------
    res : SimulationResult
        The rows to draw (the decimated record).
    folder : Path
        Where the files go (the staging folder).
    animate : bool
        Also write ``animation.gif``.
    warming : Thread or None
        The thread of :func:`start_warming`, joined first.

    Returns
    -------
    dict
        The files written, by figure name.
    """
    if warming is not None:
        warming.join()
    from orchestrate.results.plots import animate as animation, plot_result

    files = plot_result(res, folder)
    if animate:
        files["animation"] = animation(res, folder / "animation.gif")
    return files


def warm_plots() -> None:
    """Import the plotting module and open its fonts (a thread that takes no signals: they stay
    with the main thread, where :func:`~orchestrate.errors.signals_blocked` holds them back)."""
    signal.pthread_sigmask(signal.SIG_BLOCK, HANDLED_SIGNALS)
    try:
        from orchestrate.results.plots import warm_up

        warm_up()
    except Exception:       # noqa: BLE001 - the plots themselves report it, in the main thread
        pass
