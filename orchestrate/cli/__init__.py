"""``wmr-cosim`` command line (thin: parses, builds a Scenario, calls what a script calls).

    wmr-cosim build [--force]
    wmr-cosim run [SCENARIO.toml] [--plant FMU] [--k K] [--alpha0 A0] [--alpha1 A1]
                  [--initial X Y THETA] [--setpoint X Y THETA] [--stop-time T] [--step H]
                  [--mode sampled|continuous] [--out DIR] [--animate]

Errors for users: exit code 2 and one line naming the cause; tracebacks with ``--debug``.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
import warnings
from pathlib import Path
from typing import Sequence
from orchestrate.errors import report_error

__all__ = ["main"]

#: Exceptions that are the user's input, not a bug: one line, exit code 2.
def _user_errors() -> tuple[type[BaseException], ...]:
    from orchestrate.controllers.dixon.gains import GainError
    from orchestrate.plant.interface import InterfaceError
    from orchestrate.cosim.master import SimulationError
    from orchestrate.plant.adapter import PlantError
    from orchestrate.scenario.scenario import ScenarioError

    errs: list[type[BaseException]] = [GainError, InterfaceError, SimulationError, PlantError, ScenarioError, ValueError]
    try:
        from orchestrate.compiler.frontend import ModelicaBuildError
        from orchestrate.compiler.fmu_writer import FMUBuildError

        errs += [ModelicaBuildError, FMUBuildError]
    except ImportError:
        pass
    return tuple(errs)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="wmr-cosim", description="Dixon-Jiang-Dawson WMR setpoint regulation on plant FMUs.")
    p.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = p.add_subparsers(dest="command", required=True)
    for name, (_, _, help_) in _DELEGATED.items():
        sub.add_parser(name, help=help_, add_help=False)

    b = sub.add_parser("build", help="build the plant FMUs (FMI 3 ME, FMI 2 ME, FMI 3 CS, FMI 2 CS) from modelica/ into fmus/")
    b.add_argument("--force", action="store_true", help="rebuild even if up to date")
    b.add_argument("--model", action="append", help="build only this plant (e.g. Kinematic); repeatable")
    b.add_argument("--out", type=Path, default=None, help="output folder (default: the project's fmus/)")

    r = sub.add_parser("run", help="run a closed-loop scenario and write result.csv, summary.json and plots")
    r.add_argument("scenario", nargs="?", type=Path, help="scenario TOML (default: the shipped default scenario)")
    r.add_argument("--plant", help="plant FMU (FMI 2/3, ME or CS)")
    r.add_argument("--interface", help="interface TOML mapping roles to the FMU's variables")
    r.add_argument("--controller", dest="controller_type", help="controller type (default dixon)")
    r.add_argument("--k", type=float, help="gain k of (13) [1/s], must exceed alpha1 (29)")
    r.add_argument("--alpha0", type=float, help="delta_d(0) of (17)")
    r.add_argument("--alpha1", type=float, help="decay rate of delta_d (17) [1/s]")
    r.add_argument("--delta-min", type=float, dest="delta_min", help="floor of delta_d (0 = the paper's pure law)")
    r.add_argument("--phase0", type=float, help="direction of z_d(0) [rad]")
    r.add_argument("--compiled", action="store_true", default=None,
                   help="dixon controller as a C kernel compiled at first use (same results, faster)")
    r.add_argument("--ka", type=float, nargs=2, metavar=("KA1", "KA2"), help="backstepping gain K_a = diag(KA1, KA2)")
    r.add_argument("--tau-max", type=float, dest="tau_max", help="backstepping torque limit [N.m] (voids the guarantee while active)")
    r.add_argument("--initial", type=float, nargs=3, metavar=("X", "Y", "THETA"), help="initial pose [m m rad]")
    r.add_argument("--setpoint", type=float, nargs=3, metavar=("X", "Y", "THETA"), help="setpoint pose [m m rad]")
    r.add_argument("--stop-time", type=float, dest="stop_time", help="run length [s]")
    r.add_argument("--step", type=float, help="communication step h [s]")
    r.add_argument("--mode", choices=("sampled", "continuous"))
    r.add_argument("--engine", choices=("python", "compiled"),
                   help="python: the co-simulation master (default); compiled: the Modelica closed-loop FMU, one doStep per step")
    r.add_argument("--loop", choices=("auto", "python", "native"),
                   help="master loop: native runs the sampled loop in C (needs --compiled; bit-identical record); "
                        "auto (default) picks native when it can")
    r.add_argument("--integrator", choices=("rk4", "dop853"), help="master's integrator for an ME plant in sampled mode")
    r.add_argument("--out", help="output folder (default results/default)")
    r.add_argument("--animate", action="store_true", default=None, help="also write animation.gif")
    r.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    r.add_argument("--quiet", action="store_true", help="no progress bar, no summary line")
    return p


def _cmd_build(args) -> int:
    from orchestrate.compiler.pipeline import DEFAULT_MODELS, build_all
    from orchestrate.scenario.scenario import PROJECT_FMU_DIR

    models = DEFAULT_MODELS
    if args.model:
        unknown = [m for m in args.model if m not in DEFAULT_MODELS]
        if unknown:
            raise ValueError(f"unknown model(s) {', '.join(unknown)}; known: {', '.join(DEFAULT_MODELS)}")
        models = {m: DEFAULT_MODELS[m] for m in args.model}
    out = args.out or PROJECT_FMU_DIR
    built = build_all(PROJECT_FMU_DIR.parent / "modelica", out, models=models, force=args.force,
                      progress=lambda m: print(m, file=sys.stderr))
    for name, variants in built.items():
        print(f"{name}: " + ", ".join(str(p) for p in variants.values()))
    return 0


def _cmd_run(args) -> int:
    from orchestrate.cosim.master import SimulationError
    from orchestrate.scenario.run import run_scenario
    from orchestrate.scenario.scenario import default_scenario, load_scenario

    sc = load_scenario(args.scenario) if args.scenario else default_scenario()
    over = {k: getattr(args, k) for k in ("plant", "interface", "stop_time", "step", "mode", "integrator", "engine",
                                          "loop", "out", "animate")}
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
        over["interface"] = None
        sc = sc.with_overrides(interface=None)
    sc = sc.with_overrides(**over)
    log = None if args.quiet else (lambda m: print(m, file=sys.stderr))
    try:
        res = run_scenario(sc, progress=not args.quiet, plots=not args.no_plots, log=log)
    except SimulationError as exc:
        raise SimulationError(f"{exc} (the {len(exc.result)} rows before it are in {sc.out}/result.csv)", exc.result) from exc
    if not args.quiet:
        s = res.summary()
        fe = s["final_error"]
        print(f"{sc.out}: {len(res)} rows, final |pos err| = {fe['position_err']:.3g} m, "
              f"|theta err| = {abs(fe['theta_err']):.3g} rad, settling (1 cm, 1 deg) = "
              f"{s['settling_time_1cm_1deg']} s, peak |v| = {s['peak_abs_v']:.3g} m/s, "
              f"peak |omega| = {s['peak_abs_omega']:.3g} rad/s")
    return 0


#: Subcommands whose modules parse their own arguments: name -> (module, function, help).
_DELEGATED = {
    "compare-cascades": ("orchestrate.studies.cascade_compare", "cli_compare_cascades",
                         "PI current cascade vs voltage-level backstepping on the motor-driven plant"),
    "benchmark-controllers": ("orchestrate.studies.benchmark_controllers", "cli_benchmark_controllers",
                              "run the paper's law and the baselines on the same scenarios; table and overlay plots"),
    "sweep": ("orchestrate.studies.sweep", "cli_sweep",
              "Monte-Carlo sweep of random initial poses on local processes or a Dask cluster"),
    "motor-analysis": ("orchestrate.studies.motor_analysis", "cli_motor_analysis",
                       "linearize the motor-driven plant FMU, analyse its motor stage and design the PI current loop"),
    "inspect": ("orchestrate.plant.inspect_fmu", "cli_inspect", "show an FMU's variables and whether they satisfy a plant role set"),
    "compare": ("orchestrate.results.compare", "cli_compare",
                "compare a result.csv with a reference (cross-check CSV or MAT v4), or --toolchain: "
                "the Python co-simulation against the Modelica closed-loop FMU"),
}


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["compare"] and "--toolchain" in argv:
        from orchestrate.studies.toolchain import cli_compare_toolchain

        return cli_compare_toolchain(argv[1:])
    if argv[:1] and argv[0] in _DELEGATED:
        import importlib

        module, func, _ = _DELEGATED[argv[0]]
        return getattr(importlib.import_module(module), func)(argv[1:])
    args = _parser().parse_args(argv)
    handlers = {"build": _cmd_build, "run": _cmd_run}
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("default")
            warnings.showwarning = lambda message, *a, **k: print(f"wmr-cosim: warning: {message}", file=sys.stderr)
            return handlers[args.command](args)
    except KeyboardInterrupt:
        print("wmr-cosim: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:
        from orchestrate.cosim.master import SimulationInterrupted

        if args.debug:
            raise
        if isinstance(exc, SimulationInterrupted):
            print(f"wmr-cosim: {exc}", file=sys.stderr)
            return 130
        if isinstance(exc, _user_errors()):
            return report_error(exc)
        raise


if __name__ == "__main__":
    sys.exit(main())
