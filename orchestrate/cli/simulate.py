"""``wmr-cosim simulate``: run any FMU open loop through the project's adapter and master (fmpy's
flags and defaults), write a CSV and a plot of its outputs -- how a user checks a foreign plant
before swapping it in.

    wmr-cosim simulate FMU [--fmi-type ModelExchange|CoSimulation] [--start-time T0] [--stop-time T]
                       [--output-interval H] [--solver cvode|rk4|dop853|euler] [--relative-tolerance RTOL]
                       [--options-file OPT] [--start-values NAME VALUE ...] [--input-file CSV]
                       [--output-variables NAME ...] [--output-file CSV] [--out DIR] [--no-plots]

A Model Exchange FMU is integrated by CVode (fmpy's default solver: BDF with error control, event
indicators located by root finding) at the FMU's default-experiment tolerance (else 1e-5); ``--solver
rk4`` or ``euler`` take one fixed step per output interval. ``--options-file`` reads an FMI Cross-Check
``<Model>_ref.opt`` (StartTime, StopTime, StepSize, RelTol); a flag given as well wins.

The CSV has ``time`` then each variable under its FMU name (FMU units; integers and booleans as
integers, booleans 0/1; an FMI 3 array as one column per element ``name[i,j]``, 1-based, row-major),
then the inputs; ``--input-file`` is fmpy's format: a header ``time,NAME,...`` and one row per time
(booleans ``0``/``1`` or ``true``/``false``; an array as its element columns, or as one column under
its name with the elements separated by spaces). ``--start-values`` takes a number, an array's
elements in one word separated by spaces (``u "1 2 4"``), a String's text or a Binary's hex digits.
String and Binary outputs are left out of the default record (a note says which).

``--out`` is written as one set (``result.csv``, ``outputs.png``; locked, staged, committed like a
run's folder: :mod:`orchestrate.results.outdir`). ``--output-file`` is the file the user named: a
regular file is replaced whole (temporary name and rename), a symbolic link is followed (the link
stays), a character device (``/dev/null``) or a FIFO is written through, and anything else is
refused in one line.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path
from typing import Sequence

import numpy as np

from orchestrate.cli.progress import Feedback, entry_point
from orchestrate.cosim.integrators import SOLVERS
from orchestrate.cosim.master import SimulationError
from orchestrate.cosim.open_loop import default_experiment, generic_plant, simulate_fmu
from orchestrate.errors import UsageError
from orchestrate.results.input_file import cell_number, read_input_file
from orchestrate.results.outdir import FileKinds, OutputFolder
from orchestrate.results.reference_io import read_options_file
from orchestrate.results.signal_plot import plot_signals
from orchestrate.textfile import atomic_write_text, output_target

__all__ = ["cli_simulate", "read_input_file", "write_signals_csv"]

#: The files of ``simulate``'s ``--out`` folder.
SIMULATE_KINDS = FileKinds.of_names(("result.csv", "outputs.png"), last="result.csv")

_INTEGER_TYPES = {"Integer", "Enumeration", "Boolean", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32",
                  "Int64", "UInt64"}


def write_signals_csv(res, path: Path, integer_columns: set[str], named: bool = False) -> Path:
    """``res`` as CSV (header = column names), integer columns without a decimal point; written under a
    temporary name and renamed (``named``: the user named ``path``, so a link is followed and a device
    or FIFO written through: :func:`~orchestrate.textfile.atomic_write_text`)."""
    ints = [n in integer_columns for n in res.names]

    def rows(f) -> None:
        w = csv.writer(f)
        w.writerow(res.names)
        for row in res.data:
            w.writerow([str(int(v)) if is_int and np.isfinite(v) else repr(float(v)) for v, is_int in zip(row, ints)])
    atomic_write_text(path, rows, named=named)
    return path


def _write_rows(res, args: argparse.Namespace, folder: OutputFolder | None, out: Path) -> Path:
    """The CSV of ``res``: the file the user named, else ``result.csv`` of the output folder's set (staged)."""
    integers = _integer_columns(res)
    if args.output_file is not None:
        return write_signals_csv(res, args.output_file, integers, named=True)
    write_signals_csv(res, folder.staging / "result.csv", integers)
    return out / "result.csv"


def _integer_columns(res) -> set[str]:
    """The columns of ``res`` whose FMU variables are integers, enumerations or booleans."""
    return {n for n, t in res.meta.get("variable_types", {}).items() if t in _INTEGER_TYPES}


