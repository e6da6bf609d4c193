r"""Linear analysis of the motor-driven robot (``WMR.Plants.MotorDriven``) with python-control.

    params = MotorParams.from_plant(open_plant("fmus/MotorDriven_ME3.fmu"))   # the FMU's start values
    G = mode_transfer_functions(params)["common"]["V->i"]                      # control.TransferFunction
    run_motor_analysis("fmus/MotorDriven_ME3.fmu", "results/motor-analysis")   # report.md/.json + PNGs

The model (the plant's equations, the common/differential mode decomposition, what is exact
and what is an approximation) is :mod:`orchestrate.controllers.dynamic.motor_model`; this study
checks it against the FMU's directional derivatives, designs the PI current loop on it and
writes the report (``report.md``, ``report.json``, Bode and step plots).
"""

from __future__ import annotations

import itertools
import json
import logging
import math
from pathlib import Path
from typing import Any, Callable, Iterator

import control
import numpy as np

from orchestrate.controllers.dynamic.current_loop import (pi_closed_loop, design_plant, CurrentLoopBlock,
                                                          CurrentLoopDesignError, design_current_pi, loop_margins,
                                                          PIDesign, RATED_VOLTAGE, rise_time)
from orchestrate.controllers.dynamic.motor_model import (analytic_linearization, mode_state_space,
                                                         mode_transfer_functions, MODES, MOTOR_PARAMETERS,
                                                         MotorAnalysisError, MotorParams, PLANT_OUTPUTS,
                                                         wheel_plant, wheel_transfer_functions)
from orchestrate.cosim.master import simulate
from orchestrate.plant.adapter import open_plant
from orchestrate.plant.interface import interface_from_dict
from orchestrate.plant.linearize import linearize
from orchestrate.scenario.run import ensure_project_fmu
from orchestrate.scenario.scenario import PROJECT_FMU_DIR
from orchestrate.textfile import atomic_write_file, atomic_write_text
from orchestrate.results.signal_plot import agg_pyplot

logger = logging.getLogger(__name__)

__all__ = [
    "MotorAnalysisError",
    "MotorParams",
    "MOTOR_PARAMETERS",
    "MODES",
    "analytic_linearization",
    "mode_state_space",
    "mode_transfer_functions",
    "wheel_transfer_functions",
    "motor_interface",
    "wheel_plant",
    "loop_at_a_time",
    "run_motor_analysis",
]

#: Rated armature voltage [V]: the open-loop steps and the PI's limit.
RATED = RATED_VOLTAGE


def motor_interface():
    """The ``motor_driven`` interface of the project's MotorDriven FMUs, with the wheel speeds as outputs."""

    return interface_from_dict({"plant": "motor_driven", "outputs": {"w_R": "w_R", "w_L": "w_L"}},
                               "MotorDriven (built in)")


def loop_at_a_time(params: MotorParams, design) -> dict[str, float]:
    """Margins of the right wheel's current loop broken at its input with the left loop closed.

    ``L_R = C (P_RR - P_RL C P_LR/(1 + C P_LL))``, from the two-wheel plant :func:`wheel_plant`
    (ZOH-discretized for a sampled design) and the design's PI ``C``.
    """

    P = wheel_plant(params)
    if design.sample_time is not None:
        P = control.c2d(P, design.sample_time, "zoh")
    C = design.controller
    left = control.feedback(P, control.append(control.ss([], [], [], [[0.0]], P.dt), C), sign=-1)
    loop = C * left[0, 0]
    return loop_margins(loop)


# --------------------------------------------------------------------------------------
# report
# --------------------------------------------------------------------------------------
#: A moving operating point for the linearization check: (x, y, theta, v, omega, i_R, i_L), (V_R, V_L).
MOVING_POINT = ((0.3, -0.2, 0.7, 0.5, 0.8, 1.5, 0.5), (6.0, 4.0))
#: Designs the report compares: (label, sample time [s] or None, EMF feed-forward).
REPORT_DESIGNS: tuple[tuple[str, float | None, bool], ...] = (
    ("continuous", None, False),
    ("sampled h = 1 ms", 1e-3, False),
    ("sampled h = 0.1 ms", 1e-4, False),
    ("continuous + EMF feed-forward", None, True),
    ("sampled h = 1 ms + EMF feed-forward", 1e-3, True),
)
_FREQ = np.geomspace(1e-1, 3e4, 800)


