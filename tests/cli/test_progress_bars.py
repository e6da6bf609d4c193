"""The two progress bars of the CLI (orchestrate.cli.progress): RunCounter and TimeBar, through their shared
base. The reference is tqdm's own state (``n``, ``total`` and the instance set it keeps of open bars), read
here, not the project's: a bar a command forgets to close stays in that set and keeps a line on stderr."""

from __future__ import annotations

import pytest
from tqdm import tqdm

from orchestrate.cli.progress import Feedback, RunCounter, TimeBar


def _open_bars() -> set:
    return set(getattr(tqdm, "_instances", ()))


@pytest.mark.parametrize("make", [lambda fb: RunCounter("sweep", feedback=fb), lambda fb: TimeBar(2.0, "run", fb)])
def test_quiet_means_no_callback_and_no_bar(make):
    before = _open_bars()
    with make(Feedback(quiet=True)) as bar:
        assert bar.callback is None
    assert _open_bars() == before


def test_the_run_counter_counts_and_closes_its_bar(capsys):
    before = _open_bars()
    with RunCounter("sweep", feedback=Feedback(force=True)) as counter:
        assert counter.callback is counter
        counter(1, 4)
        counter(3, 5)                     # a search that adds a round: the total follows
        open_now = _open_bars() - before
        assert len(open_now) == 1
        (bar,) = open_now
        assert (bar.n, bar.total) == (3, 5)
    assert _open_bars() == before          # closed on leaving the block


def test_the_time_bar_is_capped_at_its_total_and_closed(capsys):
    before = _open_bars()
    with TimeBar(2.0, "run", Feedback(force=True)) as tb:
        assert tb.callback is tb
        (bar,) = _open_bars() - before
        tb(0.5)
        tb(7.0)                           # past the stop time: drawn at the total
        assert bar.n == pytest.approx(2.0, abs=1e-12)
    assert _open_bars() == before
