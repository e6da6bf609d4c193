"""The CLI imports what a subcommand needs: ``run`` of built FMUs without plots loads neither the
compiler, nor matplotlib, nor scipy.integrate (~0.2 s, 0.5 s and 0.3 s of imports), nor another
subcommand's modules."""

from __future__ import annotations

import json
import subprocess
import sys

PROBE = """
import json, sys
from orchestrate.cli import main
rc = main(sys.argv[1:])
heavy = sorted({m for m in sys.modules if m.startswith(("orchestrate.compiler", "matplotlib", "scipy.integrate",
                                                         "orchestrate.cli.sweep", "orchestrate.studies"))})
print(json.dumps([rc, heavy]))
"""


def _loaded(*argv: str) -> tuple[int, list[str]]:
    out = subprocess.run([sys.executable, "-c", PROBE, *argv], capture_output=True, text=True, timeout=300, check=True)
    return tuple(json.loads(out.stdout.strip().splitlines()[-1]))


def test_run_without_plots_loads_no_compiler_plots_or_ode_solver(built_fmus, tmp_path):
    rc, heavy = _loaded("run", "--compiled", "--stop-time", "2", "--no-plots", "--quiet", "--out", str(tmp_path / "o"))
    assert rc == 0 and heavy == []


def test_plots_load_matplotlib_only_when_drawn(built_fmus, tmp_path):
    rc, heavy = _loaded("run", "--stop-time", "2", "--quiet", "--out", str(tmp_path / "o"))
    assert rc == 0 and any(m.startswith("matplotlib") for m in heavy)
    assert not any(m.startswith(("orchestrate.compiler", "scipy.integrate")) for m in heavy)