def _numbers(values) -> list:
    """Poles/zeros as JSON: a real number, or ``[re, im]`` when complex."""
    out = []
    for z in np.atleast_1d(values):
        z = complex(z)
        out.append(z.real if abs(z.imag) <= 1e-9 * max(1.0, abs(z)) else [z.real, z.imag])
    return sorted(out, key=lambda v: -abs(complex(*v) if isinstance(v, list) else v))


def _tf_summary(G: control.LTI) -> dict[str, Any]:
    return {"poles": _numbers(G.poles()), "zeros": _numbers(G.zeros()), "dc_gain": float(np.real(G.dcgain()))}


def _rel_err(a: np.ndarray, b: np.ndarray) -> float:
    scale = np.abs(b).max()
    return float(np.abs(a - b).max() / scale) if scale > 0 else float(np.abs(a - b).max())


def _linearization_check(plant, params: MotorParams) -> dict[str, Any]:

    out: dict[str, Any] = {}
    plant.initialize()
    try:
        for label, (x, u) in (("rest", (np.zeros(7), np.zeros(2))), ("moving", MOVING_POINT)):
            fmu = linearize(plant, 0.0, x, u, outputs=list(PLANT_OUTPUTS))
            ref = analytic_linearization(params, x, u)
            out[label] = {"x": list(map(float, x)), "u": list(map(float, u)),
                          **{f"rel_err_{m}": _rel_err(getattr(fmu, m), getattr(ref, m)) for m in "ABCD"},
                          "eigenvalues": _numbers(np.linalg.eigvals(fmu.A))}
    finally:
        plant.close()
    return out


def _fmu_closed_loop(plant, params: MotorParams, bandwidth: float, phase_margin: float,
                     outer_bandwidth: float) -> tuple[dict[str, Any], dict[str, Any]]:
    """The sampled design on the FMU itself: a current step vs the model, and a saturating step."""

    h = 1e-4 if plant.kind == "ME" else 1e-3
    d = design_current_pi(params, bandwidth, phase_margin, sample_time=h, outer_bandwidth=outer_bandwidth)
    step = 2.0
    res = simulate(plant, CurrentLoopBlock(d.current_pi(), (step, 0.0)), stop_time=0.05, step=h)
    t = res["time"]
    yc = control.step_response(pi_closed_loop(d.kp, d.ki, design_plant(params, "common", False, h)[0], h), t).outputs
    yd = control.step_response(pi_closed_loop(d.kp, d.ki, design_plant(params, "differential", False, h)[0], h), t).outputs
    model_R, model_L = step * (yc + yd) / 2, step * (yc - yd) / 2
    both = simulate(plant, CurrentLoopBlock(d.current_pi(), (step, step)), stop_time=0.05, step=h)
    track = {"sample_time": h, "step_A": step, "kp": d.kp, "ki": d.ki,
             "max_dev_i_R_A": float(np.abs(res["i_R"] - model_R).max()),
             "max_dev_i_L_A": float(np.abs(res["i_L"] - model_L).max()),
             "rise_time_model_s": d.rise_time, "rise_time_fmu_s": rise_time(both["time"], both["i_R"], step),
             "series": {"t": t, "i_R": res["i_R"], "model_i_R": model_R, "i_L": res["i_L"], "model_i_L": model_L}}

    t_switch, hi, lo = 0.15, 10.0, -2.0
    ref = lambda tt: (hi, hi) if tt < t_switch else (lo, lo)  # noqa: E731
    windup: dict[str, Any] = {"sample_time": h, "i_ref": [hi, lo], "t_switch": t_switch, "runs": {}}
    for aw in ("back-calculation", "clamping", "none"):
        r = simulate(plant, CurrentLoopBlock(d.current_pi(anti_windup=aw), ref), stop_time=0.5, step=h)
        tt, e = r["time"], r["i_R"] - r["i_R_ref"]
        after = tt >= t_switch
        outside = np.flatnonzero(after & (np.abs(e) > 0.02 * (hi - lo)))
        windup["runs"][aw] = {"max_abs_V": float(np.abs(np.r_[r["V_R"], r["V_L"]]).max()),
                              "recovery_time_s": float(tt[outside[-1]] - t_switch) if outside.size else 0.0,
                              "iae_after_switch_As": float(np.trapezoid(np.abs(e[after]), tt[after])),
                              "series": {"t": tt, "i_R": r["i_R"], "V_R": r["V_R"], "i_ref": r["i_R_ref"]}}
    return track, windup


