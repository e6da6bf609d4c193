"""Every axis of every figure of a run has a label with its unit, m and rad never share an axis, and
the titles say what is drawn (issue 23). Read back from the matplotlib figures ``panel_figures``
draws, for a record of the kinematic law (with Theorem 1's bound drawn) and one of a motor-driven
plant (torques, motors).

The records are synthetic (smooth decays with the columns the plants write); what is checked is the
figure, not the dynamics.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from orchestrate.results.plot_layout import time_limits
from orchestrate.results.plots import panel_figures
from synthetic_records import DYNAMIC, KINEMATIC, synthetic_record

UNIT = re.compile(r"\[[^\]]+\]")


def _drawn_axes(fig):
    return [a for a in fig.axes if a.get_visible() and a.axison]


@pytest.mark.parametrize("names, controller, panels", [
    (KINEMATIC, "DixonRegulator", {"path", "errors", "lyapunov", "commands", "oscillator", "overview"}),
    (DYNAMIC, "BacksteppingController", {"path", "errors", "lyapunov", "commands", "oscillator", "torques",
                                         "motors", "overview"}),
])
def test_every_axis_is_labelled_with_its_unit(names, controller, panels):
    figs = panel_figures(synthetic_record(names, controller))
    assert set(figs) == panels
    for name, (fig, _dpi) in figs.items():
        fig.canvas.draw()
        axes = _drawn_axes(fig)
        if name == "overview":      # its title and summary text only: the panels' pixels are pasted in
            assert not axes and any("—" in t.get_text() for t in fig.texts)
            continue
        assert axes, name
        inside = fig.bbox.padded(1.0)   # a label drawn off the figure (a twin axis too near the edge) is no label
        for ax in axes:
            for lab in (ax.yaxis.label, ax.xaxis.label):
                if lab.get_text() and lab.get_visible():
                    box = lab.get_window_extent()
                    assert inside.x0 <= box.x0 and box.x1 <= inside.x1, (name, lab.get_text(), box, fig.bbox)
        for ax in axes:
            ylabel = ax.get_ylabel()
            assert UNIT.search(ylabel), (name, ax.get_title(), ylabel)
            shows_time = ax.xaxis.get_visible() and any(t.get_visible() and t.get_text()
                                                        for t in ax.get_xticklabels())
            if shows_time:
                assert UNIT.search(ax.get_xlabel()), (name, ylabel, ax.get_xlabel())
            # m and rad never on one axis (the path's x-y plane and the mixed-unit V, u, radius excepted)
            units = set(re.findall(r"\[(m|rad)\]", " ".join(line.get_label() for line in ax.get_lines())))
            assert len(units) <= 1, (name, ylabel, units)
        titles = [a.get_title() for a in axes if a.get_title()]
        assert titles or name == "overview", name


def test_the_kinematic_figures_name_the_paper_equations_they_draw():
    figs = panel_figures(synthetic_record(KINEMATIC, "DixonRegulator"))
    titles = {name: " ".join(a.get_title() for a in fig.axes) for name, (fig, _) in figs.items()}
    assert "(28)" in titles["errors"] and "(40)" in titles["commands"] and "(33)" in titles["lyapunov"]
    assert "Velocities" not in titles["commands"]
    labels = [line.get_label() for ax in figs["errors"][0].axes for line in ax.get_lines()]
    assert sum("Theorem 1 (28)" in lab for lab in labels) == 2              # one on each error axis
    assert not any("fitted" in lab and "Theorem" in lab for lab in labels)
    # the sampled mode says why V departs from (33)
    texts = [t.get_text() for ax in figs["lyapunov"][0].axes for t in ax.texts]
    assert any("held between samples" in t for t in texts)


def test_the_overview_is_the_panels_own_pixels(tmp_path):
    """overview.png: every panel's PNG, pixel for pixel, in its cell (centred), the summary in the last
    cell and the title above: nothing drawn twice, nothing lost against the single figures."""
    from PIL import Image

    from orchestrate.results.plot_layout import Layout
    from orchestrate.results.plots import plot_result

    res = synthetic_record(KINEMATIC, "DixonRegulator")
    files = plot_result(res, tmp_path)
    over = np.asarray(Image.open(files["overview"]).convert("RGB"))
    lay = Layout.for_names(res.names)
    assert over.shape[:2] == lay.overview_px()[::-1]
    for name, (x, y, w, h) in zip(lay.panels, lay.overview_cells()):
        img = np.asarray(Image.open(files[name]).convert("RGB"))
        dy, dx = (h - img.shape[0]) // 2, (w - img.shape[1]) // 2
        assert np.array_equal(over[y + dy:y + dy + img.shape[0], x + dx:x + dx + img.shape[1]], img), name
        assert (img < 128).any(), name                  # the panel has drawn something dark
    x, y, w, h = lay.overview_cells()[-1]
    assert (over[y:y + h, x:x + w] < 128).any()         # the summary's text
    assert (over[:y, :] < 128).any()                    # the title


@pytest.mark.parametrize("names, controller", [(KINEMATIC, "DixonRegulator"), (DYNAMIC, "BacksteppingController")])
def test_time_axes_span_the_run_log_panels_are_log_and_twin_axes_share_their_zero(names, controller):
    """Read back from the axes: every time panel's x limits are ``time_limits`` of the record (set before
    drawing, so the envelope's pixel columns are the drawn ones), the decaying magnitudes (V, the radius)
    are on log axes, and a panel with a right-hand axis (commands, torques) has both zeros on one line:
    each of its linear axes has symmetric limits."""
    res = synthetic_record(names, controller)
    figs = panel_figures(res)
    span = time_limits(float(res.time[0]), float(res.time[-1]))
    time_panels = [n for n in ("errors", "lyapunov", "commands", "oscillator", "torques", "motors") if n in figs]
    assert len(time_panels) == (4 if names == KINEMATIC else 6)
    for name in time_panels:
        for ax in _drawn_axes(figs[name][0]):
            assert ax.get_xlim() == pytest.approx(span) and not ax.get_autoscalex_on(), name     # set, not fitted
    for name in ("lyapunov", "oscillator"):
        assert [a.get_yscale() for a in _drawn_axes(figs[name][0])] == ["log"], name
    for name in ("commands", "torques"):
        if name not in figs:
            continue
        linear = [a for a in _drawn_axes(figs[name][0]) if a.get_yscale() == "linear"]
        assert len(linear) == 2, name               # the left axis and its twin
        for ax in linear:
            lo, hi = ax.get_ylim()
            assert hi > 0 and lo == -hi, (name, ax.get_ylabel(), lo, hi)
