"""The command-line flags of the studies that run on the sweep's executors (``sweep``, ``robustness``)."""

from __future__ import annotations

import argparse

from orchestrate.cli.progress import add_feedback_arguments

__all__ = ["add_executor_arguments"]


def add_executor_arguments(p: argparse.ArgumentParser) -> None:
    """``--workers``, ``--dask``, ``--no-plots`` and the feedback flags (``--quiet``, ``--verbose``, ``--progress``),
    spelled and defaulted the same in every study."""
    p.add_argument("--workers", type=int, help="worker processes (default: CPU count; 0 = in this process)")
    p.add_argument("--dask", metavar="ADDRESS", help="Dask scheduler address, or 'local' for an embedded LocalCluster")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    add_feedback_arguments(p)
