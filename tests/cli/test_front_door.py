"""The command line's front door: ``--version``, the controller types in ``run --help``, and the
package's type hints shipped (PEP 561 ``py.typed``). The references are the project's own metadata
file (pyproject.toml, read with tomllib) and the controller registry."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from importlib import resources
from pathlib import Path

from orchestrate.scenario.registry import CONTROLLERS

REPO = Path(__file__).resolve().parents[2]


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "orchestrate.cli", *args], capture_output=True, text=True, timeout=120)


def test_version_is_the_distribution_version():
    want = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["version"]
    r = _cli("--version")
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == f"wmr-cosim {want}"


def test_run_help_lists_every_controller_type():
    r = _cli("run", "--help")
    assert r.returncode == 0, r.stderr
    text = " ".join(r.stdout.split())
    missing = [name for name in CONTROLLERS if name not in text]
    assert not missing and len(CONTROLLERS) >= 5, missing


def test_the_package_ships_py_typed():
    assert resources.files("orchestrate").joinpath("py.typed").is_file()
