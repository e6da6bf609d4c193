"""Plots of a :class:`~orchestrate.results.result.SimulationResult` (matplotlib, PNG files).

``plot_result(res, out_dir)`` draws each panel once and writes ``path.png`` (x-y path with heading arrows and
the setpoint), ``errors.png`` (|x̃|, |ỹ|, |θ̃| on a log axis with the e^(−α1 t)
envelope), ``lyapunov.png`` (V(t) with V(0)e^(−2kt), eq. (33)), ``commands.png``
(v and ω), ``oscillator.png`` (‖zd‖ against δd, eq. (21)) and ``overview.png`` with all
of them: the panels' own pixels pasted into a grid under a title, with the summary in the last
cell. A panel whose signals the record does not have is not drawn and has no file (a
baseline controller has no ``V``, so no ``lyapunov.png``; no oscillator, no ``oscillator.png``;
``torques.png`` and ``motors.png`` only for the dynamic plants). ``animate(res, path)`` writes a
GIF (or MP4 when ffmpeg exists) of the robot.

The axes sit at fixed places (:mod:`orchestrate.results.plot_layout`, no ``tight_layout``) and a
long record is drawn through its exact min/max envelope per pixel column of each time axis
(:meth:`~orchestrate.results.plot_layout.Layout.envelope_rows`), so no peak disappears. Figures are
made with :class:`matplotlib.figure.Figure` on an Agg canvas (no pyplot state). Titles are placed
at a fixed height (``y=1.0``, where matplotlib puts them anyway when no tick labels are on top), so
drawing does not measure every tick label to place them.
"""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from orchestrate.textfile import atomic_write_file
from orchestrate.results.plot_axes import label_axes, log_y, ticks_in_view, time_axis, time_panel, zeros_aligned
from orchestrate.results.plot_layout import OVERVIEW_TITLE_PX, PANEL_DPI, Layout, time_limits
from orchestrate.controllers.dixon.bounds import input_norm
from orchestrate.results.summary import format_number, theorem1_for_meta, theorem1_lines

__all__ = ["plot_result", "animate", "PANELS", "panel_figures", "plot_rows", "warm_up"]

_TINY = 1e-300
#: Records longer than this are drawn through their per-pixel-column envelope.
KEEP_ALL = 20000

#: zlib level of the PNGs: 1 encodes in a fifth of the time of level 6 for files ~1.1x larger
#: (flat-coloured line plots compress well at any level).
PNG_COMPRESSION = 1

#: Text drawn with FreeType's outlines as they are (no hinting): at 110 dpi the glyphs differ from the
#: hinted ones by a fraction of a pixel, and the hinter's grid fitting is ~0.08 s of a run's plots.
RENDER_RC = {"text.hinting": "no_hinting"}


def _gains(res) -> dict:
    return res.meta.get("gains", {}) or {}


def draw_path(ax, res) -> None:
    """x-y path, heading arrows along it, start and setpoint poses."""
    x, y, th = res["x"], res["y"], res["theta"]
    sp = res.setpoint
    ax.plot(x, y, color="C0", lw=1.5, label="path")
    span = max(np.ptp(x), np.ptp(y), 0.1)
    # heading arrows at equal path-length intervals (time samples bunch up near the goal)
    s = np.r_[0.0, np.cumsum(np.hypot(np.diff(x), np.diff(y)))]
    idx = np.unique(np.searchsorted(s, np.linspace(0, s[-1], 12)[:-1]))
    ax.quiver(x[idx], y[idx], np.cos(th[idx]), np.sin(th[idx]), color="C0", angles="uv",
              scale_units="xy", scale=10 / span, width=0.005, alpha=0.9)
    ax.quiver([x[0]], [y[0]], [np.cos(th[0])], [np.sin(th[0])], color="C2", angles="uv",
              scale_units="xy", scale=6 / span, width=0.007, label="start")
    ax.quiver([sp[0]], [sp[1]], [np.cos(sp[2])], [np.sin(sp[2])], color="C3", angles="uv",
              scale_units="xy", scale=6 / span, width=0.007, label="setpoint")
    ax.plot([sp[0]], [sp[1]], "o", color="C3", ms=6)
    ax.set_aspect("equal", adjustable="datalim")
    label_axes(ax, "y [m]", "Path", xlabel="x [m]")
    ax.legend(loc="best", fontsize=8)


