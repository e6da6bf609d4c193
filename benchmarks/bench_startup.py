"""Start-up (issue 22): the CPU time of whole ``wmr-cosim`` processes that do little besides starting,
side by side with fmpy's ``simulate_fmu`` on the same FMU with the same settings.

    .venv/bin/python benchmarks/bench_startup.py [--reps N] [--imports] [--no-bytecode-cache]

Every line is one command in a child process; its figures are the median over ``--reps`` runs (the
commands interleaved, so that load from other processes falls on all of them alike) of the CPU time
(user + sys of the child, ``os.wait4``) and the wall time. Targets (on CPU time, which other load on
the shared machine changes less than the wall time):

* ``wmr-cosim --help`` and ``wmr-cosim run --no-plots`` of the default scenario: at most 0.5 s;
* ``wmr-cosim simulate FMU --no-plots``: at most 1.5x the whole process ``python -c "from fmpy import
  simulate_fmu; simulate_fmu(FMU, ...)"`` (fmpy's default CVode) with the same stop time, output
  interval and relative tolerance -- on ``fmus/Kinematic_ME3.fmu`` and on the hand-written C FMU
  ``bouncing_ball`` of ``tests/c_fmus.py`` (FMI 2 and FMI 3, compiled into a temporary folder).

The reference lines (``python -c pass``, ``import numpy``, ``import fmpy``) show the floor every
command that touches an FMU pays, and how loaded the machine is (the CPU time of the same work grows
with the load of a shared machine). ``--imports`` adds, per command, the packages whose imports cost most
(``python -X importtime``, self time summed per top-level package, best of 3).

Bytecode: an installed package has its ``.pyc`` files. When ``PYTHONDONTWRITEBYTECODE`` is set (as on
the project's VM) every child would compile the project's sources at each start; the children then get
``PYTHONPYCACHEPREFIX`` = a temporary folder and one warm-up run of every command, so the figures are
those of an installed package. ``--no-bytecode-cache`` measures with the environment as it is.
The children import ``orchestrate`` from the checkout this script lives in (``PYTHONPATH``).
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

PY = sys.executable
_SCRIPT = Path(PY).parent / "wmr-cosim"
WMR = [str(_SCRIPT)] if _SCRIPT.is_file() else [PY, "-m", "orchestrate.cli"]
#: The settings both simulators get on each FMU: (stop time, output interval, relative tolerance).
SETTINGS = {"Kinematic_ME3": (1.0, 0.002, 1e-5), "bouncing_ball": (3.0, 0.004, 1e-5), "bouncing_ball3": (3.0, 0.004, 1e-5)}
CPU_TARGET = 0.5
RATIO_TARGET = 1.5


def child_env(cache: str | None) -> dict[str, str]:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), *filter(None, [os.environ.get("PYTHONPATH")])]))
    if cache is not None:
        env.pop("PYTHONDONTWRITEBYTECODE", None)
        env["PYTHONPYCACHEPREFIX"] = cache
    return env


def timed(cmd: list[str], env: dict[str, str]) -> tuple[float, float]:
    """CPU (user + sys) and wall time [s] of one child process; exits on a failed command."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    err = proc.stderr.read()
    proc.stderr.close()
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise SystemExit(f"failed ({proc.returncode}): {' '.join(cmd)}\n{err.decode(errors='replace')}")
    return usage.ru_utime + usage.ru_stime, wall


def c_fmus(tmp: Path) -> dict[str, Path]:
    """The C bouncing ball (FMI 2 and 3) of tests/c_fmus.py, or nothing without gcc."""
    if shutil.which("gcc") is None:
        print("   (gcc not found: the C FMU lines are left out)")
        return {}
    from tests.c_fmus import build_c_fmu

    return {"bouncing_ball": build_c_fmu("bouncing_ball", tmp), "bouncing_ball3": build_c_fmu("bouncing_ball", tmp, fmi=3)}


def commands(fmus: dict[str, Path], out: Path) -> list[tuple[str, list[str]]]:
    """``(label, argv)`` of every line, in the order printed."""
    lines = [("python -c pass", [PY, "-c", "pass"]),
             ("python -c 'import numpy'", [PY, "-c", "import numpy"]),
             ("python -c 'import fmpy'", [PY, "-c", "import fmpy"]),
             ("wmr-cosim --help", [*WMR, "--help"]),
             ("wmr-cosim run --help", [*WMR, "run", "--help"]),
             ("wmr-cosim run --no-plots", [*WMR, "run", "--no-plots", "--out", str(out / "run")]),
             ("wmr-cosim run --no-plots --quiet", [*WMR, "run", "--no-plots", "--quiet", "--out", str(out / "run")])]
    for name, path in fmus.items():
        stop, interval, rtol = SETTINGS[name]
        lines.append((f"fmpy simulate_fmu {name}",
                      [PY, "-c", f"from fmpy import simulate_fmu; simulate_fmu({str(path)!r}, stop_time={stop!r}, "
                                 f"output_interval={interval!r}, relative_tolerance={rtol!r})"]))
        flags = [str(path), "--stop-time", str(stop), "--output-interval", str(interval),
                 "--relative-tolerance", str(rtol), "--out", str(out / name)]
        lines.append((f"wmr-cosim simulate {name} --no-plots", [*WMR, "simulate", *flags, "--no-plots"]))
        lines.append((f"wmr-cosim simulate {name}", [*WMR, "simulate", *flags]))
    return lines


