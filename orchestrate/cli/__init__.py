"""``wmr-cosim`` command line: one module per subcommand, each holding its own argument parser.

    wmr-cosim build [--force] [--model NAME] [--out DIR]             orchestrate.cli.build
    wmr-cosim run [SCENARIO.toml] [options]                           orchestrate.cli.run
    wmr-cosim inspect FMU [--interface TOML] [--json] [--write-interface PATH]   orchestrate.cli.inspect
    wmr-cosim simulate FMU [fmpy's flags]                             orchestrate.cli.simulate
    wmr-cosim compare RESULT REFERENCE [...]                          orchestrate.cli.compare
    wmr-cosim compare --toolchain [SCENARIO.toml] [...]               orchestrate.cli.compare_toolchain
    wmr-cosim compare --engines [SCENARIO.toml] [...] --out DIR       orchestrate.cli.compare_engines
    wmr-cosim export-ssp [SCENARIO.toml] [...] --out LOOP.ssp         orchestrate.cli.export_ssp
    wmr-cosim motor-analysis | compare-cascades | benchmark-controllers | sweep | robustness  (modules of the same names)

The CLI stays thin: it parses, builds what a script would build, and calls the function a
script calls. A subcommand's module is imported only when that subcommand runs. Every subcommand
reports through :func:`orchestrate.errors.run_command`: a ``WmrCosimError`` (bad input) is one
line ``wmr-cosim: error: <cause>``, exit code 2; Ctrl-C exits with 130; anything else is a bug: the
traceback and a line asking to report it, exit code 1. ``--debug``, before or after any
subcommand (``wmr-cosim --debug run`` or ``wmr-cosim run ... --debug``), re-raises instead. Every
parser is :class:`orchestrate.errors.ArgumentParser`: a usage error is one line, and
``--delta-min -1e-3`` reads the negative number. A subcommand that parses its own arguments is its
``add_arguments(parser)`` and its body, joined by :func:`orchestrate.cli.progress.entry_point`
(the parser, the feedback flags, the parse, the logging set-up and the reporting, written once).
"""

from __future__ import annotations

import argparse
import importlib
import sys
import warnings
from typing import Sequence

from orchestrate.errors import ArgumentParser, run_command

__all__ = ["main"]

#: Subcommands built on the top-level parser: name -> (module, help). The module has
#: ``add_arguments(parser)`` and ``command(args) -> int``.
_PARSED = {
    "build": ("orchestrate.cli.build",
              "build the plant FMUs (FMI 3 ME, FMI 2 ME, FMI 3 CS, FMI 2 CS) from modelica/ into fmus/"),
    "run": ("orchestrate.cli.run", "run a closed-loop scenario and write result.csv, summary.json and plots"),
}

#: Subcommands whose modules parse their own arguments: name -> (module, function, help).
_DELEGATED = {
    "compare-cascades": ("orchestrate.cli.compare_cascades", "cli_compare_cascades",
                         "PI current cascade vs voltage-level backstepping on the motor-driven plant"),
    "benchmark-controllers": ("orchestrate.cli.benchmark_controllers", "cli_benchmark_controllers",
                              "run the paper's law and the baselines on the same scenarios; table and overlay plots"),
    "sweep": ("orchestrate.cli.sweep", "cli_sweep",
              "Monte-Carlo sweep of random initial poses on local processes or a Dask cluster"),
    "robustness": ("orchestrate.cli.robustness", "cli_robustness",
                   "the laws against sensor noise, delay and encoder odometry: a grid of runs, table and plots"),
    "motor-analysis": ("orchestrate.cli.motor_analysis", "cli_motor_analysis",
                       "linearize the motor-driven plant FMU, analyse its motor stage and design the PI current loop"),
    "simulate": ("orchestrate.cli.simulate", "cli_simulate",
                 "simulate any FMU open loop (fmpy's flags) through the project's adapter; CSV and plot of its outputs"),
    "inspect": ("orchestrate.cli.inspect", "cli_inspect",
                "show an FMU's variables and whether they satisfy a plant role set"),
    "compare": ("orchestrate.cli.compare", "cli_compare",
                "compare a result.csv with a reference (cross-check CSV or MAT v4), or --toolchain: "
                "the Python co-simulation against the Modelica closed-loop FMU; or --engines: "
                "the master, libcosim and fmpy's SSP runner on one closed loop"),
    "export-ssp": ("orchestrate.cli.export_ssp", "cli_export_ssp",
                   "write the scenario's closed loop (plant FMU + controller FMU) as an SSP 1.0 archive"),
}
_TOOLCHAIN = ("orchestrate.cli.compare_toolchain", "cli_compare_toolchain")
_ENGINES = ("orchestrate.cli.compare_engines", "cli_compare_engines")


def _parser(command: str | None) -> argparse.ArgumentParser:
    """The top-level parser; only ``command``'s module is imported to add its options."""
    p = ArgumentParser(prog="wmr-cosim", description="Dixon-Jiang-Dawson WMR setpoint regulation on plant FMUs.")
    p.add_argument("--debug", action="store_true", help="show tracebacks (also accepted after the subcommand)")
    p.add_argument("--version", action="version", version=f"wmr-cosim {_version()}")
    sub = p.add_subparsers(dest="command", required=True)
    for name, (module, help_) in _PARSED.items():
        sp = sub.add_parser(name, help=help_)
        if name == command:
            importlib.import_module(module).add_arguments(sp)
    for name, (_, _, help_) in _DELEGATED.items():
        sub.add_parser(name, help=help_, add_help=False)
    return p


def _version() -> str:
    """The installed distribution's version (pyproject.toml), or "unknown" when run from a bare tree."""
    from importlib import metadata
    try:
        return metadata.version("wmr-cosim")
    except metadata.PackageNotFoundError:
        return "unknown"


def _take_debug(argv: list[str]) -> tuple[list[str], bool]:
    """``argv`` without its ``--debug`` flags (anywhere before a ``--``), and whether there was one."""
    end = argv.index("--") if "--" in argv else len(argv)
    kept = [a for a in argv[:end] if a != "--debug"] + argv[end:]
    return kept, len(kept) != len(argv)


def main(argv: Sequence[str] | None = None) -> int:
    """``wmr-cosim``: run the subcommand ``argv`` names; return its exit code (see the module docstring).

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments after ``wmr-cosim`` (default ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit code: 0 done, 1 a check failed or a bug, 2 bad input, 128 + the signal number.
    """
    argv, debug = _take_debug(list(sys.argv[1:] if argv is None else argv))
    if argv[:1] == ["compare"] and ("--toolchain" in argv or "--engines" in argv):
        module, func = _TOOLCHAIN if "--toolchain" in argv else _ENGINES
        return run_command(lambda: getattr(importlib.import_module(module), func)(argv[1:]), debug=debug)
    if argv[:1] and argv[0] in _DELEGATED:
        module, func, _ = _DELEGATED[argv[0]]
        return run_command(lambda: getattr(importlib.import_module(module), func)(argv[1:]), debug=debug)
    command = next((a for a in argv if not a.startswith("-")), None)
    try:
        args = _parser(command).parse_args(argv)
    except SystemExit as exc:      # --help (0) or a usage error (2, one line already printed)
        return 0 if exc.code in (0, None) else 2

    def body() -> int:
        handler = importlib.import_module(_PARSED[args.command][0]).command
        with warnings.catch_warnings():
            warnings.simplefilter("default")
            warnings.showwarning = lambda message, *a, **k: print(f"wmr-cosim: warning: {message}", file=sys.stderr)
            return handler(args)

    return run_command(body, debug=debug)
