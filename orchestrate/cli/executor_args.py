"""The command-line flags of the studies that run on the sweep's executors (``sweep``, ``robustness``)."""

from __future__ import annotations

import argparse

__all__ = ["add_executor_arguments"]


def add_executor_arguments(p: argparse.ArgumentParser) -> None:
    """``--workers``, ``--dask`` and ``--no-plots``, spelled and defaulted the same in every study (the
    feedback flags follow them, added by :func:`~orchestrate.cli.progress.entry_point`)."""
    p.add_argument("--workers", type=int, help="worker processes (default: CPU count; 0 = in this process)")
    p.add_argument("--dask", metavar="ADDRESS", help="Dask scheduler address, or 'local' for an embedded LocalCluster")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