def _start_values(pairs: Sequence[str] | None) -> dict[str, float | str]:
    """NAME VALUE pairs: a number as a float, any other word as given (an array's elements, a String's
    text, a Binary's hex digits: the plant checks it against the variable's type)."""
    pairs = list(pairs or [])
    if len(pairs) % 2:
        raise UsageError(f"--start-values takes NAME VALUE pairs, got an odd number of words ({len(pairs)})")
    out: dict[str, float | str] = {}
    for k in range(0, len(pairs), 2):
        try:
            out[pairs[k]] = cell_number(pairs[k + 1], "")
        except UsageError:
            out[pairs[k]] = pairs[k + 1]
    return out


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The ``simulate`` options (fmpy's flags)."""
    p.add_argument("fmu", type=Path, help="the FMU (FMI 2 or 3, ME or CS), or an SSP of Co-Simulation FMUs "
                                         "(LOOP.ssp, docs/ssp.md)")
    p.add_argument("--fmi-type", choices=("ModelExchange", "CoSimulation"), help="interface (default: ME if present)")
    p.add_argument("--start-time", type=float, help="start time [s] (default: the FMU's default experiment, else 0)")
    p.add_argument("--stop-time", type=float, help="stop time [s] (default: the FMU's default experiment, else start + 1)")
    p.add_argument("--output-interval", type=float, help="interval between output rows [s] (default: the "
                                                         "experiment's stepSize, else (stop - start) / 500)")
    p.add_argument("--solver", choices=SOLVERS, help="integrator of a Model Exchange FMU: cvode (default; BDF, "
                   "error-controlled, events by root finding), dop853 (error-controlled), rk4 or euler (one "
                   "fixed step per output interval, no error control)")
    p.add_argument("--relative-tolerance", type=float, metavar="RTOL",
                   help="relative tolerance of cvode/dop853, also handed to the FMU (a Co-Simulation FMU's own "
                        "integrator); default: the FMU's default experiment, else 1e-5")
    p.add_argument("--options-file", type=Path, metavar="OPT",
                   help="FMI Cross-Check options file (StartTime, StopTime, StepSize, RelTol)")
    p.add_argument("--start-values", nargs="+", metavar="NAME VALUE", help="start values: NAME VALUE pairs")
    p.add_argument("--input-file", type=Path, help="CSV of input values: time,NAME,... (fmpy's format)")
    p.add_argument("--output-variables", nargs="+", metavar="NAME", help="variables to record (default: the outputs)")
    p.add_argument("--output-file", type=Path, help="CSV to write (default: OUT/result.csv)")
    p.add_argument("--out", type=Path, help="output directory (default: results/simulate-<FMU stem>)")
    p.add_argument("--no-plots", action="store_true", help="do not write outputs.png")


@entry_point("simulate", "Simulate an FMU open loop (fmpy's flags) through the project's adapter.", add_arguments)
def cli_simulate(args: argparse.Namespace, feedback: Feedback) -> int:
    """``wmr-cosim simulate FMU ...`` (see the module docstring): 0 completed or terminated by the FMU, 2 bad input."""
    if args.fmu.suffix.lower() == ".ssp":
        _refuse_ssp_flags(args)
    out = args.out or Path("results") / f"simulate-{args.fmu.stem}"
    opts = read_options_file(args.options_file) if args.options_file else {}
    if args.output_file is not None:
        output_target(args.output_file, named=True)     # a folder, a link to nothing...: refused before the run
    folder = OutputFolder(out, SIMULATE_KINDS) if args.output_file is None or not args.no_plots else None
    if folder is None:
        return _simulate(args, feedback, opts, out, None)
    with folder:        # locked, and refused if it holds files not of an earlier simulate, before the run
        return _simulate(args, feedback, opts, out, folder)


#: The flags of one FMU's run that an SSP's open loop does not take (each component steps itself by
#: doStep; free inputs keep their start values; the record is the system's outputs).
SSP_REFUSED = ("solver", "input_file", "output_variables")


def _refuse_ssp_flags(args: argparse.Namespace) -> None:
    """UsageError for a flag ``simulate LOOP.ssp`` would otherwise ignore (``--fmi-type ModelExchange``
    among them: an SSP's components are Co-Simulation FMUs).

    Parameters
    ----------
    args : the parsed command line.
    """
    given = [k for k in SSP_REFUSED if getattr(args, k) is not None]
    if args.fmi_type == "ModelExchange":
        given.insert(0, "fmi_type")
    if given:
        raise UsageError(f"--{given[0].replace('_', '-')} does not apply to an SSP (its Co-Simulation FMUs step "
                         f"themselves; free inputs keep their start values)")


def _run_stop_time(args: argparse.Namespace, start: float | None, stop: float | None,
                   interval: float | None) -> float:
    """The stop time [s] the run will take, known before it starts (the progress bar's total): ``stop``,
    else the SSP's or the FMU's default experiment, else start + 1 s -- each read as the run reads it
    (:func:`~orchestrate.ssp.run.experiment`, :func:`~orchestrate.cosim.open_loop.default_experiment`),
    so a file the run refuses is refused here with the run's own message.

    Parameters
    ----------
    args : the parsed command line (``fmu``, ``fmi_type``).
    start, stop, interval : the start time, stop time and output interval [s] given by a flag or the
        options file, None where neither gives one.

    Returns
    -------
    float
    """
    if stop is not None:
        return float(stop)
    if args.fmu.suffix.lower() == ".ssp":
        from orchestrate.ssp.read import read_ssp
        from orchestrate.ssp.run import experiment
        return experiment(read_ssp(args.fmu), start, None, 1.0)[1]
    plant = generic_plant(args.fmu, args.output_variables, args.fmi_type)
    try:
        return default_experiment(plant.model_description, start, None, interval)[1]
    finally:
        plant.release()


def _simulate(args: argparse.Namespace, feedback: Feedback, opts: dict, out: Path, folder: OutputFolder | None) -> int:
    """Run the FMU, write the CSV (into ``folder``'s staging folder, or the named file) and the plot."""

    def option(value, key):          # a flag wins over the options file; StepSize 0 means the default
        return value if value is not None or key not in opts or (key == "StepSize" and opts[key] == 0) else opts[key]
    bar = None
    if feedback.force:
        stop = _run_stop_time(args, option(args.start_time, "StartTime"), option(args.stop_time, "StopTime"),
                              option(args.output_interval, "StepSize"))
        bar = feedback.time_bar(stop, "simulate")
    progress = (bar.callback or False) if bar is not None else not feedback.quiet      # one bar for FMU and SSP
    try:        # in a child process: a stuck or crashing FMU ends the run, not this process
        if args.fmu.suffix.lower() == ".ssp":
            from orchestrate.ssp.run import simulate_system
            res = simulate_system(args.fmu, start_time=option(args.start_time, "StartTime"),
                                  stop_time=option(args.stop_time, "StopTime"),
                                  output_interval=option(args.output_interval, "StepSize"),
                                  start_values=_start_values(args.start_values),
                                  relative_tolerance=option(args.relative_tolerance, "RelTol"), isolate=True,
                                  progress=progress)
        else:
            res = simulate_fmu(args.fmu, fmi_type=args.fmi_type, start_time=option(args.start_time, "StartTime"),
                               stop_time=option(args.stop_time, "StopTime"),
                               output_interval=option(args.output_interval, "StepSize"),
                               start_values=_start_values(args.start_values),
                               input=read_input_file(args.input_file) if args.input_file else None,
                               output=args.output_variables, solver=args.solver or "cvode",
                               relative_tolerance=option(args.relative_tolerance, "RelTol"), isolate=True,
                               progress=progress)
    except SimulationError as exc:      # a failure, crash or signal: rows before it kept, one line
        kept = exc.result
        if len(kept):
            where = _write_rows(kept, args, folder, out)
            if folder is not None:
                folder.commit()
            exc.args = (f"{exc} (the {len(kept)} rows before it are in {where})",)
        raise
    finally:
        if bar is not None:
            bar.__exit__(None, None, None)
    csv_path = _write_rows(res, args, folder, out)
    outputs = list(res.meta.get("outputs", res.names[1:]))
    if folder is not None:
        if not args.no_plots and len(res) > 1 and outputs:
            plot_signals(res, outputs, folder.staging / "outputs.png",
                         title=f"{args.fmu.name} ({res.meta.get('fmi_type')})",
                         units=res.meta.get("output_units", {}))   # each run says its columns' units
        folder.commit()
    note = "" if res.status == "completed" else f" ({res.status})"
    if feedback.quiet:
        return 0
    print(f"{csv_path}: {len(res)} rows, {len(res.names) - 1} variables{note}", file=sys.stderr)
    if left_out := res.meta.get("left_out"):
        print(f"note: String/Binary outputs not recorded (the record holds numbers): {', '.join(left_out)}",
              file=sys.stderr)
    return 0
