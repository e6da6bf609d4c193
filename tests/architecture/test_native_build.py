"""The C build cache of ``orchestrate.native_build``: the same interpreter started by another path
(``python`` vs ``python3``, a venv link) finds the library it built, so gcc does not run again."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

KEY = ("from orchestrate.native_build import python_extension_flags, _file_name; "
       "extra, tag = python_extension_flags(); print(_file_name({'k.c': 'int f(void){return 1;}'}, 'k', extra, tag))")


def test_cache_key_does_not_depend_on_the_interpreter_path():
    here = Path(sys.executable)
    exes = {str(p) for p in (here, here.with_name("python"), here.with_name("python3")) if p.exists()}
    assert len(exes) >= 2, exes
    names = {subprocess.run([exe, "-c", KEY], capture_output=True, text=True, check=True,
                            env=dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[2]))).stdout
             for exe in sorted(exes)}
    assert len(names) == 1, names