def _plots(out: Path, params: MotorParams, g: dict, wheel: dict, designs: dict, track: dict | None,
           windup: dict | None) -> list[str]:
    """The PNGs; ``g`` and ``wheel`` are the report's mode and per-wheel transfer functions
    (:func:`mode_transfer_functions`, :func:`wheel_transfer_functions`)."""
    plt = agg_pyplot()

    files = []

    def save(fig, name):
        atomic_write_file(out / name, lambda tmp: fig.savefig(tmp, dpi=110, bbox_inches="tight"))
        plt.close(fig)
        files.append(name)

    _plot_open_loop(plt, save, g, wheel)
    _plot_current_loop(plt, save, designs)
    if track is not None:
        _plot_fmu_current_step(plt, save, track)
    if windup is not None:
        _plot_anti_windup(plt, save, windup)
    return files


def _plot_open_loop(plt, save: Callable[[Any, str], None], g: dict, wheel: dict) -> None:
    """``bode_current.png``, ``bode_speed.png`` and ``step_open_loop.png``, each handed to ``save``."""
    for y, title, magnitude, coupling, name in (
            ("i", "Armature current per volt", "|i/V| [dB re 1 A/V]", " (coupling)", "bode_current.png"),
            ("w", "Wheel speed per volt", "|w/V| [dB re 1 rad/s/V]", "", "bode_speed.png")):
        plt.figure(figsize=(8, 6))
        control.bode_plot([g["common"][f"V->{y}"], g["differential"][f"V->{y}"], wheel[f"V_R->{y}_R"],
                           wheel[f"V_R->{y}_L"]], _FREQ,
                          label=[f"common V->{y}", f"differential V->{y}", f"V_R->{y}_R", f"V_R->{y}_L{coupling}"],
                          title=title, dB=True, deg=True, magnitude_label=magnitude, phase_label="phase [deg]")
        save(plt.gcf(), name)

    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    t = np.linspace(0, 0.5, 2001)
    for mode, ls in (("common", "-"), ("differential", "--")):
        axes[0].plot(t, RATED * control.step_response(g[mode]["V->i"], t).outputs, ls, label=f"{mode}")
        axes[1].plot(t, RATED * control.step_response(g[mode]["V->w"], t).outputs, ls, label=f"{mode}")
    axes[0].set_ylabel("i [A]")
    axes[1].set_ylabel("w [rad/s]")
    axes[1].set_xlabel("t [s]")
    axes[0].set_title(f"Open loop: {RATED:g} V step in each mode")
    for ax in axes:
        ax.grid(True)
        ax.legend()
    save(fig, "step_open_loop.png")


def _plot_current_loop(plt, save: Callable[[Any, str], None], designs: dict) -> None:
    """``bode_current_loop.png`` and ``step_current_loop.png`` of the PI designs, each handed to ``save``."""
    main = designs["continuous"]["design"]
    sampled = designs.get("sampled h = 1 ms", {}).get("design")
    plt.figure(figsize=(8, 6))
    systems, labels = [main.loop, main.closed_loop], ["L = C G (continuous)", "T (continuous)"]
    if sampled is not None:
        systems += [sampled.loop, sampled.closed_loop]
        labels += ["L (h = 1 ms)", "T (h = 1 ms)"]
    control.bode_plot(systems, np.geomspace(1, 3e3, 600), label=labels, dB=True, deg=True,
                      magnitude_label="magnitude [dB]", phase_label="phase [deg]",
                      title=f"Current loop: PM {main.phase_margin:.1f} deg at {main.crossover:.0f} rad/s, "
                            f"bandwidth {main.bandwidth:.0f} rad/s")
    save(plt.gcf(), "bode_current_loop.png")

    fig, ax = plt.subplots(figsize=(8, 4.5))
    for label, entry in designs.items():
        d = entry.get("design")
        if d is None:
            continue
        tt, y = d.step_response(np.arange(0.0, 0.04, d.sample_time) if d.sample_time else np.linspace(0, 0.04, 2001))
        ax.step(tt, y, where="post", label=label) if d.sample_time else ax.plot(tt, y, label=label)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("i / i_ref")
    ax.set_title("Closed current loop: unit step (common mode)")
    ax.grid(True)
    ax.legend(fontsize=8)
    save(fig, "step_current_loop.png")


