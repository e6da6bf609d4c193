"""The log axes' tick labels written as plain text (``results.plot_axes.LogLabels``, 10⁻³ and 2×10⁻³
instead of mathtext, which cost ~0.8 s per run to typeset).

Reference: matplotlib's own ``LogFormatterSciNotation`` on the same axis decides *which* ticks carry
a label, and the tick locations themselves give the value each label must denote; the plain-text label
is read back as a number by a parser written here, so a wrong digit, sign or mantissa fails."""

from __future__ import annotations

import math
import re

import matplotlib

matplotlib.use("Agg")

import pytest  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.ticker import LogFormatterSciNotation  # noqa: E402

from orchestrate.results.plot_axes import LogLabels, log_y  # noqa: E402

_DIGITS = {s: d for d, s in zip("0123456789", "⁰¹²³⁴⁵⁶⁷⁸⁹")}


def _value(label: str) -> float:
    """The number a plain-text label denotes: ``[m×]10^e`` with e in superscript digits, or a plain number."""
    m = re.fullmatch(r"(?:([0-9.]+)×)?10([⁻⁺]?)([⁰¹²³⁴⁵⁶⁷⁸⁹]+)", label)
    if m is None:
        return float(label.replace("\N{MINUS SIGN}", "-"))
    exp = int("".join(_DIGITS[c] for c in m.group(3)))
    return float(m.group(1) or 1.0) * 10.0 ** (-exp if m.group(2) == "⁻" else exp)


@pytest.mark.parametrize("limits", [(1e-9, 1e1), (2e-4, 3e-2), (1e-1, 1e3), (5e-3, 8e-3)])
def test_plain_labels_denote_the_tick_values_matplotlib_labels(limits):
    fig = Figure(figsize=(4, 3), dpi=80)
    ax = fig.add_subplot()
    ax.plot([0, 1], limits)
    log_y(ax)
    ax.set_ylim(*limits)
    fig.canvas.draw()
    checked = 0
    ymin, ymax = ax.get_ylim()
    for locs, ours, theirs in (
            (ax.yaxis.get_majorticklocs(), ax.yaxis.get_major_formatter(), LogFormatterSciNotation()),
            (ax.yaxis.get_minorticklocs(), ax.yaxis.get_minor_formatter(),
             LogFormatterSciNotation(labelOnlyBase=False, minor_thresholds=(1, 0.4)))):
        assert isinstance(ours, LogLabels)
        locs = [loc for loc in locs if ymin <= loc <= ymax]
        theirs.set_axis(ax.yaxis)
        for label, reference, loc in zip(ours.format_ticks(locs), theirs.format_ticks(locs), locs):
            assert bool(label) == bool(reference), (loc, label, reference)
            if label:
                assert "$" not in label and "\\" not in label, label
                assert math.isclose(_value(label), loc, rel_tol=1e-9), (loc, label, reference)
                checked += 1
    assert checked >= 2, "no labelled tick to check"
