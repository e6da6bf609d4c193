"""The public API of ``orchestrate``: the README's script imports from the package root.

Each name resolves to the object its sub-package defines (not a copy), and ``import orchestrate``
imports none of the sub-packages until a name is used (a subcommand pays only for what it touches).
"""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

import orchestrate


def test_the_readme_script_imports_work():
    from orchestrate import DixonGains, DixonRegulator, open_plant, run_scenario, simulate  # noqa: F401


@pytest.mark.parametrize("name", orchestrate.__all__)
def test_each_public_name_is_the_object_of_its_module(name):
    module = importlib.import_module(orchestrate._API[name])
    assert getattr(orchestrate, name) is getattr(module, name)


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'simulat'"):
        orchestrate.simulat  # noqa: B018


def test_importing_the_package_imports_no_sub_package():
    code = ("import sys, orchestrate; "
            "print(sorted(m for m in sys.modules if m.startswith('orchestrate.')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