def _split(ax, top_fraction: float = 0.5, gap: float = 0.06):
    """Split the axes ``ax`` (its place in the figure) into two stacked axes sharing the time axis;
    return (upper, lower). The upper one is ``ax`` itself, its time tick labels hidden."""
    x0, y0, w, h = ax.get_position().bounds
    g = gap * h
    h_top = (h - g) * top_fraction
    ax.set_position((x0, y0 + h - h_top, w, h_top))
    low = ax.figure.add_axes((x0, y0, w, h - g - h_top), sharex=ax)
    ax.tick_params(labelbottom=False)
    return ax, low


def _theorem1(res):
    """Theorem 1's constants for ``res`` (None unless it is a record of the kinematic law (13)-(17))."""
    if not hasattr(res, "meta") or len(res) == 0 or not all(n in res for n in ("x", "y", "theta")):
        return None
    return theorem1_for_meta(res.meta, [float(res[n][0]) for n in ("x", "y", "theta")])


def _floor_line(ax, res) -> None:
    dmin = float(_gains(res).get("delta_min", 0.0))
    if dmin > 0:
        ax.axhline(dmin, color="gray", ls=":", lw=1, label=f"δ_min = {dmin:g}")


def draw_errors(ax, res) -> None:
    """|x̃|, |ỹ| [m] (upper axes) and |θ̃| [rad] (lower) of (7) on log axes, each with Theorem 1's
    bound β0·e^(−β1 t) (28), its constants computed from the start pose and the gains
    (:func:`~orchestrate.controllers.dixon.bounds.theorem1_bound`), not fitted to the run."""
    t = res.time
    e = res.errors()
    bound = _theorem1(res)
    top, low = _split(ax)
    for a, series, unit in ((top, (("x_err", "|x̃|"), ("y_err", "|ỹ|")), "m"), (low, (("theta_err", "|θ̃|"),), "rad")):
        log_y(a)
        time_axis(a, res)
        mags = [np.abs(e[n]) for n, _ in series]
        for m, (n, lab), c in zip(mags, series, ("C0", "C1") if unit == "m" else ("C2",)):
            a.plot(t, np.maximum(m, _TINY), lw=1.2, color=c, label=f"{lab} [{unit}]")
        if bound is not None:
            a.plot(t, bound.error_bound(t - t[0]), "k--", lw=1,
                   label=("Theorem 1 (28): β0·e^(−β1 t)" + (" + δ_min term" if bound.floor else "")
                          + f", β0 = {bound.beta0:.3g}, β1 = {bound.beta1:g}"))
        _floor_line(a, res)
        worst = np.maximum.reduce(mags)
        pos = worst[np.isfinite(worst) & (worst > 0)]
        lo = max(np.min(pos) if pos.size else 1e-16, 1e-16)
        a.set_ylim(lo / 3, None)
        a.set_ylabel(f"{'position' if unit == 'm' else 'heading'} error [{unit}]")
        a.grid(True, which="both", alpha=0.3)
        a.legend(loc="upper right", fontsize=7)
    low.set_xlabel("time [s]")
    top.set_title("Pose errors (7) and Theorem 1's bound (28)" if bound is not None else "Pose errors (7)", y=1.0)


def draw_lyapunov(ax, res) -> None:
    """V(t) of (30) against V(0)·e^(−2kt) of (33); with backstepping also V₂ = V + ½ηᵀMη.

    (32) holds for the law in continuous time. In sampled mode the command is held between samples
    (zero-order hold), so V departs from (33) by an amount that shrinks with the step; the figure
    draws that departure |V − V(0)e^(−2kt)| and says so."""
    t = time_panel(ax, res, "V", log=True)
    if t is None:
        return
    V = res["V"]
    ax.plot(t, np.maximum(V, _TINY), lw=1.5, label="V(t) (30)")
    g = _gains(res)
    if "k" in g:
        ideal = V[0] * np.exp(-2 * g["k"] * (t - t[0]))
        ax.plot(t, ideal, "k--", lw=1, label=f"V(0)·e^(−2kt) (33), k = {g['k']:g}")
        mode = str(res.meta.get("mode", "")) if hasattr(res, "meta") else ""
        if mode.startswith("sampled"):
            dep = np.abs(V - ideal)
            ax.plot(t, np.maximum(dep, _TINY), color="C3", lw=0.8, ls=":",
                    label=f"|V − V(0)e^(−2kt)|: zero-order hold, h = {res.meta.get('step')} s")
            ax.text(0.02, 0.03, "sampled mode: u is held between samples, so (32) holds only to O(h)",
                    transform=ax.transAxes, fontsize=7, color="C3")
    if "V2" in res:
        ax.plot(t, np.maximum(res["V2"], _TINY), lw=1.2, label="V₂(t) (backstepping)")
    pos = V[np.isfinite(V) & (V > 0)]
    if pos.size:        # the limits of V itself (a zero departure drawn at 1e-300 must not stretch the axis)
        ax.set_ylim(max(np.min(pos), 1e-30) / 3, np.max(pos) * 3)
    label_axes(ax, "V = ½w² + ½‖z̃‖² [m², rad²]", "Lyapunov function (30) and (33)")
    ax.legend(loc="upper right", fontsize=7)


