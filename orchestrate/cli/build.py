"""``wmr-cosim build``: the plant FMUs (FMI 3 ME, FMI 2 ME, FMI 3 CS, FMI 2 CS) from ``modelica/``."""

from __future__ import annotations

import argparse
import sys

from orchestrate.errors import UsageError, folder_argument
from orchestrate.compiler.pipeline import DEFAULT_MODELS, build_all
from orchestrate.scenario.scenario import PROJECT_FMU_DIR

HELP = "build the plant FMUs (FMI 3 ME, FMI 2 ME, FMI 3 CS, FMI 2 CS) from modelica/ into fmus/"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The ``build`` options."""
    p.add_argument("--force", action="store_true", help="rebuild even if up to date")
    p.add_argument("--model", action="append", help="build only this plant (e.g. Kinematic); repeatable")
    p.add_argument("--out", type=folder_argument, default=None, help="output folder (default: the project's fmus/)")


def command(args: argparse.Namespace) -> int:
    """Build the FMUs the arguments name; print the paths written."""
    models = DEFAULT_MODELS
    if args.model:
        unknown = [m for m in args.model if m not in DEFAULT_MODELS]
        if unknown:
            raise UsageError(f"unknown model(s) {', '.join(unknown)}; known: {', '.join(DEFAULT_MODELS)}")
        models = {m: DEFAULT_MODELS[m] for m in args.model}
    out = args.out or PROJECT_FMU_DIR
    built = build_all(PROJECT_FMU_DIR.parent / "modelica", out, models=models, force=args.force,
                      progress=lambda m: print(m, file=sys.stderr))
    for name, variants in built.items():
        print(f"{name}: " + ", ".join(str(p) for p in variants.values()))
    return 0