def _plot_fmu_current_step(plt, save: Callable[[Any, str], None], track: dict) -> None:
    """``fmu_current_step.png``: the FMU's currents against the model's, handed to ``save``."""
    s = track["series"]
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.plot(s["t"], s["i_R"], label="FMU i_R")
    ax.plot(s["t"], s["model_i_R"], "--", label="model (T_c + T_D)/2")
    ax.plot(s["t"], s["i_L"], label="FMU i_L")
    ax.plot(s["t"], s["model_i_L"], "--", label="model (T_c - T_D)/2")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("current [A]")
    ax.set_title(f"MotorDriven FMU, sampled PI at h = {track['sample_time']:g} s: {track['step_A']:g} A step on i_R_ref")
    ax.grid(True)
    ax.legend()
    save(fig, "fmu_current_step.png")


def _plot_anti_windup(plt, save: Callable[[Any, str], None], windup: dict) -> None:
    """``anti_windup.png``: the saturating step with each anti-windup, handed to ``save``."""
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for aw, run in windup["runs"].items():
        s = run["series"]
        axes[0].plot(s["t"], s["i_R"], label=aw)
        axes[1].plot(s["t"], s["V_R"], label=aw)
    axes[0].plot(s["t"], s["i_ref"], "k:", label="i_ref")
    axes[0].set_ylabel("i_R [A]")
    axes[1].set_ylabel("V_R [V]")
    axes[1].set_xlabel("t [s]")
    axes[0].set_title("Saturating current step on the FMU: anti-windup")
    for ax in axes:
        ax.grid(True)
        ax.legend()
    save(fig, "anti_windup.png")


def _open_loop_report(params: MotorParams, g: dict, wheel: dict, bandwidth: float) -> dict[str, Any]:
    """The report's ``modes``, ``wheel`` (with the current cross-coupling) and ``open_loop_step`` entries.

    Parameters
    ----------
    params : MotorParams
        The plant's motor and body parameters.
    g, wheel : dict
        The mode and per-wheel transfer functions (:func:`mode_transfer_functions`,
        :func:`wheel_transfer_functions`).
    bandwidth : float
        The current loop's bandwidth [rad/s], where the coupling is also read.

    Returns
    -------
    dict
        The three entries.
    """
    rep: dict[str, Any] = {"modes": {m: {k: _tf_summary(G) for k, G in g[m].items()} for m in MODES},
                           "wheel": {k: _tf_summary(G) for k, G in wheel.items()}}
    band = _FREQ[_FREQ >= 1.0]
    ratio = np.abs(wheel["V_R->i_L"](1j * band)) / np.abs(wheel["V_R->i_R"](1j * band))
    at_bw = abs(wheel["V_R->i_L"](1j * bandwidth)) / abs(wheel["V_R->i_R"](1j * bandwidth))
    rep["wheel"]["coupling_ratio_i"] = {"max_above_1_rad_s": float(ratio.max()), "at_rad_s": float(band[ratio.argmax()]),
                                        "at_bandwidth": float(at_bw), "bandwidth": bandwidth}
    t_ol = np.linspace(0, 2.0, 8001)
    rep["open_loop_step"] = {}
    for m in MODES:
        si_w = control.step_info(RATED * g[m]["V->w"], t_ol)
        si_i = control.step_info(RATED * g[m]["V->i"], t_ol)
        rep["open_loop_step"][m] = {
            "V": RATED, "w_final_rad_s": float(RATED * g[m]["V->w"].dcgain()),
            "w_rise_time_s": float(si_w["RiseTime"]), "w_settling_time_s": float(si_w["SettlingTime"]),
            "i_peak_A": float(si_i["Peak"]), "i_peak_time_s": float(si_i["PeakTime"]),
            "i_final_A": float(RATED * g[m]["V->i"].dcgain())}
    rep["open_loop_step"]["common"]["v_final_m_s"] = rep["open_loop_step"]["common"]["w_final_rad_s"] * params.r
    return rep