def _input_norm(res) -> np.ndarray:
    """‖u‖ of the transformed input (9) from the record (:func:`~orchestrate.controllers.dixon.bounds.input_norm`)."""
    e = res.errors()
    return input_norm(res["v"], res["omega"], np.c_[e["x_err"], e["y_err"], e["theta_err"]], res["theta"])


def draw_commands(ax, res) -> None:
    """The commands v [m/s] (left axis) and ω [rad/s] (right axis); for the kinematic law also ‖u‖ of
    (9) on a log axis below with Remark 3's bound (40)."""
    t = res.time
    bound = _theorem1(res) if all(n in res for n in ("v", "omega", "x", "y", "theta")) else None
    top, low = _split(ax, 0.55) if bound is not None else (ax, None)
    time_axis(top, res)
    handles = []
    if "v" in res:
        handles += top.plot(t, res["v"], color="C0", lw=1.2, label="v [m/s]")
    top.axhline(0, color="k", lw=0.5)
    top.set_ylabel("v [m/s]")
    if "omega" in res:
        right = top.twinx()
        handles += right.plot(t, res["omega"], color="C1", lw=1.2, label="ω [rad/s]")
        right.set_ylabel("ω [rad/s]")
        zeros_aligned(top, right)
    top.grid(True, alpha=0.3)
    top.legend(handles, [h.get_label() for h in handles], loc="upper right", fontsize=7)
    top.set_title("Commands v, ω" + (" and ‖u‖ (9) with Remark 3's bound (40)" if bound is not None else ""), y=1.0)
    if low is None:
        top.set_xlabel("time [s]")
        return
    log_y(low)
    time_axis(low, res)
    un = _input_norm(res)
    low.plot(t, np.maximum(un, _TINY), color="C4", lw=1.2, label="‖u‖ (9)")
    low.plot(t, bound.input_bound(t - t[0]), "k--", lw=1, label="Remark 3 (40)")
    pos = un[np.isfinite(un) & (un > 0)]
    low.set_ylim(max(np.min(pos) if pos.size else 1e-16, 1e-16) / 3, None)
    label_axes(low, "‖u‖ [rad/s, m/s]")
    low.legend(loc="upper right", fontsize=7)


def draw_oscillator(ax, res) -> None:
    """‖zd‖ of the oscillator (15) against δd of (17): equal by (21)."""
    t = time_panel(ax, res, "zd1", log=True)
    if t is None:
        return
    ax.plot(t, np.hypot(res["zd1"], res["zd2"]), lw=2.5, alpha=0.6, label="‖zd‖")
    ax.plot(t, res["delta_d"], "k--", lw=1, label="δd")
    label_axes(ax, "radius [rad, m]", "Oscillator radius ‖z_d‖ (15) and δ_d (17): equal by (21)")
    ax.legend(loc="best", fontsize=8)


def draw_torques(ax, result) -> None:
    """Wheel torques ``tau_R, tau_L`` [N.m] and (right axis) the velocity errors ``eta`` vs time."""
    t = time_panel(ax, result, "tau_R")
    if t is None:
        return
    ax.plot(t, result["tau_R"], color="C0", lw=1.2, label="τ_R [N·m]")
    ax.plot(t, result["tau_L"], color="C1", lw=1.2, label="τ_L [N·m]")
    ax.axhline(0, color="k", lw=0.5)
    tau_max = (result.meta.get("backstepping") or {}).get("tau_max") if hasattr(result, "meta") else None
    if tau_max:
        for s in (1, -1):
            ax.axhline(s * tau_max, color="gray", ls=":", lw=1)
    label_axes(ax, "torque [N·m]", "Wheel torques and velocity errors")
    handles, labels = ax.get_legend_handles_labels()
    if "eta1" in result:
        ax2 = ax.twinx()
        ax2.plot(t, result["eta1"], color="C2", lw=1, ls="--", label="η1 = v_c − v [m/s]")
        ax2.plot(t, result["eta2"], color="C3", lw=1, ls="--", label="η2 = ω_c − ω [rad/s]")
        ax2.set_ylabel("velocity error [m/s, rad/s]")
        zeros_aligned(ax, ax2)
        h2, l2 = ax2.get_legend_handles_labels()
        handles, labels = handles + h2, labels + l2
    ax.legend(handles, labels, loc="best", fontsize=8)


