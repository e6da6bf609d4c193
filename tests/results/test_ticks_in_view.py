"""The plots ask their locators only for the ticks in view (``results.plot_axes.InView``, fewer tick
artists: issue 23's plot cost). Reference: the same figures drawn with matplotlib's own locators
(the wrapping switched off); every PNG must be the same, pixel for pixel, for the kinematic law's
record and a motor-driven plant's (torques, motors, twin axes), and on a log axis of few decades
(minor ticks drawn)."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from orchestrate.results import plots
from synthetic_records import DYNAMIC, KINEMATIC, synthetic_record


def _pngs(res, folder):
    return {k: np.asarray(Image.open(p)) for k, p in plots.plot_result(res, folder).items()}


@pytest.mark.parametrize("names, controller", [(KINEMATIC, "DixonRegulator"), (DYNAMIC, "BacksteppingController")])
def test_the_figures_are_those_of_matplotlibs_own_locators(tmp_path, monkeypatch, names, controller):
    res = synthetic_record(names, controller)
    ours = _pngs(res, tmp_path / "ours")
    monkeypatch.setattr(plots, "ticks_in_view", lambda fig: None)
    theirs = _pngs(res, tmp_path / "theirs")
    assert set(ours) == set(theirs)
    for name in ours:
        assert ours[name].shape == theirs[name].shape and np.array_equal(ours[name], theirs[name]), name


def test_only_ticks_in_view_are_made_and_none_is_lost():
    res = synthetic_record(KINEMATIC, "DixonRegulator")
    for name, (fig, _dpi) in plots.panel_figures(res).items():
        fig.canvas.draw()
        for ax in fig.axes:
            for axis in (ax.xaxis, ax.yaxis):
                if not axis.get_visible() or not ax.axison:
                    continue
                lo, hi = sorted(axis.get_view_interval())
                locs = axis.get_majorticklocs()
                assert len(locs) >= 2, (name, axis.axis_name)                     # the axis still has ticks
                assert all(lo * (1 - 1e-9) - 1e-12 <= v <= hi * (1 + 1e-9) + 1e-12 for v in locs), (name, locs, lo, hi)
                base = axis.get_major_locator().base()
                inside = [v for v in base if lo - 1e-9 * (hi - lo) <= v <= hi + 1e-9 * (hi - lo)]
                assert len(locs) == len(inside), (name, axis.axis_name, locs, base)
