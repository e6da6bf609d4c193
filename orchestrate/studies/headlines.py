"""The few lines a study ends with: its conclusions, not its table (the table stays in the study's files).

    for line in benchmark_headline(table.rows, limits=(0.5, 1.5)):
        print(line)

Each function takes what the study returns (rows, summaries, cells, the report dict) and returns a
list of lines; none reads a file or prints. A number is formatted with three significant digits.
"""

from __future__ import annotations

import math
from typing import Any, Iterable, Mapping, Sequence

from orchestrate.results.summary import format_number

__all__ = ["benchmark_headline", "cascade_headline", "compare_headline", "motor_headline", "robustness_headline", "sweep_headline"]


def _fmt(v: Any, unit: str = "") -> str:
    """``v`` as the summary's lines show a number (:func:`~orchestrate.results.summary.format_number`), then
    ``unit``; ``n/a`` alone for None or a non-finite number."""
    text = format_number(None if v is None else float(v))
    return text if text == "n/a" or not unit else f"{text} {unit}"


def _finite(v: Any) -> float | None:
    """``v`` as a float, or None when it is missing or not finite (a NaN settling time is "did not
    settle", not a time to rank)."""
    if v is None:
        return None
    x = float(v)
    return x if math.isfinite(x) else None


def _per_law(rows: Iterable[Mapping[str, Any]]) -> dict[str, list[Mapping[str, Any]]]:
    out: dict[str, list[Mapping[str, Any]]] = {}
    for r in rows:
        out.setdefault(str(r["controller"]), []).append(r)
    return out


def _settling_lines(settled: Mapping[str, float], unsettled: Sequence[str], ranked_label: str,
                    unsettled_label: str) -> list[str]:
    """A headline's settling lines: the laws that settled, fastest first (ties by name), then those that did not.

    Parameters
    ----------
    settled : mapping
        ``{law: settling time [s]}``.
    unsettled : sequence of str
        The laws (with any note) that did not settle.
    ranked_label, unsettled_label : str
        The two lines' labels.

    Returns
    -------
    list of str
        None, one or two lines.
    """
    lines = []
    if settled:
        ranked = sorted(settled, key=lambda k: (settled[k], k))
        lines.append(f"  {ranked_label}: " + ", ".join(f"{law} {_fmt(settled[law], 's')}" for law in ranked))
    if unsettled:
        lines.append(f"  {unsettled_label}: " + ", ".join(unsettled))
    return lines


def benchmark_headline(rows: Sequence[Mapping[str, Any]], limits: Sequence[float] | None = None) -> list[str]:
    """The benchmark's conclusions: the laws ranked by their worst settling time over the scenarios,
    the ones that did not settle on some scenario, the limits' verdict and the least control energy.

    Parameters
    ----------
    rows : the benchmark table's rows (``scenario``, ``controller``, ``settling_time_s``,
        ``peak_abs_v_m_s``, ``peak_abs_omega_rad_s``, ``control_energy``, ``within_limits``).
    limits : ``(v_max, omega_max)`` [m/s, rad/s] the rows were checked against, or None.

    Returns
    -------
    list of str
    """
    if not rows:
        return ["benchmark: no runs"]
    laws = _per_law(rows)
    n_sc = len({r["scenario"] for r in rows})
    settled, unsettled = {}, []
    for law, rs in laws.items():
        times = [_finite(r.get("settling_time_s")) for r in rs]
        if any(t is None for t in times):
            unsettled.append(f"{law} ({sum(t is None for t in times)}/{len(rs)})")
        else:
            settled[law] = max(times)
    lines = [f"benchmark: {len(laws)} law(s) x {n_sc} scenario(s)"]
    lines += _settling_lines(settled, unsettled, "fastest worst-case settling (1 cm, 1 deg)",
                             "did not settle on every scenario")
    if limits is not None:
        inside = [law for law, rs in laws.items() if all(r.get("within_limits") for r in rs)]
        outside = [f"{law} (peak |v| {_fmt(max(float(r.get('peak_abs_v_m_s') or math.nan) for r in rs), 'm/s')}, "
                   f"|omega| {_fmt(max(float(r.get('peak_abs_omega_rad_s') or math.nan) for r in rs), 'rad/s')})"
                   for law, rs in laws.items() if law not in inside]
        lines.append(f"  within the limits |v| <= {limits[0]:g} m/s, |omega| <= {limits[1]:g} rad/s on every "
                     f"scenario: {', '.join(inside) or 'none'}")
        if outside:
            lines.append("  beyond them: " + ", ".join(outside))
    energy = {law: sum(float(r.get("control_energy") or math.inf) for r in rs) for law, rs in laws.items()}
    if any(math.isfinite(e) for e in energy.values()):
        least = min(energy, key=lambda k: (energy[k], k))
        lines.append(f"  least control energy (sum over the scenarios): {least} {_fmt(energy[least])}")
    return lines


