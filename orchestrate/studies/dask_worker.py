"""What a sweep installs on its Dask workers: the extracted plant FMUs are removed when a worker ends.

A Dask worker runs the sweep's tasks in a thread of its own process, so the SIGTERM handler of the
sweep's process-pool workers (:func:`orchestrate.studies.executors.worker_init`, which runs between two
bytecodes of the task) cannot be used: the plugin removes the folders in the worker's event loop
when it closes (``teardown``) and, on SIGTERM from its nanny, before the process exits. The FMU
instances are not freed there -- the task thread may be inside ``doStep`` -- only their folders are
removed (the loaded library stays mapped until the process exits).
"""

from __future__ import annotations

import os
import signal
import threading
from typing import Callable

from distributed.diagnostics.plugin import WorkerPlugin

__all__ = ["RemovePlantFolders"]


class RemovePlantFolders(WorkerPlugin):
    """Worker plugin: call ``remove`` (the sweep's function removing its worker's extracted plant
    folders, pickled by reference) when the worker closes or is terminated."""

    name = "wmr-remove-plant-folders"

    def __init__(self, remove: Callable[[], None]):
        self.remove = remove

    def setup(self, worker) -> None:
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGTERM, self._terminated)
            signal.signal(signal.SIGINT, signal.SIG_IGN)     # a Ctrl-C is the sweep's to handle

    def _terminated(self, signum, frame) -> None:
        signal.signal(signal.SIGTERM, signal.SIG_IGN)    # a second SIGTERM must not cut the removal short
        self.remove()
        os._exit(128 + signum)

    def teardown(self, worker) -> None:
        self.remove()
