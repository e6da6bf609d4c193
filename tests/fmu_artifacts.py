"""Compare the generated artifacts of two FMU folders byte for byte (a refactoring's proof of no change).

``python tests/fmu_artifacts.py BEFORE AFTER`` compares, for every ``*.fmu`` in either folder, the
members ``modelDescription.xml`` and ``sources/**`` (the C the FMU carries). Two values differ from one
build to the next of the same code and are blanked on both sides before the comparison:
``generationDateAndTime`` (the build's wall clock) and the instantiation token (FMI 3
``instantiationToken``, FMI 2 ``guid``, repeated as ``WMR_TOKEN`` in the C), which CasADi's FMU export
draws afresh for every export (two builds of one commit give two tokens). Binaries are not compared (a compiler may embed paths);
they are compiled from the sources compared here. Exit code 0 when everything is identical, 1 otherwise.
"""

from __future__ import annotations

import re
import sys
import zipfile
from pathlib import Path

_DATE = re.compile(rb'generationDateAndTime="[^"]*"')
_TOKEN = re.compile(rb'(?:instantiationToken|guid)="([^"]*)"')


def artifacts(fmu: Path) -> dict[str, bytes]:
    """``{member: bytes}`` of the compared members of ``fmu`` (the date blanked)."""
    out = {}
    with zipfile.ZipFile(fmu) as z:
        token = _TOKEN.search(z.read("modelDescription.xml"))
        for name in z.namelist():
            if name == "modelDescription.xml" or (name.startswith("sources/") and not name.endswith("/")):
                data = _DATE.sub(b'generationDateAndTime=""', z.read(name))
                out[name] = data.replace(token.group(1), b"TOKEN") if token and token.group(1) else data
    return out


def compare(before: Path, after: Path) -> list[str]:
    """One line per difference (a missing FMU, a missing member, differing bytes)."""
    problems, fmus = [], sorted({p.name for p in before.glob("*.fmu")} | {p.name for p in after.glob("*.fmu")})
    for name in fmus:
        a, b = before / name, after / name
        if not (a.is_file() and b.is_file()):
            problems.append(f"{name}: only in {'before' if a.is_file() else 'after'}")
            continue
        ma, mb = artifacts(a), artifacts(b)
        for member in sorted(set(ma) | set(mb)):
            if member not in ma or member not in mb:
                problems.append(f"{name}:{member}: only in {'before' if member in ma else 'after'}")
            elif ma[member] != mb[member]:
                problems.append(f"{name}:{member}: differs")
        print(f"{name}: {len(ma)} members compared, "
              f"{'identical' if not any(p.startswith(name + ':') for p in problems) else 'DIFFERENT'}")
    print(f"{len(fmus)} FMUs, {len(problems)} differences")
    return problems


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: fmu_artifacts.py BEFORE_DIR AFTER_DIR")
    found = compare(Path(sys.argv[1]), Path(sys.argv[2]))
    for line in found:
        print(line)
    sys.exit(1 if found else 0)