def _report_designs(params: MotorParams, continuous: PIDesign, bandwidth: float, phase_margin: float,
                    outer_bandwidth: float) -> dict[str, dict[str, Any]]:
    """The PI designs of :data:`REPORT_DESIGNS`: each with its summary, or ``{"error": ...}`` if refused.

    Parameters
    ----------
    params : MotorParams
        The plant's motor and body parameters.
    continuous : PIDesign
        The continuous design without feed-forward, already made (its refusal is the study's error).
    bandwidth, phase_margin, outer_bandwidth : float
        The requirements [rad/s, deg, rad/s].

    Returns
    -------
    dict
        ``{label: {"design": PIDesign, summary...}}`` in the order of :data:`REPORT_DESIGNS`.
    """
    designs: dict[str, dict[str, Any]] = {}
    for label, h, ff in REPORT_DESIGNS:
        try:
            d = continuous if (h, ff) == (None, False) else design_current_pi(
                params, bandwidth, phase_margin, sample_time=h, emf_feedforward=ff, outer_bandwidth=outer_bandwidth)
        except CurrentLoopDesignError as exc:
            if label == "continuous":
                raise
            designs[label] = {"error": str(exc)}
            continue
        designs[label] = {"design": d, **d.summary(), "step_info": d.step_info(),
                          "plateau": float(np.interp(10.0 / d.bandwidth, *d.step_response())),
                          "loop_at_a_time": loop_at_a_time(params, d) if not ff else None,
                          "separation": d.bandwidth / outer_bandwidth}
    return designs


def run_motor_analysis(plant_path: str | Path | None = None, out_dir: str | Path = "results/motor-analysis", *,
                       interface=None, bandwidth: float = 300.0, phase_margin: float = 60.0,
                       outer_bandwidth: float = 1.0, plots: bool = True, fmu_checks: bool = True) -> dict[str, Any]:
    """Analyse the motor stage of ``plant_path`` and write ``report.md``, ``report.json`` and PNGs to ``out_dir``.

    Parameters come from the FMU's start values; ``interface`` (a PlantInterface or TOML path,
    default: the TOML beside the FMU or the project's names) maps the motor_driven roles. The
    linearization check needs an ME FMU with directional derivatives (FMI 3 or 2); the closed-loop checks (``fmu_checks``) run the
    sampled PI on the FMU with the project's master. Returns the report as a dict (what
    ``report.json`` holds).
    """

    path = Path(plant_path) if plant_path is not None else PROJECT_FMU_DIR / "MotorDriven_ME3.fmu"
    path = ensure_project_fmu(path)
    plant = open_plant(path, interface)
    if plant.interface.kind != "motor_driven":
        raise MotorAnalysisError(f"{path.name} is a {plant.interface.kind} plant, the motor analysis needs motor_driven")
    params = MotorParams.from_plant(plant)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stages = 3 + bool(fmu_checks) + bool(plots)
    # the requirements checked before the first stage line (a few ms): a refused design is one line of error
    continuous = design_current_pi(params, bandwidth, phase_margin, outer_bandwidth=outer_bandwidth)

    def stage(n: int, what: str) -> None:    # the study's progress, on the orchestrate.* loggers
        logger.info("motor-analysis [%d/%d]: %s", n, stages, what)
    stage(1, f"linearization of {path.name} against the analytic model")

    report: dict[str, Any] = {"plant": str(path), "parameters": params.as_dict(), "derived": {
        "J": params.J, "M_v": float(params.mass_matrix[0, 0]), "M_omega": float(params.mass_matrix[1, 1]),
        "torque_constant_eta_N_k": params.torque_constant, "emf_constant_k_N": params.emf_constant,
        "electrical_pole_R_a_over_L_a": params.electrical_pole,
        "mode_inertia": {m: params.mode_inertia(m) for m in MODES},
        "mode_damping": {m: params.mode_damping(m) for m in MODES}}}
    if plant.kind == "ME" and plant.provides_directional_derivatives:
        report["linearization"] = _linearization_check(plant, params)
    else:
        report["linearization"] = (f"skipped: needs a Model Exchange FMU with directional derivatives "
                                   f"({plant.kind}, FMI {plant.fmi_version})")

    stage(2, "transfer functions and open-loop steps")
    g = mode_transfer_functions(params)
    wheel = wheel_transfer_functions(params)
    report.update(_open_loop_report(params, g, wheel, bandwidth))

    stage(3, f"{len(REPORT_DESIGNS)} PI current-loop designs")
    designs = _report_designs(params, continuous, bandwidth, phase_margin, outer_bandwidth)
    report["current_loop"] = {k: {kk: vv for kk, vv in v.items() if kk != "design"} for k, v in designs.items()}
    report["current_loop_requirements"] = {"bandwidth": bandwidth, "phase_margin_min": phase_margin,
                                           "outer_bandwidth": outer_bandwidth, "v_max": RATED}
    track = windup = None
    if fmu_checks:
        stage(4, "closed-loop checks on the FMU (current step, anti-windup)")
        try:
            track, windup = _fmu_closed_loop(plant, params, bandwidth, phase_margin, outer_bandwidth)
        except CurrentLoopDesignError as exc:
            report["fmu_checks"] = f"skipped: {exc}"
        else:
            report["fmu_current_step"] = {k: v for k, v in track.items() if k != "series"}
            report["fmu_anti_windup"] = {**{k: v for k, v in windup.items() if k != "runs"},
                                         "runs": {aw: {k: v for k, v in r.items() if k != "series"}
                                                  for aw, r in windup["runs"].items()}}
    if plots:
        stage(stages, "plots")
    report["files"] = ["report.md", "report.json"] + (_plots(out, params, g, wheel, designs, track, windup) if plots else [])
    atomic_write_text(out / "report.json", json.dumps(report, indent=2, default=_json_default) + "\n")
    atomic_write_text(out / "report.md", _markdown(report, params))
    return report


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    raise TypeError(type(o).__name__)


