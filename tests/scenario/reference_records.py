"""The reference records of ``tests/scenario/test_records_reference.py`` and how they are taken.

    python tests/scenario/reference_records.py          # re-take every reference (after a change meant to alter results)

A reference is every ``EVERY``-th row of ``result.csv`` (and its last row) of ``wmr-cosim run ARGS
--no-plots --quiet``, the lines copied as the writer wrote them (shortest round-trip floats, so the
values read back exactly).
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

DATA = Path(__file__).resolve().parent / "data" / "reference"
#: Rows kept: every 20th of the record (0.2 s at the default 10 ms step) and the last.
EVERY = 20

#: ``id: (args, exit code)``. The ME cases name their fixed-step solver (the default is CVode).
CASES: dict[str, tuple[list[str], int]] = {
    "cs2": (["--plant", "Kinematic_CS2.fmu"], 0),
    "cont": (["--mode", "continuous", "--stop-time", "10"], 0),
    "eng": (["--engine", "compiled", "--stop-time", "10"], 0),
    "aicardi": (["--controller", "aicardi", "--stop-time", "10"], 0),
    "tee": (["--controller", "teel", "--stop-time", "10"], 0),
    "cs": (["--controller", "canudas_sordalen", "--stop-time", "10"], 0),
    "mm": (["--controller", "mcloskey_murray", "--stop-time", "10"], 0),
    "bs": (["--controller", "backstepping", "--plant", "RigidBody_ME3.fmu", "--stop-time", "10", "--solver", "rk4"], 0),
    "bsc": (["--controller", "backstepping-current", "--plant", "MotorDriven_CS3.fmu", "--stop-time", "3",
             "--step", "0.001"], 0),
}


def kept_lines(csv_text: str) -> list[str]:
    """The header and the rows a reference keeps (every ``EVERY``-th and the last)."""
    lines = csv_text.splitlines()
    header, rows = lines[0], lines[1:]
    keep = [r for i, r in enumerate(rows) if i % EVERY == 0 or i == len(rows) - 1]
    return [header, *keep]


def run_case(case_id: str, out: Path) -> tuple[int, str]:
    """Run one case into ``out``: its exit code and ``result.csv``'s text."""
    from orchestrate.cli import main

    args, _ = CASES[case_id]
    code = main(["run", *args, "--out", str(out), "--no-plots", "--quiet"])
    return code, (out / "result.csv").read_text()


def take_all() -> None:
    """Re-take every reference file (temp name + rename)."""
    DATA.mkdir(parents=True, exist_ok=True)
    for case_id, (_, expected) in CASES.items():
        with tempfile.TemporaryDirectory() as tmp:
            code, text = run_case(case_id, Path(tmp) / "out")
        if code != expected:
            raise SystemExit(f"{case_id}: exit code {code}, expected {expected}")
        path = DATA / f"{case_id}.csv"
        tmp_path = path.with_name(f".{path.name}.tmp")
        tmp_path.write_text("\n".join(kept_lines(text)) + "\n")
        tmp_path.replace(path)
        print(f"{case_id}: {path}")


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    take_all()
