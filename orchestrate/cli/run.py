"""``wmr-cosim run``: a closed-loop scenario from a TOML file and flags; writes results and plots."""

from __future__ import annotations

import argparse
import contextlib
import os
from dataclasses import replace
from pathlib import Path

from orchestrate.cli.progress import add_feedback_arguments, configure, restores_logging
from orchestrate.cosim.integrators import SOLVERS
from orchestrate.cosim.master import SimulationError
from orchestrate.errors import UsageError
from orchestrate.results.summary import theorem1_lines
from orchestrate.scenario.registry import CONTROLLERS
from orchestrate.scenario.run import run_scenario
from orchestrate.scenario.scenario import Scenario, default_scenario, load_scenario

HELP = "run a closed-loop scenario and write result.csv, summary.json and plots"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The ``run`` options (every scenario key that has a flag)."""
    p.add_argument("scenario", nargs="?", type=Path, help="scenario TOML (default: the shipped default scenario), "
                   "or an SSP of several FMUs (LOOP.ssp, docs/ssp.md)")
    p.add_argument("--plant", help="plant FMU (FMI 2/3, ME or CS)")
    p.add_argument("--interface", help="interface TOML mapping roles to the FMU's variables")
    p.add_argument("--controller", dest="controller_type", metavar="TYPE",
                   help=f"controller type, one of: {', '.join(CONTROLLERS)} (default dixon; a dynamic plant "
                        f"needs backstepping or a law built on it)")
    p.add_argument("--k", type=float, help="gain k of (13) [1/s], must exceed alpha1 (29)")
    p.add_argument("--alpha0", type=float, help="delta_d(0) of (17)")
    p.add_argument("--alpha1", type=float, help="decay rate of delta_d (17) [1/s]")
    p.add_argument("--delta-min", type=float, dest="delta_min", help="floor of delta_d (0 = the paper's pure law)")
    p.add_argument("--phase0", type=float, help="direction of z_d(0) [rad]")
    p.add_argument("--compiled", action="store_true", default=None,
                   help="dixon controller as a C kernel compiled at first use (same results, faster)")
    p.add_argument("--ka", type=float, nargs=2, metavar=("KA1", "KA2"), help="backstepping gain K_a = diag(KA1, KA2)")
    p.add_argument("--tau-max", type=float, dest="tau_max", help="backstepping torque limit [N.m] (voids the guarantee while active)")
    p.add_argument("--initial", type=float, nargs=3, metavar=("X", "Y", "THETA"), help="initial pose [m m rad]")
    p.add_argument("--setpoint", type=float, nargs=3, metavar=("X", "Y", "THETA"), help="setpoint pose [m m rad]")
    p.add_argument("--stop-time", type=float, dest="stop_time", help="run length [s]")
    p.add_argument("--step", type=float, help="communication step h [s]")
    p.add_argument("--mode", choices=("sampled", "continuous"))
    p.add_argument("--engine", choices=("python", "compiled"),
                   help="python: the co-simulation master (default); compiled: the Modelica closed-loop FMU, one doStep per step")
    p.add_argument("--loop", choices=("auto", "python", "native"),
                   help="master loop: native runs the sampled loop in C (needs --compiled; bit-identical record); "
                        "auto (default) picks native when it can")
    p.add_argument("--solver", choices=SOLVERS,
                   help="integrator of a Model Exchange plant between communication points: cvode (default; BDF, "
                        "error-controlled, for stiff plants), dop853 (error-controlled), rk4 or euler (one fixed "
                        "step of --step, no error control); the default scenario's kinematic plant uses rk4")
    p.add_argument("--integrator", dest="solver", choices=("rk4", "dop853"), help=argparse.SUPPRESS)
    p.add_argument("--relative-tolerance", type=float, dest="relative_tolerance", metavar="RTOL",
                   help="relative tolerance of cvode/dop853 and of a Co-Simulation FMU's own integrator "
                        "(default: the FMU's default experiment, else 1e-5)")
    p.add_argument("--noise", type=float, nargs=2, metavar=("SIGMA_POS", "SIGMA_HEADING"),
                   help="sensor: Gaussian pose noise, standard deviations [m rad] (the [sensors] table's noise)")
    p.add_argument("--encoder-ticks", type=int, dest="encoder_ticks", metavar="N",
                   help="sensor: pose from wheel-encoder odometry with N ticks per revolution")
    p.add_argument("--delay", type=float, metavar="SECONDS", help="sensor: measurement delay, a multiple of the step")
    p.add_argument("--controller-period", type=float, dest="controller_period", metavar="SECONDS",
                   help="sensor: controller sample period, a multiple of the step (commands held between samples)")
    p.add_argument("--seed", type=int, help="sensor: seed of every random draw (same seed, same result.csv)")
    p.add_argument("--limits", type=float, nargs=2, metavar=("V_MAX", "OMEGA_MAX"),
                   help="the robot's command limits [m/s rad/s] (the [limits] table; default 1.0 3.0): a peak "
                        "command above them is warned about and summary.json sets the peaks against them")
    p.add_argument("--out", help="output folder (default results/default)")
    p.add_argument("--animate", action="store_true", default=None, help="also write animation.gif")
    p.add_argument("--format", choices=("csv", "mat", "both"), default="csv",
                   help="result.csv (default), result.mat (MAT v4 result layout of Dymola/OpenModelica) or both")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("--record", nargs="+", metavar="NAME",
                   help="also record these plant variables in result.csv (FMU names and units; added to the "
                        "scenario's [record] names), e.g. an actuator's actual speed")
    add_feedback_arguments(p)       # --quiet (also: no summary line), --verbose, --progress


def _absolute(path: str | None) -> str | None:
    """``path`` (a command-line value, relative to the current folder) as an absolute path; ``None`` stays.

    An empty or blank value is returned as is, for the scenario schema to refuse.
    """
    return path if not path or not path.strip() else os.path.abspath(os.path.expanduser(path))


#: Flags of one-plant runs that an SSP run does not take (its FMUs are the plant, stepped by doStep).
SSP_REFUSED = ("plant", "interface", "engine", "loop", "mode", "solver", "noise", "encoder_ticks", "delay",
               "controller_period", "seed", "record")
#: Flags that set a controller FMU's parameters (Dixon's names) in an SSP run.
SSP_CONTROLLER = ("k", "alpha0", "alpha1", "delta_min", "phase0")


def _ssp_flags(args: argparse.Namespace) -> tuple[dict[str, float], bool]:
    """For ``run LOOP.ssp``: UsageError for a flag that does not apply; else ``(values, law)``: the
    controller flags as a controller FMU's parameters (``--setpoint`` as ``x_d, y_d, theta_d``), and
    whether the scenario's law was asked for (``--controller``, ``--compiled``, ``--ka``, ``--tau-max``)."""
    given = [k for k in SSP_REFUSED if getattr(args, k) is not None]
    if given:
        raise UsageError(f"--{given[0].replace('_', '-')} does not apply to an SSP run (its FMUs are the plant, "
                         f"stepped by doStep on the Python loop)")
    law = bool(args.controller_type or args.compiled or args.ka or args.tau_max is not None)
    values = {k: getattr(args, k) for k in SSP_CONTROLLER if getattr(args, k) is not None}
    if args.setpoint:
        values |= dict(zip(("x_d", "y_d", "theta_d"), args.setpoint))
    return values, law