def _fmt(v, spec: str = ".4g") -> str:
    if v is None:
        return "-"
    if isinstance(v, list):
        return f"{v[0]:{spec}} {'+' if v[1] >= 0 else '-'} {abs(v[1]):{spec}}j"
    if isinstance(v, float) and math.isinf(v):
        return "inf"
    return f"{v:{spec}}"


def _markdown(rep: dict[str, Any], params: MotorParams) -> str:
    """``report.md``: its head, then the report's sections in order (each yields its lines)."""
    head = [f"# Motor stage analysis: {Path(rep['plant']).name}\n",
            "Generated by `wmr-cosim motor-analysis` (`orchestrate/studies/motor_analysis.py`). Parameters are the "
            "FMU's start values; every transfer function, margin and step response is computed with python-control.\n"]
    sections = (_md_parameters(rep), _md_model(params), _md_linearization(rep), _md_open_loop(rep),
                _md_current_loop(rep), _md_on_the_fmu(rep))
    return "\n".join(itertools.chain(head, *sections)) + "\n"


def _md_parameters(rep: dict[str, Any]) -> Iterator[str]:
    """``report.md``: the parameters and the derived constants (two tables side by side)."""
    yield "## Parameters\n"
    yield "| name | value | | derived | value |"
    yield "|---|---|---|---|---|"
    der = rep["derived"]
    derived = [("J = J_w + N^2 J_m [kg.m2]", der["J"]), ("M_v = m + 2J/r^2 [kg]", der["M_v"]),
               ("M_omega = I + 2JL^2/r^2 [kg.m2]", der["M_omega"]), ("eta N k [N.m/A]", der["torque_constant_eta_N_k"]),
               ("k N [V.s/rad]", der["emf_constant_k_N"]), ("R_a/L_a [rad/s]", der["electrical_pole_R_a_over_L_a"]),
               ("J_e common [kg.m2]", der["mode_inertia"]["common"]),
               ("J_e differential [kg.m2]", der["mode_inertia"]["differential"]),
               ("b_e common [N.m.s/rad]", der["mode_damping"]["common"]),
               ("b_e differential [N.m.s/rad]", der["mode_damping"]["differential"])]
    items = list(rep["parameters"].items())
    for i in range(max(len(items), len(derived))):
        left = f"{items[i][0]} | {items[i][1]:.6g}" if i < len(items) else " | "
        right = f"{derived[i][0]} | {derived[i][1]:.6g}" if i < len(derived) else " | "
        yield f"| {left} | | {right} |"
    yield ""


def _md_model(params: MotorParams) -> Iterator[str]:
    """``report.md``: what the sum/difference mode model holds exactly, and where it is an approximation."""
    yield "## Model: what is exact\n"
    yield ("In the sum/difference coordinates `V_c = (V_R+V_L)/2`, `V_D = (V_R-V_L)/2` (same for `i` and the wheel "
           "speeds, `w_c = v/r`, `w_D = L omega/r`) the drive is two independent single-wheel drives "
           "`L_a i' = V - R_a i - kN w`, `J_e w' + b_e w = eta N k i`. This is **exact** for `d = 0` at every "
           "operating point and for `d != 0` at rest; the per-wheel transfer functions `V_R->i_R = (G_c+G_D)/2`, "
           "`V_R->i_L = (G_c-G_D)/2` are then exact too. Treating each wheel as an independent drive (dropping "
           "`(G_c-G_D)/2`) is an **approximation**, exact only if `I = m L^2`; for `d != 0` away from rest the modes "
           "couple through `2 m d omega0`, `m d omega0`, `m d v0`.")
    if params.d != 0:
        yield f"\n**This plant has d = {params.d:g} m**: the mode models hold at rest only."
    yield ""


