"""``wmr-cosim build``: FMUs (FMI 3 ME, FMI 2 ME, FMI 3 CS, FMI 2 CS) from the project's ``modelica/``
or, with ``--library``, from a user's Modelica library."""

from __future__ import annotations

import argparse
from pathlib import Path

from orchestrate.cli.progress import add_feedback_arguments, configure, restores_logging
from orchestrate.errors import UsageError, folder_argument
from orchestrate.compiler.pipeline import DEFAULT_MODELS, build_all, library_models
from orchestrate.scenario.scenario import PROJECT_FMU_DIR

HELP = "build the plant FMUs (FMI 3 ME, FMI 2 ME, FMI 3 CS, FMI 2 CS) from modelica/ into fmus/"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The ``build`` options."""
    p.add_argument("--force", action="store_true", help="rebuild even if up to date")
    p.add_argument("--model", action="append", help="build only this plant (e.g. Kinematic); with --library the "
                                                    "full Modelica name of a model (e.g. MyLib.Robot); repeatable")
    p.add_argument("--library", type=Path, default=None,
                   help="your Modelica library: a package folder (package.mo) or a single .mo file; "
                        "needs --model; FMUs go to ./fmus unless --out")
    p.add_argument("--out", type=folder_argument, default=None, help="output folder (default: the project's fmus/)")
    add_feedback_arguments(p)


@restores_logging
def command(args: argparse.Namespace) -> int:
    """Build the FMUs the arguments name; print the paths written (stdout), the progress on stderr."""
    feedback = configure(args)
    if args.library is not None:
        if not args.model:
            raise UsageError(f"name the model(s) of {args.library} to build: --model NAME (repeatable)")
        root, models = library_models(args.library, args.model)
        out = args.out or Path("fmus")
    else:
        models = DEFAULT_MODELS
        if args.model:
            unknown = [m for m in args.model if m not in DEFAULT_MODELS]
            if unknown:
                raise UsageError(f"unknown model(s) {', '.join(unknown)}; known: {', '.join(DEFAULT_MODELS)}")
            models = {m: DEFAULT_MODELS[m] for m in args.model}
        root, out = PROJECT_FMU_DIR.parent / "modelica", args.out or PROJECT_FMU_DIR
    with feedback.counter("build", unit="model") as bar:
        done = 0

        def model_done(line: str) -> None:     # build_all's one line per model, at its end
            nonlocal done
            done += 1
            feedback.say(line)
            bar(done, len(models))

        bar(0, len(models))            # drawn at once: a cold build's first model takes ~10 s
        built = build_all(root, out, models=models, force=args.force, progress=model_done, stages=feedback.say)
    for name, variants in built.items():
        print(f"{name}: " + ", ".join(str(p) for p in variants.values()))
    return 0
