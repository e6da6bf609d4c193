"""Build time of large or deep Modelica models (issue 26's build goals).

Each case is a generated single-file library built by ``build_all`` (front end, then the ME3, ME2,
CS3 and CS2 FMUs) into a temporary folder; the wall-clock seconds are printed, with the stage lines
the build reports for a long build. Goals (issue 26): 500 states within 30 s, a 5,000-link
algebraic chain within 60 s, 10,000 nested parentheses refused naming the file and line (quickly),
an enumeration taken in linear time.

Usage: ``python benchmarks/bench_build_scaling.py [--only NAME ...]`` (names: ``states500``,
``chain5000``, ``parens10000``, ``parens900``, ``sum20000``, ``enum``).
"""

from __future__ import annotations

import argparse
import resource
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from orchestrate.compiler.pipeline import build_all  # noqa: E402
from orchestrate.errors import WmrCosimError  # noqa: E402


def states(n: int) -> str:
    """``n`` independent first-order states ``der(x_i) = -x_i / i``."""
    decls = "".join(f"  Real x{i}(start = 1, fixed = true);\n" for i in range(1, n + 1))
    eqs = "".join(f"  der(x{i}) = -x{i} / {i};\n" for i in range(1, n + 1))
    return f"model States\n{decls}  output Real y = x1;\nequation\n{eqs}end States;\n"


def chain(n: int) -> str:
    """``n`` algebraic links ``a_i = a_(i-1) + 1`` feeding one state."""
    decls = "".join(f"  Real a{i};\n" for i in range(1, n + 1))
    eqs = "  a1 = sin(time);\n" + "".join(f"  a{i} = a{i - 1} + 1;\n" for i in range(2, n + 1))
    return (f"model Chain\n  Real x(start = 0, fixed = true);\n  output Real y = x;\n{decls}equation\n{eqs}"
            f"  der(x) = a{n} - x;\nend Chain;\n")


def parens(n: int) -> str:
    """``der(x) = -((...(x)...))`` with ``n`` nested parentheses."""
    return (f"model Parens\n  Real x(start = 1, fixed = true);\n  output Real y = x;\nequation\n"
            f"  der(x) = -{'(' * n}x{')' * n};\nend Parens;\n")


def long_sum(n: int) -> str:
    """``der(x) = -(x + x + ... + x) / n`` with ``n`` terms (an expression ``n`` levels deep to pymoca)."""
    return (f"model Sum\n  Real x(start = 1, fixed = true);\n  output Real y = x;\nequation\n"
            f"  der(x) = -({' + '.join(['x'] * n)}) / {n};\nend Sum;\n")


def enumeration() -> str:
    """A model with an enumeration parameter (the build used to branch 2^50 ways)."""
    return ("package Enum\n  type Mode = enumeration(slow, fast);\n  model M\n    parameter Mode m = Mode.fast;\n"
            "    Real x(start = 1, fixed = true);\n    output Real y = x;\n  equation\n"
            "    der(x) = if m == Mode.fast then -2 * x else -x;\n  end M;\nend Enum;\n")


CASES = {
    "states500": ("States", "States", lambda: states(500)),
    "chain5000": ("Chain", "Chain", lambda: chain(5000)),
    "parens10000": ("Parens", "Parens", lambda: parens(10_000)),
    "parens900": ("Parens", "Parens", lambda: parens(900)),
    "sum20000": ("Sum", "Sum", lambda: long_sum(20_000)),
    "enum": ("Enum", "Enum.M", enumeration),
}


def _cpu() -> float:
    """CPU seconds of this process and its finished children (gcc) so far."""
    return sum(resource.getrusage(who).ru_utime + resource.getrusage(who).ru_stime
               for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN))


def run_case(name: str) -> tuple[float, float, str]:
    """Wall and CPU seconds of the build of case ``name`` and its outcome (``built`` or the refusal).

    CPU seconds (this process and gcc) say more than wall seconds on a machine shared with other work."""
    top, model, source = CASES[name]
    with tempfile.TemporaryDirectory(prefix="bench-scaling-") as tmp:
        lib = Path(tmp) / f"{top}.mo"
        lib.write_text(source())
        t0, c0 = time.perf_counter(), _cpu()
        try:
            build_all(Path(tmp), Path(tmp) / "fmus", models={name: model}, force=True,
                      stages=lambda line: print("   ", line, flush=True))
            outcome = "built"
        except WmrCosimError as exc:
            outcome = f"refused: {str(exc).replace(tmp, '<tmp>')}"
        return time.perf_counter() - t0, _cpu() - c0, outcome


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="*", choices=list(CASES), help="run only these cases")
    args = parser.parse_args(argv)
    for name in args.only or list(CASES):
        wall, cpu, outcome = run_case(name)
        print(f"{name:<12} {wall:8.1f} s wall {cpu:8.1f} s CPU  {outcome[:160]}", flush=True)


if __name__ == "__main__":
    main()
