"""Microseconds per derivative evaluation of FMI 3.0 Model Exchange FMUs.

Usage::

    python benchmarks/bench_fmu_eval.py [FMU ...] [-n N] [--compare-optimisation]

Without FMU paths, every ``fmus/*_ME3.fmu`` is measured. One evaluation is
``fmi3SetContinuousStates`` + ``fmi3GetContinuousStateDerivatives`` (the wrapper
re-evaluates the model after every set). Two figures per FMU:

* ``C loop``: a small C driver (``c/fmu_eval_driver.c``, compiled here with gcc) dlopens the
  FMU's shared library and times N evaluations (best of 7): the cost of the model and its FMI wrapper.
* ``fmpy/ctypes``: the same two calls from Python through raw ctypes (best of 5),
  as a Python co-simulation master pays them at least (fmpy's wrappers add more);
  mostly call overhead for small models.

``--compare-optimisation`` also builds two synthetic models (a kinematic unicycle
and a 7-state dynamic WMR with motor currents) with ``-O0`` and ``-O2`` and prints
their build time and evaluation cost.
"""

from __future__ import annotations

import argparse
import ctypes
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi3 import FMU3Model  # noqa: E402

from orchestrate.compiler.fmu_writer import PLATFORM_FMI3, fmi_headers_dir, write_me_fmu  # noqa: E402

DRIVER_C = Path(__file__).resolve().parent / "c" / "fmu_eval_driver.c"  # the C loop


def _driver(build_dir: Path) -> Path:
    exe = build_dir / "fmu_eval_driver"
    subprocess.run(["gcc", "-O2", "-Wall", f"-I{fmi_headers_dir()}", "-o", str(exe), str(DRIVER_C), "-ldl"], check=True)
    return exe


