"""A plot of any signals of a :class:`~orchestrate.results.result.SimulationResult` against time:
one panel per signal, sharing the time axis (``wmr-cosim simulate``'s ``outputs.png``).

    plot_signals(res, ["h", "v"], "out/outputs.png")
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Sequence

from orchestrate.textfile import atomic_write_file

__all__ = ["plot_signals", "signals_figure", "declared_units", "axis_label", "MAX_PANELS", "agg_pyplot",
           "save_figure"]

#: More signals than this are drawn into the last panel together.
MAX_PANELS = 12


def agg_pyplot():
    """``matplotlib.pyplot`` on the non-interactive Agg backend (files only: no display needed).

    Imported here, on first use, not at module level: a command run without plots (``--no-plots``)
    does not pay matplotlib's ~0.5 s of imports (`simulate`'s and the studies' figures take pyplot here).

    Returns
    -------
    module
        ``matplotlib.pyplot``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def declared_units(fmu: str | Path) -> dict[str, str]:
    """The unit each variable of the FMU ``fmu`` declares (its own ``unit`` or its type's), by name; a
    variable without one is left out.

    Parameters
    ----------
    fmu : path of the FMU.

    Returns
    -------
    dict
        ``{name: unit}``.
    """
    from fmpy import read_model_description

    out = {}
    for var in read_model_description(str(fmu), validate=False).modelVariables:
        unit = getattr(var, "unit", None) or getattr(getattr(var, "declaredType", None), "unit", None)
        if unit:
            out[var.name] = str(unit)
    return out


def axis_label(names: Sequence[str], units: Mapping[str, str]) -> str:
    """The y label of a panel of ``names``: ``"h [m]"``; several signals of one unit ``"[m]"``; a signal
    without a declared unit says so (``"n (no unit declared)"``), so no axis reads as unitless by omission."""
    found = {units.get(n) for n in names}
    if len(names) == 1:
        return f"{names[0]} [{units[names[0]]}]" if names[0] in units else f"{names[0]} (no unit declared)"
    return f"[{found.pop()}]" if len(found) == 1 and None not in found else "values [see legend]"


def plot_signals(res, names: Sequence[str], path: str | Path, title: str = "",
                 units: Mapping[str, str] | None = None) -> Path:
    """Write a PNG with one panel per signal in ``names`` (step-drawn, so discrete signals show their jumps).

    Parameters
    ----------
    res : the result (``res.time``, ``res[name]``).
    names : columns to draw.
    path : the PNG file; written under a temporary name and renamed.
    title : figure title.
    units : the unit of each name (:func:`declared_units`): the y labels carry them.

    Returns
    -------
    The path written.
    """
    return save_figure(signals_figure(res, names, title, units), path, dpi=110)


def save_figure(fig, path: str | Path, *, dpi: int = 100, **savefig: Any) -> Path:
    """Write the matplotlib figure ``fig`` as ``path`` under a temporary name and rename it
    (:func:`~orchestrate.textfile.atomic_write_file`), then close it -- also when writing fails.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure (closed afterwards).
    path : str or Path
        The image file; its suffix picks the format.
    dpi : int
        Resolution.
    **savefig
        Further arguments of ``Figure.savefig`` (e.g. ``bbox_inches="tight"``).

    Returns
    -------
    Path
        ``path``.
    """
    import matplotlib.pyplot as plt

    try:
        return atomic_write_file(Path(path), lambda tmp: fig.savefig(tmp, dpi=dpi, **savefig))
    finally:
        plt.close(fig)


def signals_figure(res, names: Sequence[str], title: str = "", units: Mapping[str, str] | None = None):
    """The figure of :func:`plot_signals`: one panel per signal, y labels with units.

    Parameters
    ----------
    res : the result (``res.time``, ``res[name]``).
    names : columns to draw.
    title : figure title.
    units : the unit of each name (:func:`declared_units`).

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = agg_pyplot()

    names = list(names)
    units = dict(units or {})
    panels = [[n] for n in names[:MAX_PANELS - 1]] + ([names[MAX_PANELS - 1:]] if len(names) >= MAX_PANELS else [])
    fig, axes = plt.subplots(max(len(panels), 1), 1, sharex=True, figsize=(8, 1.6 + 1.4 * max(len(panels), 1)),
                             squeeze=False)
    for ax, group in zip(axes[:, 0], panels):
        for n in group:
            ax.step(res.time, res[n], where="post", lw=1.2, label=n + (f" [{units[n]}]" if n in units else ""))
        ax.set_ylabel(axis_label(group, units))
        if len(group) > 1:
            ax.legend(fontsize="small", ncol=3)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("time [s]")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig
