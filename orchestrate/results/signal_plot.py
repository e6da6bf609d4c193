"""A plot of any signals of a :class:`~orchestrate.results.result.SimulationResult` against time:
one panel per signal, sharing the time axis (``wmr-cosim simulate``'s ``outputs.png``).

    plot_signals(res, ["h", "v"], "out/outputs.png")
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

from orchestrate.textfile import atomic_write_file

__all__ = ["plot_signals", "MAX_PANELS"]

#: More signals than this are drawn into the last panel together.
MAX_PANELS = 12


def plot_signals(res, names: Sequence[str], path: str | Path, title: str = "") -> Path:
    """Write a PNG with one panel per signal in ``names`` (step-drawn, so discrete signals show their jumps).

    Parameters
    ----------
    res : the result (``res.time``, ``res[name]``).
    names : columns to draw.
    path : the PNG file; written under a temporary name and renamed.
    title : figure title.

    Returns
    -------
    The path written.
    """
    # matplotlib here, not at module level: `wmr-cosim simulate --no-plots` must not pay its ~0.5 s of imports
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    names = list(names)
    panels = [[n] for n in names[:MAX_PANELS - 1]] + ([names[MAX_PANELS - 1:]] if len(names) >= MAX_PANELS else [])
    fig, axes = plt.subplots(max(len(panels), 1), 1, sharex=True, figsize=(8, 1.6 + 1.4 * max(len(panels), 1)),
                             squeeze=False)
    for ax, group in zip(axes[:, 0], panels):
        for n in group:
            ax.step(res.time, res[n], where="post", lw=1.2, label=n)
        ax.set_ylabel(group[0] if len(group) == 1 else "")
        if len(group) > 1:
            ax.legend(fontsize="small", ncol=3)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("time [s]")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    try:
        return atomic_write_file(path, lambda tmp: fig.savefig(tmp, dpi=110))
    finally:
        plt.close(fig)
