"""``signal_plot.save_figure``, the one way the studies write a matplotlib figure: the file appears whole
(temporary name + rename) and the figure is closed, also when writing fails -- so a study that writes
many figures never holds them open (matplotlib warns past 20). Reference: matplotlib's own figure
registry (``plt.fignum_exists``) and PIL reading the PNG back."""

from __future__ import annotations

import pytest
from PIL import Image

from orchestrate.errors import WmrCosimError
from orchestrate.results.signal_plot import agg_pyplot, save_figure


def _figure():
    plt = agg_pyplot()
    fig, ax = plt.subplots(figsize=(2, 1))
    ax.plot([0, 1], [0, 1])
    return plt, fig


def test_the_png_is_written_and_the_figure_closed(tmp_path):
    plt, fig = _figure()
    path = save_figure(fig, tmp_path / "a.png", dpi=50)
    assert path == tmp_path / "a.png" and not plt.fignum_exists(fig.number)
    with Image.open(path) as im:
        assert im.format == "PNG" and im.size == (100, 50)
    assert [p.name for p in tmp_path.iterdir()] == ["a.png"]          # no temporary left


def test_a_failed_write_still_closes_the_figure(tmp_path):
    (tmp_path / "file").write_text("x")
    plt, fig = _figure()
    with pytest.raises((OSError, WmrCosimError)):
        save_figure(fig, tmp_path / "file" / "a.png")                 # a file where the folder should be
    assert not plt.fignum_exists(fig.number)