def measure(fmu_path: Path, driver: Path, n: int, work: Path) -> dict[str, float]:
    """``{"c_us": ..., "py_us": ...}``: microseconds per evaluation, C loop and Python/ctypes."""
    md = read_model_description(str(fmu_path))
    unzip = Path(extract(str(fmu_path), str(work / fmu_path.stem)))
    ident = md.modelExchange.modelIdentifier
    library = unzip / "binaries" / PLATFORM_FMI3 / f"{ident}.so"
    nx = len(md.derivatives)
    run = subprocess.run([str(driver), str(library), str(n), str(nx), md.guid], capture_output=True, text=True,
                         check=True)
    c_us = float(run.stdout.split()[0])

    model = FMU3Model(guid=md.guid, unzipDirectory=str(unzip), modelIdentifier=ident, instanceName="bench")
    model.instantiate()
    model.enterInitializationMode()
    model.exitInitializationMode()
    model.enterContinuousTimeMode()
    set_x, get_dx = model.dll.fmi3SetContinuousStates, model.dll.fmi3GetContinuousStateDerivatives
    for f in (set_x, get_dx):
        f.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_double), ctypes.c_size_t]
        f.restype = ctypes.c_int
    x, dx = (ctypes.c_double * nx)(), (ctypes.c_double * nx)()
    model.getContinuousStates(x, nx)
    instance, n_py, py_us = model.component, max(2000, n // 50), float("inf")
    for _ in range(5):  # best of 5: the least disturbed run
        start = time.perf_counter()
        for _ in range(n_py):
            x[0] += 1e-12
            set_x(instance, x, nx)
            get_dx(instance, dx, nx)
        py_us = min(py_us, (time.perf_counter() - start) / n_py * 1e6)
    model.terminate()
    model.freeInstance()
    return {"c_us": c_us, "py_us": py_us, "nx": nx}


def _synthetic_models():
    """A kinematic unicycle and a 7-state dynamic WMR (rigid body + DC motor currents)."""
    import casadi as ca

    from orchestrate.compiler.ode import ExplicitODE, Variable

    t, x, u = ca.SX.sym("t"), ca.SX.sym("x", 3), ca.SX.sym("u", 2)
    unicycle = ExplicitODE(
        name="Bench.Unicycle", description="kinematic unicycle",
        states=[Variable("x", "m"), Variable("y", "m"), Variable("theta", "rad")],
        inputs=[Variable("v", "m/s", start=1.0), Variable("omega", "rad/s", start=0.5)],
        outputs=[Variable("x", "m"), Variable("y", "m"), Variable("theta", "rad")], parameters=[],
        rhs=ca.Function("f", [t, x, u, ca.SX.sym("p", 0)],
                        [ca.vertcat(u[0] * ca.cos(x[2]), u[0] * ca.sin(x[2]), u[1]), x]))
    x, u, p = ca.SX.sym("x", 7), ca.SX.sym("u", 2), ca.SX.sym("p", 9)
    _, _, th, v, w, i_r, i_l = (x[k] for k in range(7))
    m, J, r, L, kt, R, Lm, b, bw = (p[k] for k in range(9))
    w_r, w_l = (v + L * w) / r, (v - L * w) / r
    xdot = ca.vertcat(v * ca.cos(th), v * ca.sin(th), w,
                      (kt * (i_r + i_l) / r - b * v) / m, (L * kt * (i_r - i_l) / r - bw * w) / J,
                      (u[0] - R * i_r - kt * w_r) / Lm, (u[1] - R * i_l - kt * w_l) / Lm)
    names = ["x", "y", "theta", "v", "omega", "iR", "iL"]
    pvals = [10.0, 0.5, 0.05, 0.2, 0.05, 1.0, 0.01, 0.5, 0.1]
    dynamic = ExplicitODE(
        name="Bench.DynamicWMR", description="dynamic WMR with motor currents",
        states=[Variable(n) for n in names], inputs=[Variable("uR", "V"), Variable("uL", "V")],
        outputs=[Variable(n) for n in names[:3]] + [Variable("speed2", "m2/s2")],
        parameters=[Variable(n, start=s) for n, s in zip(["m", "J", "r", "L", "kt", "R", "Lm", "b", "bw"], pvals)],
        rhs=ca.Function("f", [t, x, u, p], [xdot, ca.vertcat(x[0], x[1], x[2], v**2 + (L * w) ** 2)]))
    return [unicycle, dynamic]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("fmus", nargs="*", type=Path, help="ME FMUs (default: fmus/*_ME3.fmu)")
    parser.add_argument("-n", type=int, default=1_000_000, help="evaluations per timed C loop (best of 7)")
    parser.add_argument("--compare-optimisation", action="store_true",
                        help="also build synthetic models with -O0 and -O2 and compare")
    args = parser.parse_args(argv)
    fmus = args.fmus or sorted((REPO / "fmus").glob("*_ME3.fmu"))
    if not fmus and not args.compare_optimisation:
        print("no FMU given and none in fmus/*_ME3.fmu (try --compare-optimisation)")
        return 1
    with tempfile.TemporaryDirectory(prefix="bench-fmu-eval-") as tmp:
        work = Path(tmp)
        driver = _driver(work)
        print(f"{'FMU':40s} {'nx':>3s} {'C loop us/eval':>15s} {'fmpy/ctypes us/eval':>20s}")
        for path in fmus:
            r = measure(Path(path), driver, args.n, work)
            print(f"{Path(path).name:40s} {r['nx']:3d} {r['c_us']:15.3f} {r['py_us']:20.3f}")
        if args.compare_optimisation:
            print(f"\n{'synthetic model':24s} {'flags':5s} {'build s':>8s} {'C loop us/eval':>15s} "
                  f"{'fmpy/ctypes us/eval':>20s}")
            for ode in _synthetic_models():
                c_us = {}
                for flags in ("-O0", "-O2"):
                    start = time.perf_counter()
                    path = write_me_fmu(ode, work / f"{ode.model_identifier}{flags}_ME3.fmu", optimise=flags)
                    build = time.perf_counter() - start
                    r = measure(path, driver, args.n, work)
                    c_us[flags] = r["c_us"]
                    print(f"{ode.name:24s} {flags:5s} {build:8.2f} {r['c_us']:15.3f} {r['py_us']:20.3f}")
                print(f"{'':24s} -O0/-O2 = {c_us['-O0'] / c_us['-O2']:.2f}x (C loop)")
    return 0


if __name__ == "__main__":
    np.seterr(all="ignore")
    raise SystemExit(main())