def cascade_headline(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """compare-cascades' conclusions: the laws ranked by settling time (those that did not settle named),
    the least energy drawn, and each law's peak voltage (with its time at the limit) and current.

    Parameters
    ----------
    rows : the comparison's rows (``law``, ``settling_time_s``, ``peak_abs_V_V``, ``saturated_s``,
        ``peak_abs_i_A``, ``energy_drawn_J``).

    Returns
    -------
    list of str
    """
    if not rows:
        return ["compare-cascades: no runs"]
    settled = {str(r["law"]): t for r in rows if (t := _finite(r.get("settling_time_s"))) is not None}
    unsettled = [str(r["law"]) for r in rows if _finite(r.get("settling_time_s")) is None]
    lines = [f"compare-cascades: {len(rows)} law(s)"]
    lines += _settling_lines(settled, unsettled, "settling (1 cm, 1 deg), fastest first", "did not settle")
    drawn = {str(r["law"]): e for r in rows if (e := _finite(r.get("energy_drawn_J"))) is not None}
    if drawn:
        least = min(drawn, key=lambda k: (drawn[k], k))
        others = ", ".join(f"{law} {_fmt(drawn[law], 'J')}" for law in drawn if law != least)
        lines.append(f"  least energy drawn: {least} {_fmt(drawn[least], 'J')}" + (f" ({others})" if others else ""))
    lines.append("  peak |V|, |i|: " + ", ".join(
        f"{r['law']} {_fmt(r.get('peak_abs_V_V'), 'V')}"
        + (f" ({_fmt(r.get('saturated_s'), 's')} at the limit)" if float(r.get("saturated_s") or 0.0) > 0 else "")
        + f", {_fmt(r.get('peak_abs_i_A'), 'A')}" for r in rows))
    return lines


def compare_headline(report: Any) -> str:
    """The comparison's conclusion beyond PASS/FAIL: the signal nearest its tube's edge (or furthest out),
    as its largest deviation in units of the tube's half-width; ``""`` without signals.

    Parameters
    ----------
    report : a comparison report (``signals``, each with ``name``, ``max_abs_deviation``, ``tube_width``).

    Returns
    -------
    str
    """
    def used(s) -> float:
        dev, width = float(s.max_abs_deviation), float(s.tube_width)
        if not math.isfinite(dev):
            return math.inf
        return dev / width if width > 0 else (0.0 if dev == 0 else math.inf)
    signals = list(getattr(report, "signals", []))
    if not signals:
        return ""
    worst = max(signals, key=used)
    return (f"closest to its tube's edge: {worst.name}, max|dev| = {used(worst):.3g} x the tube's half-width"
            + (" (outside)" if used(worst) > 1 else ""))


def sweep_headline(summary: Mapping[str, Any]) -> list[str]:
    """The sweep's conclusions: the converged fraction and failures, the settling-time spread, the slowest runs.

    Parameters
    ----------
    summary : :meth:`orchestrate.studies.sweep.SweepResult.summary`.

    Returns
    -------
    list of str
    """
    st = summary["settling_time_s"]
    lines = [f"sweep: {summary['converged']}/{summary['n']} runs converged "
             f"({100 * summary['converged_fraction']:.1f} %), {len(summary['failed'])} failed",
             f"  settling time min / median / p90 / max = {_fmt(st['min'])} / {_fmt(st['median'])} / "
             f"{_fmt(st.get('p90'))} / {_fmt(st['max'])} s"]
    worst = [w for w in summary.get("worst", []) if w.get("settling_time_s") is not None][:1]
    for w in worst:
        lines.append(f"  slowest: run {w['index']} from {tuple(round(float(c), 3) for c in w['initial'])}, "
                     f"{_fmt(w['settling_time_s'], 's')}")
    failed = summary["failed"][:3]
    if failed:
        lines.append("  failed: " + "; ".join(f"run {f['index']}: {f['status']}" for f in failed)
                     + (" ..." if len(summary["failed"]) > 3 else ""))
    return lines


def robustness_headline(cells: Sequence[Mapping[str, Any]]) -> list[str]:
    """The robustness study's conclusions, per law: the largest ultimate bound over the grid and the cell
    that gave it, and the cells where a run diverged.

    Parameters
    ----------
    cells : the study's cells (``law``, ``noise``, ``delay``, ``encoder_ticks``, ``seeds``, ``diverged``,
        ``ultimate_bound_m_max``).

    Returns
    -------
    list of str
    """
    if not cells:
        return ["robustness: no cells"]
    lines = [f"robustness: {len(cells)} cell(s), {sum(int(c['diverged']) for c in cells)} diverged run(s)"]
    for law in dict.fromkeys(c["law"] for c in cells):
        mine = [c for c in cells if c["law"] == law]
        finite = [c for c in mine if _finite(c.get("ultimate_bound_m_max")) is not None]
        where = lambda c: (f"noise {c['noise']:g}, delay {c['delay']:g} s"    # noqa: E731
                           + (f", {c['encoder_ticks']} ticks" if c.get("encoder_ticks") is not None else ""))
        text = f"  {law}: "
        if finite:
            top = max(finite, key=lambda c: float(c["ultimate_bound_m_max"]))
            low = min(finite, key=lambda c: float(c["ultimate_bound_m_max"]))
            text += (f"ultimate bound {_fmt(low['ultimate_bound_m_max'], 'm')} ({where(low)}) to "
                     f"{_fmt(top['ultimate_bound_m_max'], 'm')} ({where(top)})")
        bad = [c for c in mine if int(c["diverged"])]
        if bad:
            text += ("; " if finite else "") + "diverged at " + "; ".join(
                f"{where(c)} ({c['diverged']}/{c['seeds']})" for c in bad[:3]) + (" ..." if len(bad) > 3 else "")
        if not finite and not bad:
            text += "no finite ultimate bound"
        lines.append(text)
    return lines


def motor_headline(report: Mapping[str, Any]) -> list[str]:
    """The motor analysis's conclusions: the PI design and its margins, and the closed-loop checks' verdicts.

    Parameters
    ----------
    report : what :func:`orchestrate.studies.motor_analysis.run_motor_analysis` returns.

    Returns
    -------
    list of str
    """
    d = report["current_loop"]["continuous"]
    lines = [f"motor-analysis: PI current loop Kp = {d['kp']:.4g} V/A, Ki = {d['ki']:.4g} V/(A s), bandwidth "
             f"{d['bandwidth']:.1f} rad/s, phase margin {d['phase_margin']:.1f} deg"]
    lin = report.get("linearization")
    if isinstance(lin, Mapping):
        errs = [float(v) for point in lin.values() if isinstance(point, Mapping)
                for k, v in point.items() if k.startswith("rel_err_") and v is not None]
        if errs:
            lines.append(f"  the FMU's linearization (A, B, C, D at {len(lin)} points) matches the analytic model "
                         f"to {_fmt(max(errs))} (largest relative error)")
    elif isinstance(lin, str):
        lines.append(f"  linearization check {lin}")
    step = report.get("fmu_current_step")
    if isinstance(step, Mapping):
        lines.append(f"  on the FMU: current step within {_fmt(step.get('max_dev_i_R_A'), 'A')} of the model, rise time "
                     f"{_fmt(1e3 * float(step['rise_time_fmu_s']), 'ms')} (designed "
                     f"{_fmt(1e3 * float(step['rise_time_model_s']), 'ms')})")
    windup = report.get("fmu_anti_windup")
    if isinstance(windup, Mapping) and windup.get("runs"):
        rec = {aw: r.get("recovery_time_s") for aw, r in windup["runs"].items()}
        best = min((aw for aw in rec if rec[aw] is not None), key=lambda aw: float(rec[aw]), default=None)
        if best is not None:
            lines.append("  saturating step, recovery: " + ", ".join(
                f"{aw} {_fmt(1e3 * float(v), 'ms') if v is not None else 'n/a'}" for aw, v in rec.items())
                + f" (fastest: {best})")
    elif isinstance(report.get("fmu_checks"), str):
        lines.append(f"  FMU checks {report['fmu_checks']}")
    return lines
