"""A stuck or crashing FMU (issue 26): ``wmr-cosim run`` and ``wmr-cosim simulate`` as subprocesses on a
hand-written C FMU (``tests/plant/fmus_c/faulty.c``: a unicycle, FMI 2.0 ME and CS, written for these
tests and not by the project's tool chain) that, from t = 0.3 s, loops forever, calls ``abort()``,
dereferences NULL or calls ``exit()`` inside the FMI function its parameters choose.

Checked each time: the exit code; one stderr line naming the FMU and the FMI function; ``summary.json``'s
status; the rows before the fault in ``result.csv``, equal bit for bit to the same FMU run without a
fault (an independent run, in this process); no ``wmr-plant-*`` folder in the run's private TMPDIR; and,
for a stuck FMU, the end of the process within 2 s of SIGINT or SIGTERM.
"""

from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from c_fmus import build_standalone_c_fmu
from orchestrate.cli import main
from orchestrate.results.csvfile import read_csv
from orchestrate.results.store import STAGING_PREFIX

INTERFACE = 'plant = "kinematic"\n[inputs]\nv = "v"\nomega = "omega"\n[outputs]\nx = "x"\ny = "y"\ntheta = "theta"\n'
# the parameters of faulty.c
HANG, ABORT, SEGV, EXIT0 = 1, 2, 3, 4
DO_STEP, GET_DERIVATIVES, GET_REAL, SET_REAL, EXIT_INIT = 1, 2, 3, 4, 5
H = 0.01
#: Seconds from the signal to the end of the process (the issue's bound).
BOUND = 2.0

#: (name, FMU file, command-line arguments of run, FMI function the fault is put into, rows before it).
#: CS: doStep from t = 0.3 s fails, the row at 0.3 s is complete (31 rows). ME with RK4: the stage at
#: t + h of the step from 0.29 s reaches 0.3 s, so the rows are 0 .. 0.29 s (30 rows).
RUN_CASES = {
    "me-rk4": ("faulty.fmu", ["--solver", "rk4", "--loop", "python"], GET_DERIVATIVES, "fmi2GetDerivatives", 30),
    "me-cvode": ("faulty.fmu", ["--solver", "cvode"], GET_DERIVATIVES, "fmi2GetDerivatives", None),
    "cs-python": ("faulty_cs.fmu", ["--loop", "python"], DO_STEP, "fmi2DoStep", 31),
    "cs-native": ("faulty_cs.fmu", ["--compiled", "--loop", "native"], DO_STEP, "fmi2DoStep", 31),
    "me-native": ("faulty.fmu", ["--compiled", "--loop", "native", "--solver", "rk4"], GET_DERIVATIVES,
                  "fmi2GetDerivatives", 30),
}


@pytest.fixture(scope="module")
def faulty(tmp_path_factory) -> Path:
    """A folder with faulty.fmu (ME and CS), faulty_cs.fmu (CS only) and their interface file."""
    d = tmp_path_factory.mktemp("faulty")
    build_standalone_c_fmu("faulty", d)
    build_standalone_c_fmu("faulty", d, "faulty_cs")
    (d / "faulty.toml").write_text(INTERFACE)
    return d


def _scenario(folder: Path, fmu: str, fault: int, where: int, name: str) -> Path:
    path = folder / f"{name}.toml"
    path.write_text(f'plant = "{folder / fmu}"\ninterface = "{folder / "faulty.toml"}"\nstop_time = 2.0\n'
                    f'step = {H}\ninitial = [-1.0, -1.0, 1.5707963267948966]\n'
                    f'[start_values]\nfault = {fault}\nwhere = {where}\n')
    return path


@pytest.fixture(scope="module")
def reference(faulty) -> dict[str, np.ndarray]:
    """Each case's rows without a fault (fault = 0), run in this process."""
    ref = {}
    for name, (fmu, args, where, _, _) in RUN_CASES.items():
        out = faulty / f"ref-{name}"
        sc = _scenario(faulty, fmu, 0, where, f"ref-{name}")
        assert main(["run", str(sc), *args, "--out", str(out), "--no-plots", "--quiet"]) == 0
        ref[name] = read_csv(out / "result.csv")[1]
    return ref


