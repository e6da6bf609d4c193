"""The hand-written C Model Exchange FMUs of ``tests/plant/fmus_c`` (with events), built at test
time with gcc against the FMI headers fmpy ships (``fmpy/c-code``), not with the project's compiler:
these are FMUs this project's own tool chain did not write. Each model file compiles to FMI 2.0
(``<name>.xml``) and, with ``-DFMI3``, to FMI 3.0 (``<name>3.xml``, identifier ``<name>3``).

    fmu = build_c_fmu("bouncing_ball", tmp_path)            # -> tmp_path / "bouncing_ball.fmu"
    fmu = build_c_fmu("bouncing_ball", tmp_path, fmi=3)     # -> tmp_path / "bouncing_ball3.fmu"
"""

from __future__ import annotations

import shutil
import subprocess
import zipfile
from pathlib import Path

import fmpy
import pytest

from shared_builds import shared_build

SOURCES = Path(__file__).resolve().parent / "plant" / "fmus_c"
HEADERS = Path(fmpy.__file__).resolve().parent / "c-code"
MODELS = ("bouncing_ball", "stair", "discrete_io", "alias_inertia", "string_io", "stair_stop", "discrete_gain")
FMI2_ONLY = ("wall_robot",)
FMI3_ONLY = ("array_gain", "array_robot")      # FMI 3 array variables (FMI 2 has none)
#: The stiff test models of issue 22 (Van der Pol mu = 1000, Robertson, a diode bridge), FMI 2 and 3.
STIFF_MODELS = ("van_der_pol", "robertson", "diode_bridge")


def build_c_fmu(name: str, out_dir: Path, fmi: int = 2) -> Path:
    """Compile ``fmus_c/<name>.c`` for FMI ``fmi`` (2 or 3) and zip it with its model description
    into ``out_dir/<identifier>.fmu``."""
    if shutil.which("gcc") is None:
        pytest.skip("gcc is needed to build the C test FMUs")
    ident = name if fmi == 2 else f"{name}3"
    lib = out_dir / f"{ident}.so"
    subprocess.run(["gcc", "-shared", "-fPIC", "-O2", "-Wall", "-Wextra", "-Werror", "-I", str(HEADERS),
                    "-I", str(SOURCES), *(["-DFMI3"] if fmi == 3 else []), str(SOURCES / f"{name}.c"),
                    "-o", str(lib), "-lm"], check=True, capture_output=True, text=True)
    fmu = out_dir / f"{ident}.fmu"
    platform = fmpy.platform if fmi == 2 else fmpy.platform_tuple
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.write(SOURCES / f"{ident}.xml", "modelDescription.xml")
        zf.write(lib, f"binaries/{platform}/{ident}{fmpy.sharedLibraryExtension}")
        for src in [f"{name}.c", "me_frame.h", "me_frame.c", f"fmi{fmi}_me_frame.c"]:
            zf.write(SOURCES / src, f"sources/{src}")
    return fmu


def build_standalone_c_fmu(name: str, out_dir: Path, description: str | None = None) -> Path:
    """Compile ``fmus_c/<name>.c`` (a whole FMI 2.0 FMU in one file, without the ME frame, e.g. with
    Model Exchange and Co-Simulation in one binary) and zip it with ``fmus_c/<description>.xml``
    (default ``<name>.xml``) into ``out_dir/<description>.fmu``."""
    description = description or name
    if shutil.which("gcc") is None:
        pytest.skip("gcc is needed to build the C test FMUs")
    lib = out_dir / f"{name}.so"
    subprocess.run(["gcc", "-shared", "-fPIC", "-O2", "-Wall", "-Wextra", "-Werror", "-I", str(HEADERS),
                    str(SOURCES / f"{name}.c"), "-o", str(lib), "-lm"], check=True, capture_output=True, text=True)
    fmu = out_dir / f"{description}.fmu"
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.write(SOURCES / f"{description}.xml", "modelDescription.xml")
        zf.write(lib, f"binaries/{fmpy.platform}/{name}{fmpy.sharedLibraryExtension}")
        zf.write(SOURCES / f"{name}.c", f"sources/{name}.c")
    return fmu


@pytest.fixture(scope="session")
def c_fmus(tmp_path_factory) -> dict[str, Path]:
    """``{"bouncing_ball": FMI 2 path, "bouncing_ball3": FMI 3 path, "stair": ..., ...}``, built once per
    test run (shared by the modules that import this fixture and by xdist's workers)."""
    def build(d: Path) -> dict[str, Path]:
        built = {name: build_c_fmu(name, d) for name in MODELS}
        built |= {name: build_c_fmu(name, d) for name in FMI2_ONLY}
        return built | {f"{name}3": build_c_fmu(name, d, fmi=3) for name in MODELS + FMI3_ONLY}

    return shared_build(tmp_path_factory, "c_fmus", build)


@pytest.fixture(scope="session")
def stiff_c_fmus(tmp_path_factory) -> dict[str, Path]:
    """``{"van_der_pol": FMI 2 path, "van_der_pol3": FMI 3 path, "robertson": ..., ...}``, built once per test run."""
    return shared_build(tmp_path_factory, "stiff_c_fmus", lambda d: {
        f"{name}{suffix}": build_c_fmu(name, d, fmi=fmi) for name in STIFF_MODELS for fmi, suffix in ((2, ""), (3, "3"))})