def _md_linearization(rep: dict[str, Any]) -> Iterator[str]:
    """``report.md``: the FMU's linearization against the analytic model."""
    lin = rep["linearization"]
    yield "## FMU linearization vs the analytic model\n"
    if isinstance(lin, str):
        yield lin + "\n"
    else:
        yield ("`orchestrate.plant.linearize.linearize` (the FMU's directional derivatives) against `analytic_linearization`; "
               "max |difference| / max |entry| per matrix:\n")
        yield "| point | A | B | C | D | eigenvalues of A |"
        yield "|---|---|---|---|---|---|"
        for label, v in lin.items():
            eig = ", ".join(_fmt(e) for e in v["eigenvalues"])
            yield (f"| {label} | {v['rel_err_A']:.1e} | {v['rel_err_B']:.1e} | {v['rel_err_C']:.1e} | "
                   f"{v['rel_err_D']:.1e} | {eig} |")
        yield f"\nmoving point: x = {lin['moving']['x']}, u = {lin['moving']['u']}\n"


def _md_open_loop(rep: dict[str, Any]) -> Iterator[str]:
    """``report.md``: the open-loop transfer functions, the wheels' cross-coupling and the open-loop step."""
    yield "## Open-loop transfer functions\n"
    yield "| transfer function | poles [rad/s] | zeros [rad/s] | DC gain |"
    yield "|---|---|---|---|"
    for m in MODES:
        for k, v in rep["modes"][m].items():
            unit = "A/V" if k.endswith("i") else "rad/s/V"
            yield (f"| {m} {k} | {', '.join(_fmt(p) for p in v['poles'])} | {', '.join(_fmt(z) for z in v['zeros']) or '-'} "
                   f"| {v['dc_gain']:.4g} {unit} |")
    for k, v in rep["wheel"].items():
        if k.startswith("coupling"):
            continue
        unit = "A/V" if k.split("->")[1].startswith("i") else "rad/s/V"
        yield (f"| {k} (V_L = 0) | {', '.join(_fmt(p) for p in v['poles'])} | "
               f"{', '.join(_fmt(z) for z in v['zeros']) or '-'} | {v['dc_gain']:.4g} {unit} |")
    c = rep["wheel"]["coupling_ratio_i"]
    yield (f"\nCross-coupling `|V_R->i_L| / |V_R->i_R|`: {c['at_bandwidth']:.3g} at the current-loop bandwidth "
           f"{c['bandwidth']:g} rad/s, at most {c['max_above_1_rad_s']:.3g} above 1 rad/s (at {c['at_rad_s']:.3g} rad/s; "
           "near DC both currents vanish with the back EMF): the error of treating the wheels as independent drives. "
           "Plots: `bode_current.png`, `bode_speed.png`.\n")
    yield f"Open-loop {RATED:g} V step (`step_open_loop.png`, `control.step_info`):\n"
    yield "| mode | final w [rad/s] | w rise time [s] | w settling time (2 %) [s] | peak i [A] at [s] | final i [A] |"
    yield "|---|---|---|---|---|---|"
    for m in MODES:
        o = rep["open_loop_step"][m]
        yield (f"| {m} | {o['w_final_rad_s']:.4g} | {o['w_rise_time_s']:.4g} | {o['w_settling_time_s']:.4g} | "
               f"{o['i_peak_A']:.4g} at {o['i_peak_time_s']:.3g} | {o['i_final_A']:.3g} |")
    yield f"\nCommon mode at {RATED:g} V: v = {rep['open_loop_step']['common']['v_final_m_s']:.4g} m/s.\n"


