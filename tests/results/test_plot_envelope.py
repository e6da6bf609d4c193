"""The plots of a long run draw, in every pixel column of every time axis, the exact minimum and
maximum of the full-resolution record (issue 15: "an exact min/max envelope per pixel column, so no
peak disappears").

Reference: the full record, computed here at 1 kHz with one-sample spikes and zero crossings of the
pose errors (downward peaks on the log axes); the pixel column of each sample is taken from the drawn
axes' own ``transData`` (matplotlib's transform, not the layout arithmetic the decimator uses), and
the extremes per column from the full arrays with ``np.minimum.reduceat``. The drawn lines must reach
the same extremes in every column: they are samples of the record, so equality is exact.
"""

from __future__ import annotations

import numpy as np
import pytest

from orchestrate.results.plots import panel_figures
from orchestrate.results.result import SimulationResult
from orchestrate.results.store import Decimator

NAMES = ("time", "x", "y", "theta", "v", "omega", "zd1", "zd2", "delta_d", "V")
SETPOINT = (0.3, -0.2, 0.1)


def full_record(stop: float = 120.0, h: float = 0.001, seed: int = 11) -> np.ndarray:
    rng = np.random.default_rng(seed)
    t = np.arange(int(round(stop / h)) + 1) * h
    n = len(t)

    def spiky(base, count, scale):
        s = base.copy()
        s[rng.integers(0, n, count)] += rng.standard_normal(count) * scale     # one-sample peaks
        return s

    decay = np.exp(-0.05 * t)
    x = SETPOINT[0] + decay * np.sin(0.9 * t)          # crosses the setpoint: |x̃| dips to ~0
    y = SETPOINT[1] + decay * np.cos(0.37 * t)
    th = SETPOINT[2] + 0.5 * decay * np.sin(2.3 * t)
    v = spiky(decay * np.sin(5 * t), 40, 2.0)
    om = spiky(decay * np.cos(3 * t), 40, 2.0)
    zd1, zd2 = spiky(decay * np.cos(t), 20, 0.5), decay * np.sin(t)
    V = spiky(decay ** 2 + 1e-9, 30, 0.1) ** 2 + 1e-12
    return np.column_stack([t, x, y, th, v, om, zd1, zd2, np.hypot(zd1, zd2), V])


def drawn_series(full: np.ndarray) -> dict[str, np.ndarray]:
    """Label of a drawn line -> its full-resolution values (what plots.py draws, computed here)."""
    c = {n: full[:, j] for j, n in enumerate(NAMES)}
    tiny = 1e-300
    return {"|x̃| [m]": np.maximum(np.abs(c["x"] - SETPOINT[0]), tiny),
            "|ỹ| [m]": np.maximum(np.abs(c["y"] - SETPOINT[1]), tiny),
            "|θ̃| [rad]": np.maximum(np.abs(c["theta"] - SETPOINT[2]), tiny),
            "v [m/s]": c["v"], "ω [rad/s]": c["omega"], "V(t) (30)": np.maximum(c["V"], tiny),
            "‖zd‖": np.hypot(c["zd1"], c["zd2"]), "δd": c["delta_d"]}


def column_extremes(cols: np.ndarray, values: np.ndarray) -> dict[int, tuple[float, float]]:
    starts = np.flatnonzero(np.r_[True, np.diff(cols) != 0])
    return {int(cols[s]): (lo, hi) for s, lo, hi in
            zip(starts, np.minimum.reduceat(values, starts), np.maximum.reduceat(values, starts))}


def check_every_column(res: SimulationResult, full: np.ndarray) -> int:
    """Every time axis of every figure: each drawn line's min and max per pixel column equal the full
    record's; returns the number of (axis, line) pairs checked."""
    series = drawn_series(full)
    checked = 0
    for name, (fig, dpi) in panel_figures(res).items():
        fig.set_dpi(dpi)                   # the pixels of the saved PNG
        fig.canvas.draw()
        for ax in fig.axes:
            if ax.get_title() == "Path":
                continue
            x0, x1 = ax.get_window_extent().intervalx
            for line in ax.get_lines():
                label = line.get_label()
                if label not in series:
                    continue
                td, yd = np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)
                px_full = ax.transData.transform(np.column_stack([full[:, 0], series[label]]))[:, 0]
                px_drawn = ax.transData.transform(np.column_stack([td, yd]))[:, 0]
                want = column_extremes(np.floor(px_full).astype(int), series[label])
                got = column_extremes(np.floor(px_drawn).astype(int), yd)
                assert set(got) == set(want), (name, label)
                bad = [c for c in want if want[c] != got[c]]
                assert not bad, (name, label, bad[:3], [want[c] for c in bad[:3]], [got[c] for c in bad[:3]])
                assert x0 <= px_full.min() and px_full.max() <= x1      # the record lies inside the axes
                checked += 1
    return checked


@pytest.fixture(scope="module")
def full():
    return full_record()


def test_streamed_decimation_keeps_every_pixel_columns_extremes(full):
    """The result store's Decimator, fed in uneven chunks, keeps a few % of the rows, yet every column
    of every time axis (single panels at 110 dpi, pasted as they are into the overview) shows the full record's
    extremes, the spikes and the zero-crossing dips included."""
    meta = {"setpoint": SETPOINT, "stop_time": float(full[-1, 0])}
    dec = Decimator(NAMES, meta["stop_time"], len(full), SETPOINT)
    rng = np.random.default_rng(2)
    for chunk in np.split(full, np.sort(rng.integers(0, len(full), 50))):
        dec.update(chunk)
    res = dec.result(SimulationResult, meta, "completed")
    assert len(res) < len(full) / 10
    assert set(map(tuple, res.data)) <= set(map(tuple, full))           # rows of the record, unchanged
    assert check_every_column(res, full) == 3 + 1 + 2 + 2   # |x̃|,|ỹ|,|θ̃|; V; v, ω; ‖zd‖, δd (the overview shows these pixels)


def test_a_whole_record_is_drawn_through_the_same_envelope(full):
    """A script's record in memory (no store): plot_rows decimates it for the actual axes, exactly."""
    res = SimulationResult(NAMES, full, {"setpoint": SETPOINT, "stop_time": float(full[-1, 0])})
    assert check_every_column(res, full) == 8


def test_a_blank_panel_has_no_figure():
    """A baseline controller's record has no V and no oscillator: no lyapunov or oscillator figure."""
    names = ("time", "x", "y", "theta", "v", "omega")
    res = SimulationResult(names, np.column_stack([np.arange(50) * 0.1, np.ones((50, 5))]), {})
    assert sorted(panel_figures(res)) == ["commands", "errors", "overview", "path"]