def _draw_amplifier(ax, res) -> None:
    """The friction plant's applied voltages (dotted), its limit +-V_max (the run's ``amplifier`` meta)
    and the spans in which a wheel sticks (shaded; ``stuck_R``, ``stuck_L`` are 1 while stuck)."""
    for n, c in (("V_R_applied", "C0"), ("V_L_applied", "C1")):
        if n in res:
            ax.plot(res.time, res[n], color=c, lw=1.0, ls=":", label=f"{n} [V]")
    v_max = (res.meta.get("amplifier") or {}).get("V_max") if hasattr(res, "meta") else None
    if v_max and "V_R_applied" in res:
        for s in (1, -1):
            ax.axhline(s * v_max, color="gray", ls="--", lw=0.8, label="±V_max" if s > 0 else None)
    for n, c in (("stuck_R", "C0"), ("stuck_L", "C1")):
        if n in res:
            ax.fill_between(res.time, 0, 1, where=np.asarray(res[n]) > 0.5, color=c, alpha=0.12, lw=0,
                            transform=ax.get_xaxis_transform(), label=f"{n[-1]} wheel stuck")


def draw_motors(ax, res) -> None:
    """Armature voltages V_R, V_L [V] and (right axis) currents i_R, i_L with their references [A]."""
    t = time_panel(ax, res, "V_R")
    if t is None:
        return
    for n, c in (("V_R", "C0"), ("V_L", "C1")):
        ax.plot(t, res[n], color=c, lw=1.2, label=f"{n} [V]")
    _draw_amplifier(ax, res)
    label_axes(ax, "voltage [V]", "Motor voltages and currents")
    ax2 = ax.twinx()
    for n, c in (("i_R", "C2"), ("i_L", "C3")):
        if n in res:
            ax2.plot(t, res[n], color=c, lw=1.0, label=f"{n} [A]")
        if f"{n}_ref" in res:
            ax2.plot(t, res[f"{n}_ref"], color=c, lw=1.0, ls="--", label=f"{n} ref")
    ax2.set_ylabel("current [A]")
    lines = ax.get_legend_handles_labels(), ax2.get_legend_handles_labels()
    ax.legend(lines[0][0] + lines[1][0], lines[0][1] + lines[1][1], loc="best", fontsize=8)


PANELS = {"path": draw_path, "errors": draw_errors, "lyapunov": draw_lyapunov,
          "commands": draw_commands, "oscillator": draw_oscillator, "torques": draw_torques,
          "motors": draw_motors}


def warm_up() -> None:
    """Find and open the fonts the figures use (sans-serif, and monospace for the summary);
    :class:`~orchestrate.results.store.ResultStore` calls it in a thread while the run computes, after
    this module's import (matplotlib's, the part that saves the run's end ~0.4 s of waiting). It draws no
    figure: a warm-up figure cost ~0.035 s of CPU and made the real ones no faster (the glyphs are
    rendered per draw, the per-artist work is per figure), and CPU is what the plots' budget counts."""
    from matplotlib.font_manager import FontProperties, findfont, get_font

    for family in ("sans-serif", "monospace"):
        get_font(findfont(FontProperties(family=[family])))


def plot_rows(res):
    """``res`` itself, or for a record longer than :data:`KEEP_ALL` the rows of its exact min/max
    envelope per pixel column of every time axis of the figures. Exact also for the rows the result
    store kept while the run streamed (a superset of that envelope, :class:`~orchestrate.results.store.Decimator`)."""
    if len(res) <= KEEP_ALL:
        return res
    t = res.time
    limits = time_limits(float(t[0]), float(t[-1]))
    keep = Layout.for_names(res.names).envelope_rows(res.data, res.names, res.setpoint, limits)
    out = type(res)(res.names, res.data[keep], res.meta, res.status)
    out.totals = res.summary()      # the summary panel tells of every row
    return out