def _start(argv: list[str], tmp: Path, stuck: Path | None = None) -> subprocess.Popen:
    tmp.mkdir(exist_ok=True)
    env = dict(os.environ, TMPDIR=str(tmp), PYTHONUNBUFFERED="1")
    if stuck is not None:
        env["WMR_FAULTY_STUCK"] = str(stuck)
    return subprocess.Popen([sys.executable, "-m", "orchestrate.cli", *argv], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, env=env, text=True)


def _wait_for(path: Path, proc: subprocess.Popen, timeout: float = 120.0) -> None:
    t0 = time.monotonic()
    while not path.exists():
        if proc.poll() is not None:
            raise AssertionError(f"the run ended (exit {proc.returncode}) before the FMU got stuck: "
                                 f"{proc.stderr.read()}")
        if time.monotonic() - t0 > timeout:
            proc.kill()
            raise AssertionError("the FMU did not get stuck")
        time.sleep(0.01)


def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, lines
    return lines[0]


def _check_rows(data: np.ndarray, ref: np.ndarray, expected: int | None) -> None:
    """The rows before the fault: the fault-free run's first rows bit for bit, ending before t = 0.3 s
    (0.3 s itself for doStep, whose fault comes after the row at its start)."""
    if expected is not None:
        assert len(data) == expected
    assert 0 < len(data) <= 31 and data[-1, 0] <= 0.3 + 1e-12
    assert np.array_equal(data.view(np.uint64), ref[:len(data)].view(np.uint64))


def _check_clean(out: Path | None, tmp: Path, pid: int) -> None:
    assert not list(tmp.glob("wmr-plant-*")), "extracted FMU folder left in TMPDIR"
    if out is not None:     # the staging folder is .wmr-run-<pid>, or .wmr-run-<pid>-<random> when that is taken
        assert not list(out.glob(f"{STAGING_PREFIX}*")), "staging folder left behind"


