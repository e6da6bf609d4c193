"""A panel of the run's figures hides itself when the record lacks the column it draws (a kinematic law has
no torques or motor signals, a baseline no oscillator), and draws it when the record has it. Read back from
matplotlib's own axes state (visibility, the lines drawn), not from the project's bookkeeping."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402

from orchestrate.results.plots import draw_lyapunov, draw_motors, draw_oscillator, draw_torques  # noqa: E402
from synthetic_records import DYNAMIC, synthetic_record  # noqa: E402


@pytest.mark.parametrize("draw, column", [(draw_lyapunov, "V"), (draw_oscillator, "zd1"), (draw_torques, "tau_R"),
                                          (draw_motors, "V_R")])
def test_a_panel_without_its_column_is_hidden(draw, column):
    fig, (with_it, without) = plt.subplots(1, 2)
    try:
        draw(with_it, synthetic_record(DYNAMIC, "BacksteppingController"))
        draw(without, synthetic_record(tuple(n for n in DYNAMIC if n != column), "BacksteppingController"))
        assert with_it.get_visible() and with_it.lines
        assert not without.get_visible()
        assert not without.lines
    finally:
        plt.close(fig)