def panel_figures(res, only=None) -> dict:
    """The single-panel figures of :func:`plot_result` (name -> (Figure, dpi)), drawn, not saved, and
    ``"overview"``: the figure of the overview's title and summary cell (the panels' cells are left blank:
    :func:`plot_result` pastes the panels' own pixels there). ``only``: a subset of the panel names and ``"overview"``.
    ``res`` is drawn through :func:`plot_rows`."""
    res = plot_rows(res)
    lay = Layout.for_names(res.names)
    figs = {}
    for name in lay.panels:
        if only is None or name in only:
            fig = Figure(figsize=lay.panel_size(name), dpi=PANEL_DPI)
            FigureCanvasAgg(fig)
            PANELS[name](fig.add_axes(lay.panel_rect(name)), res)
            ticks_in_view(fig)
            figs[name] = (fig, PANEL_DPI)
    if only is None or "overview" in only:
        figs["overview"] = (_overview_text_figure(res, lay), PANEL_DPI)
    return figs


def _overview_text_figure(res, lay: Layout):
    """The overview's text: the title band over its summary cell, one figure (the title band's width is
    the overview's; the summary sits at the right end, under it)."""
    W, _ = lay.overview_px()
    x, _, w, h = lay.overview_cells()[-1]
    fh = OVERVIEW_TITLE_PX + h
    fig = Figure(figsize=(W / PANEL_DPI, fh / PANEL_DPI), dpi=PANEL_DPI)
    FigureCanvasAgg(fig)
    _summary_panel(fig.add_axes((x / W, 0.0, w / W, h / fh)), res)
    title = (res.meta.get("title")
             or f"{res.meta.get('controller', 'controller')} on {Path(str(res.meta.get('plant', 'plant'))).name}")
    fig.text(0.5, 1.0 - 0.5 * OVERVIEW_TITLE_PX / fh, f"{title} — {res.status}", fontsize=12, ha="center", va="center")
    return fig


def _pixels(fig) -> np.ndarray:
    """The figure rendered (Agg) as an RGB array (rows x columns x 3): its background is opaque."""
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[:, :, :3]


def _write_png(path: Path, rgb: np.ndarray) -> None:
    """``rgb`` (rows x columns x 3, uint8) as an RGB PNG at :data:`PANEL_DPI`, pixel for pixel
    (Pillow, as matplotlib's own writer, but given the RGB array itself: matplotlib's ``imsave`` adds an
    alpha channel, half again the encoding time), written by temp name + rename."""
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(rgb, dtype=np.uint8), "RGB").save(
        buf, format="png", compress_level=PNG_COMPRESSION, dpi=(PANEL_DPI, PANEL_DPI))
    atomic_write_file(Path(path), lambda tmp: tmp.write_bytes(buf.getvalue()))


def plot_result(res, out_dir: Path, only=None) -> dict[str, Path]:
    """Write each panel as its own PNG and all of them in ``overview.png`` (or only the figures named
    in ``only``); return the paths.

    Each panel is drawn once: ``overview.png`` is its title and summary cell with every panel's own
    pixels pasted into its cell (:meth:`~orchestrate.results.plot_layout.Layout.overview_cells`), so it
    shows exactly what the single PNGs show, at their resolution, for the cost of pasting them.
    The figures are made and drawn under :data:`RENDER_RC`.
    """
    with matplotlib.rc_context(RENDER_RC):
        return _write_figures(res, Path(out_dir), only)


def _write_figures(res, out_dir: Path, only) -> dict[str, Path]:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    lay = Layout.for_names(res.names)
    want_overview = only is None or "overview" in only
    figs = panel_figures(res, None if want_overview else only)
    files: dict[str, Path] = {}
    pixels = {}
    for name, (fig, _dpi) in figs.items():
        if name == "overview":
            continue
        pixels[name] = _pixels(fig)
        if only is None or name in only:
            files[name] = out_dir / f"{name}.png"
            _write_png(files[name], pixels[name])
    if want_overview:
        W, H = lay.overview_px()
        canvas = np.full((H, W, 3), 255, dtype=np.uint8)
        text = _pixels(figs["overview"][0])     # the title band and, under its right end, the summary cell
        canvas[:OVERVIEW_TITLE_PX] = text[:OVERVIEW_TITLE_PX]
        x, y, w, h = lay.overview_cells()[-1]
        canvas[y:y + h, x:x + w] = text[OVERVIEW_TITLE_PX:OVERVIEW_TITLE_PX + h, x:x + w]
        for name, (x, y, w, h) in zip(lay.panels, lay.overview_cells()):
            img = pixels[name]
            dy, dx = (h - img.shape[0]) // 2, (w - img.shape[1]) // 2     # centred in its cell
            canvas[y + dy:y + dy + img.shape[0], x + dx:x + dx + img.shape[1]] = img
        files["overview"] = out_dir / "overview.png"
        _write_png(files["overview"], canvas)
    return files