SIGNALS = [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")]
#: Each case once, with SIGINT or SIGTERM: the command's one handler (orchestrate.errors.signals_as_interrupts)
#: turns both alike into the stop of the stuck simulation process; the signal decides only the word and
#: the code (128 + signum). Each signal meets ME and CS, the Python and the native loop (and SIGTERM
#: CVode), so every case's path and both signals' words and codes are checked; the full cross product
#: ran the same paths twice (with the simulate tests below: 14 subprocesses stuck spinning in an FMU call, now 7).
RUN_SIGNALS = {"me-rk4": SIGNALS[0], "me-cvode": SIGNALS[1], "cs-python": SIGNALS[1], "cs-native": SIGNALS[0],
               "me-native": SIGNALS[1]}


@pytest.mark.parametrize("case, signum, code, word", [(c, *RUN_SIGNALS[c]) for c in sorted(RUN_CASES)],
                         ids=[f"{RUN_SIGNALS[c][2]}-{c}" for c in sorted(RUN_CASES)])
def test_run_stuck_in_an_fmu_call_ends_within_2_s_of_a_signal(faulty, reference, tmp_path, case, signum, code,
                                                              word):
    fmu, args, where, function, rows = RUN_CASES[case]
    out, stuck = tmp_path / "out", tmp_path / "stuck"
    sc = _scenario(faulty, fmu, HANG, where, "hang")
    proc = _start(["run", str(sc), *args, "--out", str(out), "--no-plots", "--quiet"], tmp_path / "tmp", stuck)
    _wait_for(stuck, proc)
    time.sleep(0.2)                         # stuck for a while, not just arrived
    t0 = time.monotonic()
    proc.send_signal(signum)
    try:
        _, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    took = time.monotonic() - t0
    assert took < BOUND, f"{took:.2f} s after the signal"
    assert proc.returncode == code, err
    line = _one_line(err)
    assert word in line and fmu in line and f"did not return from {function}" in line, line
    s = json.loads((out / "summary.json").read_text())
    names, data = read_csv(out / "result.csv")
    assert s["status"] == word and s["rows"] == len(data)
    assert f"; {len(data)} rows kept" in line
    _check_rows(data, reference[case], rows)
    _check_clean(out, tmp_path / "tmp", proc.pid)


CRASHES = [(ABORT, "SIGABRT"), (SEGV, "SIGSEGV"), (EXIT0, "exit(0)")]


@pytest.mark.parametrize("case", ["me-rk4", "cs-python", "cs-native", "me-native"])
@pytest.mark.parametrize("fault, what", CRASHES, ids=[c[1] for c in CRASHES])
def test_run_crashing_in_an_fmu_call_fails_in_one_line_naming_the_function(faulty, reference, tmp_path, case,
                                                                           fault, what):
    fmu, args, where, function, rows = RUN_CASES[case]
    out = tmp_path / "out"
    sc = _scenario(faulty, fmu, fault, where, "crash")
    proc = _start(["run", str(sc), *args, "--out", str(out), "--no-plots", "--quiet"], tmp_path / "tmp")
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 2, err          # exit(0) inside the FMU is not a success
    line = _one_line(err)
    assert line.startswith("wmr-cosim: error: ") and fmu in line and what in line and f"in {function} " in line, line
    s = json.loads((out / "summary.json").read_text())
    names, data = read_csv(out / "result.csv")
    assert s["status"] == "failed" and s["rows"] == len(data) and what in s["status_detail"]
    assert f"the {len(data)} rows before it are in" in line
    _check_rows(data, reference[case], rows)
    _check_clean(out, tmp_path / "tmp", proc.pid)


def test_run_crashing_at_initialization_names_the_fmpy_call(faulty, tmp_path):
    """``fmi2ExitInitializationMode`` goes through fmpy's wrapper (not a raw call): named as well."""
    out = tmp_path / "out"
    sc = _scenario(faulty, "faulty.fmu", ABORT, EXIT_INIT, "init")
    proc = _start(["run", str(sc), "--solver", "rk4", "--out", str(out), "--no-plots", "--quiet"], tmp_path / "tmp")
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 2, err
    line = _one_line(err)
    assert "faulty.fmu crashed in fmi2ExitInitializationMode (SIGABRT" in line and "before the first row" in line
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "failed" and s["rows"] == 0
    _check_clean(out, tmp_path / "tmp", proc.pid)


SIMULATE_CASES = {"cs": ("faulty_cs.fmu", DO_STEP, "fmi2DoStep", 31),
                  "me": ("faulty.fmu", GET_DERIVATIVES, "fmi2GetDerivatives", None)}


@pytest.fixture(scope="module")
def simulate_reference(faulty) -> dict[str, np.ndarray]:
    """Each FMU's ``simulate`` rows without a fault, run in this process: once per FMU for the simulate
    tests below (the same command on the same file, deterministic; each test compared against it)."""
    ref = {}
    for fmu in sorted({case[0] for case in SIMULATE_CASES.values()}):
        out = faulty / f"simulate-ref-{fmu}"
        assert main(["simulate", str(faulty / fmu), "--out", str(out), "--no-plots"]) == 0
        ref[fmu] = np.loadtxt(out / "result.csv", delimiter=",", skiprows=1)
    return ref


#: As for run: one handler for both signals; each case once, SIGINT on CS, SIGTERM on ME.
SIMULATE_SIGNALS = {"cs": SIGNALS[0], "me": SIGNALS[1]}


@pytest.mark.parametrize("case, signum, code, word", [(c, *SIMULATE_SIGNALS[c]) for c in sorted(SIMULATE_CASES)],
                         ids=[f"{SIMULATE_SIGNALS[c][2]}-{c}" for c in sorted(SIMULATE_CASES)])
def test_simulate_stuck_in_an_fmu_call_ends_within_2_s_of_a_signal(faulty, simulate_reference, tmp_path, case, signum,
                                                                   code, word):
    fmu, where, function, rows = SIMULATE_CASES[case]
    ref = simulate_reference[fmu]
    out, stuck = tmp_path / "out", tmp_path / "stuck"
    proc = _start(["simulate", str(faulty / fmu), "--start-values", "fault", str(HANG), "where", str(where),
                   "--out", str(out), "--no-plots"], tmp_path / "tmp", stuck)
    _wait_for(stuck, proc)
    time.sleep(0.2)
    t0 = time.monotonic()
    proc.send_signal(signum)
    try:
        _, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert time.monotonic() - t0 < BOUND
    assert proc.returncode == code, err
    line = _one_line(err)
    assert word in line and fmu in line and f"did not return from {function}" in line, line
    data = np.loadtxt(out / "result.csv", delimiter=",", skiprows=1, ndmin=2)
    assert f"the {len(data)} rows before it are in" in line
    if rows is not None:
        assert len(data) == rows
    assert 0 < len(data) <= 31 and np.array_equal(data, ref[:len(data)])   # repr() of floats: exact
    _check_clean(None, tmp_path / "tmp", proc.pid)


@pytest.mark.parametrize("fault, what", CRASHES, ids=[c[1] for c in CRASHES])
def test_simulate_crashing_in_an_fmu_call_fails_in_one_line(faulty, simulate_reference, tmp_path, fault, what):
    ref = simulate_reference["faulty_cs.fmu"]
    out = tmp_path / "out"
    proc = _start(["simulate", str(faulty / "faulty_cs.fmu"), "--start-values", "fault", str(fault), "where",
                   str(DO_STEP), "--out", str(out), "--no-plots"], tmp_path / "tmp")
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 2, err
    line = _one_line(err)
    assert "faulty_cs.fmu" in line and what in line and "in fmi2DoStep " in line, line
    data = np.loadtxt(out / "result.csv", delimiter=",", skiprows=1, ndmin=2)
    assert len(data) == 31 and np.array_equal(data, ref[:31])
    _check_clean(None, tmp_path / "tmp", proc.pid)


def test_a_signal_to_a_responsive_run_stops_it_without_killing_it(built_fmus, tmp_path):
    """The signal is relayed: the simulation stops by itself (no 'killed' in the line) and hands over
    every row it computed."""
    out = tmp_path / "out"
    proc = _start(["run", "--stop-time", "100000", "--step", "0.001", "--loop", "python", "--out", str(out),
                   "--no-plots", "--quiet"], tmp_path / "tmp")
    t0 = time.monotonic()
    while not (out / f"{STAGING_PREFIX}{proc.pid}" / "result.csv").exists() or \
            (out / f"{STAGING_PREFIX}{proc.pid}" / "result.csv").stat().st_size < 1000:
        assert proc.poll() is None and time.monotonic() - t0 < 120
        time.sleep(0.01)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    line = _one_line(err)
    assert proc.returncode == 143 and "terminated at t = " in line and "killed" not in line, line
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "terminated" and s["rows"] == len(read_csv(out / "result.csv")[1]) > 4096
    _check_clean(out, tmp_path / "tmp", proc.pid)


def test_the_simulation_process_dies_with_a_killed_parent(faulty, tmp_path):
    """SIGKILL to the command (nothing can be relayed): its simulation process goes too (PR_SET_PDEATHSIG)."""
    stuck = tmp_path / "stuck"
    sc = _scenario(faulty, "faulty_cs.fmu", HANG, DO_STEP, "hang")
    proc = _start(["run", str(sc), "--out", str(tmp_path / "out"), "--no-plots", "--quiet"], tmp_path / "tmp", stuck)
    _wait_for(stuck, proc)
    children = Path(f"/proc/{proc.pid}/task/{proc.pid}/children").read_text().split()
    assert len(children) == 1
    child = int(children[0])
    proc.kill()
    proc.communicate(timeout=30)
    t0 = time.monotonic()
    while Path(f"/proc/{child}").exists() and "zombie" not in _state(child):
        assert time.monotonic() - t0 < 5, "the simulation process outlived its parent"
        time.sleep(0.01)


def _state(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/status").read_text().split("State:")[1].split("\n")[0]
    except (OSError, IndexError):
        return "zombie"


def test_the_progress_bar_still_appears(built_fmus, tmp_path):
    """The bar is drawn by the simulation process on the terminal (a pseudo-terminal here)."""
    import fcntl
    import pty
    import select
    import struct
    import termios

    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))   # tqdm draws in the width
    out = tmp_path / "out"
    env = dict(os.environ, TMPDIR=str(tmp_path))
    proc = subprocess.Popen([sys.executable, "-m", "orchestrate.cli", "run", "--stop-time", "100000", "--step",
                             "0.001", "--out", str(out), "--no-plots"], stdout=subprocess.DEVNULL, stderr=slave,
                            env=env)
    os.close(slave)
    seen, t0 = b"", time.monotonic()
    try:
        while b"t=" not in seen or b"/100000.00 s" not in seen:
            assert proc.poll() is None and time.monotonic() - t0 < 120, seen
            if select.select([master], [], [], 0.5)[0]:
                seen += os.read(master, 4096)
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=60)
        os.close(master)
    assert proc.returncode == 130