@restores_logging
def command(args: argparse.Namespace) -> int:
    """Run the scenario the arguments describe; print a one-line summary unless ``--quiet``."""
    feedback = configure(args)
    ssp = args.scenario is not None and args.scenario.suffix.lower() == ".ssp"
    sc = load_scenario(args.scenario) if args.scenario and not ssp else default_scenario()
    over = {k: getattr(args, k) for k in ("stop_time", "step", "mode", "solver", "relative_tolerance", "engine",
                                          "loop", "animate")}
    # paths on the command line are relative to the current folder, paths in a file to the file
    over |= {k: _absolute(getattr(args, k)) for k in ("interface", "out")}
    if args.plant:      # relative to the current folder, then the project's fmus/ (the rule of Scenario.plant_path)
        over["plant"] = str(Scenario(plant=args.plant, base_dir=os.getcwd()).plant_path().absolute())
    over |= {k: getattr(args, k) for k in ("k", "alpha0", "alpha1", "delta_min", "phase0")}
    over["ka"] = list(args.ka) if args.ka else None
    over["compiled"] = args.compiled
    over["tau_max"] = args.tau_max
    if args.controller_type and args.controller_type != sc.controller.get("type", "dixon"):
        # another law: the scenario's gains belong to the old one (the kinematic gains carry
        # over to backstepping, which extends the same kinematic law)
        keep = ("k", "alpha0", "alpha1", "delta_min", "phase0") if args.controller_type.startswith("backstepping") else ()
        sc = replace(sc, controller={"type": args.controller_type} | {k: v for k, v in sc.controller.items() if k in keep})
    over["initial"] = tuple(args.initial) if args.initial else None
    over["setpoint"] = tuple(args.setpoint) if args.setpoint else None
    if args.plant and not args.interface:
        sc = replace(sc, interface=None)     # the scenario's interface belongs to its own plant
    sensors = {k: getattr(args, k) for k in ("encoder_ticks", "delay", "controller_period", "seed")
               if getattr(args, k) is not None}
    if args.noise is not None:
        sensors["noise"] = list(args.noise)
    if sensors:
        over["sensors"] = sc.sensors | sensors
    if args.record:
        # added to the scenario's (a repeated run of a written scenario.toml names them again)
        over["record"] = {"names": [*sc.record_names, *(n for n in args.record if n not in sc.record_names)]}
    if args.limits is not None:
        over["limits"] = dict(zip(("v_max", "omega_max"), args.limits))
    sc = sc.with_overrides(**over)
    log = None if args.quiet else feedback.say
    out = sc.out_path()
    formats = ("csv", "mat") if args.format == "both" else (args.format,)
    if ssp:         # the system's plant and controller FMUs; the scenario gives a law to a system without one
        out = Path(_absolute(args.out)) if args.out else Path("results") / args.scenario.stem
        fmu_params, law = _ssp_flags(args)
    try:
        if ssp:
            from orchestrate.ssp.run import run_ssp
            res = run_ssp(args.scenario, sc=sc, out=out, stop_time=args.stop_time, step=args.step,
                          relative_tolerance=args.relative_tolerance, initial=args.initial,
                          controller_parameters=fmu_params, scenario_law=law, progress=not feedback.quiet,
                          plots=not args.no_plots,
                          animate=bool(args.animate), formats=formats, keep=False, isolate=True, log=log)
        else:
            # on a terminal the run's own bar (drawn per row by the simulation process, after 2 s); with
            # --progress a bar here, fed the time of each chunk of rows the run streams (also into a pipe)
            with feedback.time_bar(sc.stop_time) if feedback.force else contextlib.nullcontext() as bar:
                res = run_scenario(sc, progress=bar.callback or False if bar is not None else not feedback.quiet,
                                   plots=not args.no_plots, log=log, keep=False, formats=formats, isolate=True)
    except SimulationError as exc:
        # the same exception, message extended: an interrupted run (SimulationInterrupted) keeps its exit code
        where = out / ("result.csv" if "csv" in formats else "result.mat")
        exc.args = (f"{exc} (the {exc.result.summary()['rows']} rows before it are in {where})",)
        raise
    if not args.quiet:
        s = res.summary()
        fe = s["final_error"]
        print(f"{out}: {s['rows']} rows, final |pos err| = {fe['position_err']:.3g} m, "
              f"|theta err| = {abs(fe['theta_err']):.3g} rad, settling (1 cm, 1 deg) = "
              f"{s['settling_time_1cm_1deg']} s, peak |v| = {s['peak_abs_v']:.3g} m/s, "
              f"peak |omega| = {s['peak_abs_omega']:.3g} rad/s")
        for line in theorem1_lines(s):
            print(f"  {line}")
    return 0