def _summary_panel(ax, res) -> None:
    s = res.summary()
    fe = s.get("final_error", {})
    g = [f"{k}={v:.4g}" for k, v in _gains(res).items() if isinstance(v, (int, float))]
    lines = [
        f"mode: {res.meta.get('mode')}   step: {res.meta.get('step')} s",
        *("gains: " + ", ".join(g[i:i + 3]) if i == 0 else "       " + ", ".join(g[i:i + 3])
          for i in range(0, len(g), 3)),
        f"final |x̃|, |ỹ|: {abs(fe.get('x_err', np.nan)):.3g}, {abs(fe.get('y_err', np.nan)):.3g} m",
        f"final |θ̃|: {abs(fe.get('theta_err', np.nan)):.3g} rad",
        f"settling (1 cm, 1°): {s.get('settling_time_1cm_1deg')} s",
        f"peak |v|: {format_number(s.get('peak_abs_v'))} m/s   peak |ω|: {format_number(s.get('peak_abs_omega'))} rad/s",
        *(theorem1_lines(s) or [f"fitted decay rate: {format_number(s.get('fitted_decay_rate'))} 1/s"]),
    ]
    ax.axis("off")
    ax.text(0.02, 0.95, "\n".join(lines), va="top", family="monospace", fontsize=8, transform=ax.transAxes)


def animate(res, path: str | Path, frames: int = 150, fps: int = 25) -> Path:
    """Animate the robot (body, wheels, heading) driving to its setpoint; GIF, or MP4 if ``path`` ends in .mp4."""
    from matplotlib import animation
    from matplotlib.patches import Polygon

    path = Path(path)
    res = plot_rows(res)        # the trail goes through every time pixel column's extremes of x and y
    x, y, th, t = res["x"], res["y"], res["theta"], res.time
    sp = res.setpoint
    # frames equally spaced in time (a decimated record has more rows where the signals move)
    idx = np.unique(np.minimum(np.searchsorted(t, np.linspace(t[0], t[-1], frames)), len(t) - 1))
    span = max(np.ptp(np.r_[x, sp[0]]), np.ptp(np.r_[y, sp[1]]), 0.5)
    size = 0.06 * span
    fig = Figure(figsize=(6, 6))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.set_aspect("equal")
    pad = 0.15 * span + size
    ax.set_xlim(min(x.min(), sp[0]) - pad, max(x.max(), sp[0]) + pad)
    ax.set_ylim(min(y.min(), sp[1]) - pad, max(y.max(), sp[1]) + pad)
    ax.grid(True, alpha=0.3)
    ax.plot([sp[0]], [sp[1]], "o", color="C3")
    ax.quiver([sp[0]], [sp[1]], [np.cos(sp[2])], [np.sin(sp[2])], color="C3", angles="uv", scale_units="xy", scale=1 / (2 * size))
    trail, = ax.plot([], [], color="C0", lw=1)
    body = Polygon(np.zeros((3, 2)), closed=True, color="C0", alpha=0.8)
    ax.add_patch(body)
    label = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", family="monospace")
    shape = np.array([[1.6, 0.0], [-0.8, 0.9], [-0.8, -0.9]]) * size

    def frame(j):
        i = idx[j]
        c, s = np.cos(th[i]), np.sin(th[i])
        body.set_xy(shape @ np.array([[c, s], [-s, c]]) + [x[i], y[i]])
        trail.set_data(x[:i + 1], y[:i + 1])
        label.set_text(f"t = {t[i]:6.2f} s")
        return body, trail, label

    anim = animation.FuncAnimation(fig, frame, frames=len(idx), blit=True)
    if path.suffix == ".mp4":
        anim.save(path, writer=animation.FFMpegWriter(fps=fps))
    else:
        anim.save(path, writer=animation.PillowWriter(fps=fps))
    return path
