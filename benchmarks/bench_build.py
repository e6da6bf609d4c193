"""Build time per plant model: Modelica front end, ME3 FMU, ME2, CS3 and CS2 wrappers.

Builds every model of ``orchestrate.compiler.pipeline.DEFAULT_MODELS`` from ``modelica/`` into
a temporary directory (nothing in ``fmus/`` is touched) and prints the wall-clock seconds of
each stage, then the time of an incremental ``build_all`` that finds everything up to date, and the
front end of all models side by side: each file parsed for every model (as one ``load_explicit_ode``
does) against one :class:`~orchestrate.compiler.frontend.ParseCache` for the build (as ``build_all`` does).

Usage: ``python benchmarks/bench_build.py [--repeat N]`` (best of N, default 1).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from orchestrate.compiler.cosim_wrap import wrap_cosim  # noqa: E402
from orchestrate.compiler.fmu_writer import write_me_fmu  # noqa: E402
from orchestrate.compiler.me2_wrap import wrap_me2  # noqa: E402
from orchestrate.compiler.frontend import ParseCache, load_explicit_ode  # noqa: E402
from orchestrate.compiler.pipeline import COSIM_STEP, DEFAULT_MODELS, build_all  # noqa: E402


def _timed(fn, *args, **kwargs):
    t0 = time.perf_counter()
    result = fn(*args, **kwargs)
    return result, time.perf_counter() - t0


def bench_model(modelica_dir: Path, out_dir: Path, short: str, model: str) -> dict[str, float]:
    """Seconds of each build stage of one model."""
    ode, t_front = _timed(load_explicit_ode, modelica_dir, model)
    me, t_me = _timed(write_me_fmu, ode, out_dir / f"{short}_ME3.fmu")
    _, t_me2 = _timed(wrap_me2, me, out_dir / f"{short}_ME2.fmu")
    _, t_cs3 = _timed(wrap_cosim, me, out_dir / f"{short}_CS3.fmu", fmi_version=3, step=COSIM_STEP)
    _, t_cs2 = _timed(wrap_cosim, me, out_dir / f"{short}_CS2.fmu", fmi_version=2, step=COSIM_STEP)
    return {"front end": t_front, "ME3": t_me, "ME2": t_me2, "CS3": t_cs3, "CS2": t_cs2,
            "total": t_front + t_me + t_me2 + t_cs3 + t_cs2, "states": len(ode.states)}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=1, help="best of N runs per model")
    args = parser.parse_args(argv)
    modelica_dir = REPO / "modelica"
    columns = ["front end", "ME3", "ME2", "CS3", "CS2", "total"]
    print(f"{'model':<16}{'states':>7}" + "".join(f"{c + ' [s]':>14}" for c in columns))
    with tempfile.TemporaryDirectory(prefix="bench-build-") as tmp:
        out = Path(tmp)
        for short, model in DEFAULT_MODELS.items():
            runs = [bench_model(modelica_dir, out, short, model) for _ in range(max(1, args.repeat))]
            best = {c: min(r[c] for r in runs) for c in columns}
            print(f"{short:<16}{runs[0]['states']:>7}" + "".join(f"{best[c]:>14.2f}" for c in columns))
        build_dir = out / "pipeline"
        _, t_full = _timed(build_all, modelica_dir, build_dir)
        _, t_noop = _timed(build_all, modelica_dir, build_dir)
        print(f"build_all, all models from scratch: {t_full:.2f} s; "
              f"again, everything up to date: {t_noop * 1e3:.1f} ms")
    t_alone = front_end_seconds(modelica_dir, None)
    cache = ParseCache()
    t_cached = front_end_seconds(modelica_dir, cache)
    print(f"front end of all {len(DEFAULT_MODELS)} models: every file parsed per model {t_alone:.2f} s; "
          f"one ParseCache ({cache.parsed} files parsed) {t_cached:.2f} s; ratio {t_alone / t_cached:.1f}x")


def front_end_seconds(modelica_dir: Path, cache: ParseCache | None) -> float:
    """CPU seconds of loading every default model (``cache``: one for all, or None: parse each time)."""
    t0 = time.process_time()
    for model in DEFAULT_MODELS.values():
        load_explicit_ode(modelica_dir, model, cache=cache)
    return time.process_time() - t0


if __name__ == "__main__":
    main()
