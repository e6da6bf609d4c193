"""The hand-written C Model Exchange FMUs of ``tests/plant/fmus_c`` (FMI 2.0, with events), built
at test time with gcc against the FMI headers fmpy ships (``fmpy/c-code``), not with the project's
compiler: these are FMUs this project's own tool chain did not write.

    fmu = build_c_fmu("bouncing_ball", tmp_path)      # -> tmp_path / "bouncing_ball.fmu"
"""

from __future__ import annotations

import shutil
import subprocess
import zipfile
from pathlib import Path

import fmpy
import pytest

SOURCES = Path(__file__).resolve().parent / "plant" / "fmus_c"
HEADERS = Path(fmpy.__file__).resolve().parent / "c-code"
MODELS = ("bouncing_ball", "stair", "discrete_io")


def build_c_fmu(name: str, out_dir: Path) -> Path:
    """Compile ``fmus_c/<name>.c`` and zip it with ``<name>.xml`` into ``out_dir/<name>.fmu``."""
    if shutil.which("gcc") is None:
        pytest.skip("gcc is needed to build the C test FMUs")
    lib = out_dir / f"{name}.so"
    subprocess.run(["gcc", "-shared", "-fPIC", "-O2", "-Wall", "-Wextra", "-Werror", "-I", str(HEADERS),
                    "-I", str(SOURCES), str(SOURCES / f"{name}.c"), "-o", str(lib), "-lm"],
                   check=True, capture_output=True, text=True)
    fmu = out_dir / f"{name}.fmu"
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.write(SOURCES / f"{name}.xml", "modelDescription.xml")
        zf.write(lib, f"binaries/{fmpy.platform}/{name}{fmpy.sharedLibraryExtension}")
        zf.write(SOURCES / f"{name}.c", f"sources/{name}.c")
    return fmu


@pytest.fixture(scope="session")
def c_fmus(tmp_path_factory) -> dict[str, Path]:
    """``{"bouncing_ball": path, "stair": path, "discrete_io": path}``, built once per session."""
    d = tmp_path_factory.mktemp("c_fmus")
    return {name: build_c_fmu(name, d) for name in MODELS}