def same_rows(fmus: dict[str, Path], out: Path) -> list[str]:
    """A line per FMU: the rows of both simulators' results (the same output grid; fmpy adds a row at each event)."""
    from fmpy import simulate_fmu

    notes = []
    for name, path in fmus.items():
        stop, interval, rtol = SETTINGS[name]
        n_fmpy = len(simulate_fmu(str(path), stop_time=stop, output_interval=interval, relative_tolerance=rtol))
        with open(out / name / "result.csv") as f:
            n_ours = sum(1 for _ in f) - 1
        notes.append(f"{name}: {n_ours} rows (wmr-cosim), {n_fmpy} rows (fmpy)")
    return notes


def import_profile(cmd: list[str], env: dict[str, str], top: int = 6) -> str:
    """The top-level packages whose imports cost ``cmd`` most (self time, best of 3 runs) [ms]."""
    argv = [PY, "-X", "importtime", *(cmd[1:] if cmd[0] == PY else ["-m", "orchestrate.cli", *cmd[1:]])]
    best: dict[str, float] = {}
    for _ in range(3):
        err = subprocess.run(argv, cwd=REPO, env=env, capture_output=True, text=True).stderr
        per: dict[str, float] = {}
        for m in re.finditer(r"import time:\s+(\d+) \|\s+\d+ \| +(\S+)", err):
            key = m.group(2).split(".")[0]
            per[key] = per.get(key, 0.0) + int(m.group(1)) / 1e3
        best = {k: min(v, best.get(k, v)) for k, v in per.items()}
    total = sum(best.values())
    head = sorted(best.items(), key=lambda kv: -kv[1])[:top]
    return f"{total:6.0f} ms of imports: " + ", ".join(f"{k} {v:.0f}" for k, v in head)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--reps", type=int, default=7, help="runs of every command (median; default 7)")
    p.add_argument("--imports", action="store_true", help="also print where each command's imports go")
    p.add_argument("--no-bytecode-cache", action="store_true", help="the environment's bytecode setting as it is")
    args = p.parse_args(argv)
    if not (REPO / "fmus" / "Kinematic_ME3.fmu").is_file():
        print("fmus/Kinematic_ME3.fmu is missing: run `.venv/bin/wmr-cosim build` first", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory(prefix="bench-startup-") as tmp:
        tmp = Path(tmp)
        cached = not args.no_bytecode_cache and bool(os.environ.get("PYTHONDONTWRITEBYTECODE"))
        env = child_env(str(tmp / "pycache") if cached else None)
        fmus = {"Kinematic_ME3": REPO / "fmus" / "Kinematic_ME3.fmu"} | c_fmus(tmp)
        lines = commands(fmus, tmp / "out")
        for _, cmd in lines:                     # warm-up: the bytecode cache, the page cache
            timed(cmd, env)
        cpu: dict[str, list[float]] = {label: [] for label, _ in lines}
        wall: dict[str, list[float]] = {label: [] for label, _ in lines}
        loads = []
        for _ in range(args.reps):
            loads.append(os.getloadavg()[0])
            for label, cmd in lines:
                c, w = timed(cmd, env)
                cpu[label].append(c)
                wall[label].append(w)
        med = {k: statistics.median(v) for k, v in cpu.items()}
        medw = {k: statistics.median(v) for k, v in wall.items()}
        print(f"start-up, median of {args.reps} runs per command (interleaved), 1-min load average "
              f"{min(loads):.1f}-{max(loads):.1f} on {os.cpu_count()} cores; bytecode "
              f"{'cached (PYTHONPYCACHEPREFIX)' if cached else 'as the environment has it'}")
        print(f"   {'command':44s} {'CPU [s]':>8s} {'wall [s]':>9s}   target")
        for label, _ in lines:
            note = ""
            if label in ("wmr-cosim --help", "wmr-cosim run --no-plots", "wmr-cosim run --no-plots --quiet"):
                note = f"<= {CPU_TARGET} s CPU: {'ok' if med[label] <= CPU_TARGET else 'MISSED'}"
            m = re.match(r"wmr-cosim simulate (\S+)( --no-plots)?$", label)
            if m:
                ref = f"fmpy simulate_fmu {m.group(1)}"
                ratio, ratio_w = med[label] / med[ref], medw[label] / medw[ref]
                note = f"{ratio:.2f}x fmpy's CPU ({ratio_w:.2f}x its wall)"
                if m.group(2):
                    note += f", target <= {RATIO_TARGET}x: {'ok' if ratio <= RATIO_TARGET else 'MISSED'}"
                else:
                    note += " (outputs.png: matplotlib; no target)"
            print(f"   {label:44s} {med[label]:8.3f} {medw[label]:9.3f}   {note}")
        for note in same_rows(fmus, tmp / "out"):
            print(f"   rows: {note}")
        if args.imports:
            print("where the imports go (python -X importtime, self time per top-level package, best of 3):")
            for label, cmd in lines:
                if label.startswith(("wmr-cosim", "fmpy")):
                    print(f"   {label:44s} {import_profile(cmd, env)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