def _read_pty(master: int, proc: subprocess.Popen, until, timeout: float = 120.0) -> bytes:
    """What the pseudo-terminal shows until ``until(seen)`` or the end of the process (EIO)."""
    seen, t0 = b"", time.monotonic()
    while not until(seen):
        assert time.monotonic() - t0 < timeout, seen
        if select.select([master], [], [], 0.2)[0]:
            try:
                chunk = os.read(master, 4096)
            except OSError:         # EIO: every writer closed the terminal
                break
            if not chunk:
                break
            seen += chunk
        elif proc.poll() is not None:
            break
    return seen


def test_a_killed_simulation_leaves_no_progress_bar_before_the_line(faulty, tmp_path):
    """The bar is drawn by the simulation process; killed inside fmi2DoStep it cannot close it, so the
    command clears the bar's line on the terminal before its one-line report: the report's line on the
    terminal holds the report only (what a user sees: the text after the last carriage return)."""
    import fcntl
    import pty
    import struct
    import termios

    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))
    stuck, go = tmp_path / "stuck", tmp_path / "go"
    sc = _scenario(faulty, "faulty_cs.fmu", HANG, DO_STEP, "hang-late")
    sc.write_text(sc.read_text().replace("stop_time = 2.0", "stop_time = 100000.0"))
    # the FMU gets stuck once "go" exists: after the bar is drawn (it appears after PROGRESS_DELAY)
    env = dict(os.environ, TMPDIR=str(tmp_path), WMR_FAULTY_STUCK=str(stuck), WMR_FAULTY_GO=str(go))
    proc = subprocess.Popen([sys.executable, "-m", "orchestrate.cli", "run", str(sc), "--out", str(tmp_path / "out"),
                             "--no-plots"], stdout=subprocess.DEVNULL, stderr=slave, env=env)
    os.close(slave)
    try:
        seen = _read_pty(master, proc, lambda s: b"t=" in s)
        go.touch()
        seen += _read_pty(master, proc, lambda s: stuck.exists())
        proc.send_signal(signal.SIGINT)
        seen += _read_pty(master, proc, lambda s: False)
        proc.wait(timeout=30)
    finally:
        proc.kill()
        os.close(master)
    assert proc.returncode == 130
    text = seen.decode("utf-8", "replace")
    assert "t=" in text                                   # the bar was there
    report = text.rstrip().rsplit("\n", 1)[-1]
    shown = report.rsplit("\r", 1)[-1]
    assert shown.startswith("\x1b[Kwmr-cosim: interrupted at t = ") and "did not return from fmi2DoStep" in shown, \
        repr(report)