def _md_current_loop(rep: dict[str, Any]) -> Iterator[str]:
    """``report.md``: the PI current loop: requirements and designs."""
    req = rep["current_loop_requirements"]
    yield "## Current loop (PI per wheel)\n"
    yield (f"Requirements: closed-loop bandwidth {req['bandwidth']:g} rad/s (>= 10x the outer loop's "
           f"{req['outer_bandwidth']:g} rad/s), phase margin >= {req['phase_margin_min']:g} deg, |V| <= {req['v_max']:g} V. "
           "Design (`orchestrate/controllers/dynamic/current_loop.py`): PI zero on the electrical pole of the common-mode plant, "
           "Kp solved for the bandwidth (`control.bandwidth`); margins from the loop's state-space frequency response "
           "(`loop_margins`; `control.stability_margins` agrees where its transfer-function conversion is well "
           "conditioned). Loop-at-a-time: the right loop broken, the left one closed. The sampled "
           "designs use the ZOH plant and the PI `Kp + Ki h/(z-1)` that `CurrentPI` implements.\n")
    yield ("| design | Kp [V/A] | Ki [V/(A s)] | Ki/Kp [rad/s] | bandwidth c / D [rad/s] | crossover [rad/s] | PM [deg] "
           "| GM | PM, GM loop-at-a-time | rise time [ms] | i at 10/bw |")
    yield "|---|---|---|---|---|---|---|---|---|---|---|"
    for label, v in rep["current_loop"].items():
        if "error" in v:
            yield f"| {label} | infeasible: {v['error']} |||||||||| "
            continue
        lat = v["loop_at_a_time"]
        lat_s = "-" if lat is None else f"{lat['phase_margin']:.1f}, {_fmt(lat['gain_margin'], '.3g')}"
        yield (f"| {label} | {v['kp']:.4g} | {v['ki']:.4g} | {v['zero']:.4g} | {v['modes']['common']['bandwidth']:.1f} / "
               f"{v['modes']['differential']['bandwidth']:.1f} | {v['crossover']:.1f} | {v['phase_margin']:.1f} | "
               f"{_fmt(v['gain_margin'], '.3g')} | {lat_s} | {1e3 * v['rise_time']:.3g} | {v['plateau']:.3f} |")
    yield ("\nWithout EMF feed-forward the back EMF of the accelerating robot is a ramp disturbance: the current "
           "plateaus at `i at 10/bw` of its reference (about `w_c/(w_c + p_m)`, `p_m` the ~16 rad/s mechanical pole) "
           "and reaches it only with the friction time constant, so `control.step_info` gives no 2 % settling time. "
           "With `V += k N w` (measured wheel speed) the plant is `1/(L_a s + R_a)` for both wheels at every "
           "operating point and the loop is first order. Plots: `bode_current_loop.png`, `step_current_loop.png`.\n")


def _md_on_the_fmu(rep: dict[str, Any]) -> Iterator[str]:
    """``report.md``: the checks run on the FMU (current step, anti-windup), if any."""
    if "fmu_current_step" in rep:
        f = rep["fmu_current_step"]
        yield "## On the FMU\n"
        yield (f"Sampled PI (h = {f['sample_time']:g} s, Kp = {f['kp']:.4g}, Ki = {f['ki']:.4g}) on the FMU through "
               f"`orchestrate.cosim.master`, {f['step_A']:g} A step on `i_R_ref` (`i_L_ref = 0`): max |i_R - model| = "
               f"{f['max_dev_i_R_A']:.2g} A, max |i_L - model| = {f['max_dev_i_L_A']:.2g} A (model: the discrete "
               f"closed loops, `(T_c +- T_D)/2`). Equal steps on both wheels: rise time {1e3 * f['rise_time_fmu_s']:.3g} ms "
               f"on the FMU, {1e3 * f['rise_time_model_s']:.3g} ms designed (`fmu_current_step.png`).\n")
        w = rep["fmu_anti_windup"]
        yield (f"Saturating step {w['i_ref'][0]:g} A -> {w['i_ref'][1]:g} A at t = {w['t_switch']:g} s on both wheels "
               "(`anti_windup.png`); recovery = last time after the switch with |i - i_ref| > 2 % of the step:\n")
        yield "| anti-windup | max abs V [V] | recovery [ms] | IAE after switch [A s] |"
        yield "|---|---|---|---|"
        for aw, r in w["runs"].items():
            yield f"| {aw} | {r['max_abs_V']:.4g} | {1e3 * r['recovery_time_s']:.4g} | {r['iae_after_switch_As']:.3g} |"
        yield ""
    elif "fmu_checks" in rep:
        yield f"## On the FMU\n\n{rep['fmu_checks']}\n"
