"""The plotting of a run's set in parallel with the rest: a thread warming matplotlib up while the run
computes, and a forked child drawing ``overview.png`` while this process draws the single panels.

    warming = start_warming()                                 # at the run's start
    files = draw_plots(res, staging, lock_fd, animate=False, warming=warming)   # at its end

What is drawn is :mod:`orchestrate.results.plots`; this module only runs it (threads, children,
signals). The result store (:class:`~orchestrate.results.store.ResultStore`) calls both.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
from pathlib import Path

from orchestrate.errors import HANDLED_SIGNALS

__all__ = ["start_warming", "warm_plots", "draw_plots", "plot_overview_in_child", "die_with_parent", "wait_child"]


def start_warming() -> threading.Thread:
    """Start the thread of :func:`warm_plots`: matplotlib's import and first figure (~1 s) while the run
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


def draw_plots(res, folder: Path, lock_fd: int | None, *, animate: bool = False,
               warming: threading.Thread | None = None) -> dict[str, Path]:
    """The PNGs (and the animation) of ``res`` into ``folder``. ``overview.png`` is drawn by a forked
    child while this process draws the single panels (two cores; :func:`plot_overview_in_child`),
    and redrawn here if the child fails; a signal ends the child before it is re-raised.

    Parameters
    ----------
    res : SimulationResult
        The rows to draw (the decimated record).
    folder : Path
        Where the files go (the staging folder).
    lock_fd : int or None
        The output folder's lock descriptor, closed in the child.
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
    from orchestrate.results.plots import animate as animation, figure_names, plot_result

    names = figure_names(res.names)
    child = plot_overview_in_child(res, folder, lock_fd) if "overview" in names else None
    try:
        files = plot_result(res, folder, only=[n for n in names if n != "overview" or child is None])
        if child is not None:
            if wait_child(child) == 0:
                files["overview"] = folder / "overview.png"
            else:           # the child could not: here, where an error is reported
                with contextlib.suppress(FileNotFoundError):
                    (folder / "overview.png").unlink()
                files |= plot_result(res, folder, only=["overview"])
            child = None
        if animate:
            files["animation"] = animation(res, folder / "animation.gif")
    finally:
        if child is not None:   # a signal (or an error) while the child draws: it ends too
            with contextlib.suppress(ProcessLookupError):
                os.kill(child, signal.SIGKILL)
            wait_child(child)
    return files


def warm_plots() -> None:
    """Import the plotting module and draw a first figure (a thread that takes no signals: they stay
    with the main thread, where :func:`~orchestrate.errors.signals_blocked` holds them back)."""
    signal.pthread_sigmask(signal.SIG_BLOCK, HANDLED_SIGNALS)
    try:
        from orchestrate.results.plots import warm_up

        warm_up()
    except Exception:       # noqa: BLE001 - the plots themselves report it, in the main thread
        pass


def plot_overview_in_child(res, folder: Path, lock_fd: int | None) -> int | None:
    """Fork a child that writes ``folder/overview.png`` and exits 0 (1 on any error); its pid, or None
    if it cannot be forked. The child takes SIGINT/SIGTERM/SIGHUP as their default (it just ends),
    closes its copy of the lock, and leaves by ``os._exit`` (no cleanup of the parent's)."""
    from orchestrate.results.plots import plot_result

    parent = os.getpid()
    try:
        pid = os.fork()
    except OSError:
        return None
    if pid:
        return pid
    code = 1
    try:
        die_with_parent(parent)
        for s in HANDLED_SIGNALS:
            signal.signal(s, signal.SIG_DFL)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, HANDLED_SIGNALS)
        if lock_fd is not None:
            os.close(lock_fd)
        plot_result(res, folder, only=["overview"])
        code = 0
    finally:
        os._exit(code)


def die_with_parent(parent: int) -> None:
    """In a forked child: be killed when the parent dies (Linux ``PR_SET_PDEATHSIG``), so a parent
    killed with SIGKILL leaves no child writing into the staging folder the next run removes."""
    import ctypes

    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL), 0, 0, 0)     # PR_SET_PDEATHSIG = 1
    if os.getppid() != parent:      # the parent died before the call
        os._exit(1)


def wait_child(pid: int) -> int:
    """Exit code of child ``pid`` (a signal's number negated), waiting through EINTR."""
    while True:
        try:
            return os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1])
        except ChildProcessError:
            return -1
        except InterruptedError:
            continue
