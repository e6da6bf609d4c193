"""Check an FMU archive *before* it is extracted or its binary loaded.

    check_fmu_archive("fmus/Other_ME2.fmu")            # None, or FMUSafetyError

An FMU is a zip file from somewhere else. Extracting it writes files and loading it
runs its code, so :func:`check_fmu_archive` refuses, from the zip's central
directory and ``modelDescription.xml`` alone, an archive that

* is not a zip file, is corrupt, or has encrypted, duplicate or overlapping entries
  (overlapping entries are how non-recursive zip bombs reuse one compressed block);
* has an entry with an absolute path (``/x``, ``\\x``, ``C:x``), a ``..`` path
  component, a symbolic link or another non-regular file;
* unpacks to more than ``max_unpacked_bytes`` in total, or has an entry larger than
  1 MiB that is compressed more than ``max_compression_ratio`` : 1;
* lacks ``modelDescription.xml`` at its root, declares XML entities or a DTD in it
  (decided by parsing it, in whatever encoding its XML declaration or byte-order mark names,
  e.g. UTF-16: :func:`check_no_dtd`),
  has an FMI version other than 2.0 / 3.x, or no Model Exchange / Co-Simulation
  interface (the one asked for by ``interface_type``);
* lacks the shared library for this machine: ``binaries/<platform_tuple>/<id>.so``
  for FMI 3 (e.g. ``x86_64-linux``), ``binaries/<platform>/<id>.so`` for FMI 2
  (e.g. ``linux64``), with the platform names of :mod:`fmpy`.

Every refusal is an :class:`FMUSafetyError` with one line naming the file and cause.
"""

from __future__ import annotations

import contextlib
import re
import stat
import zipfile
import xml.etree.ElementTree as ET
from xml.parsers import expat
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Callable, Iterator

import fmpy

from orchestrate.plant.errors import PlantError

__all__ = [
    "FMUSafetyError",
    "ArchiveInfo",
    "check_fmu_archive",
    "check_no_dtd",
    "check_archive_entries",
    "open_zip_archive",
    "MAX_UNPACKED_BYTES",
    "MAX_COMPRESSION_RATIO",
]

#: Default bound on the total unpacked size of an FMU (bytes).
MAX_UNPACKED_BYTES = 500 * 2**20
#: Default bound on ``file_size / compress_size`` of an entry larger than :data:`RATIO_MIN_BYTES`.
#: Shared libraries compress 2-5:1 and XML 10-50:1; DEFLATE's own limit is about 1032:1.
MAX_COMPRESSION_RATIO = 200.0
#: Entries smaller than this are exempt from the ratio bound (a tiny file cannot be a bomb).
RATIO_MIN_BYTES = 2**20

_DRIVE = re.compile(r"^[A-Za-z]:")
_SUPPORTED_INTERFACES = {"ME": "ModelExchange", "CS": "CoSimulation"}


class FMUSafetyError(PlantError):
    """An FMU archive is unsafe or unusable on this machine (one-line cause)."""


@dataclass(frozen=True)
class ArchiveInfo:
    """What :func:`check_fmu_archive` learnt from an accepted archive."""

    fmi_version: str
    model_identifiers: dict[str, str]  # "ME"/"CS" -> modelIdentifier
    interface_type: str  # "ME" or "CS": the one the binary was checked for
    binary: str | None  # archive path of the shared library checked, None if not required
    unpacked_bytes: int


def _fail(path: Path, cause: str, what: str = "FMU") -> FMUSafetyError:
    return FMUSafetyError(f"unsafe or unusable {what} {path}: {cause}")


def _entry_problem(info: zipfile.ZipInfo) -> str | None:
    """Why one central-directory entry is unsafe, or None."""
    name = info.filename
    shown = name if len(name) <= 80 else name[:77] + "..."
    if not name:
        return "entry with an empty name"
    if "\x00" in name:
        return f"entry '{shown!r}' has a NUL character in its name"
    if name.startswith(("/", "\\")) or _DRIVE.match(name):
        return f"entry '{shown}' has an absolute path"
    if ".." in re.split(r"[/\\]", name):
        return f"entry '{shown}' has a '..' path component (escapes the archive)"
    if info.flag_bits & 0x1:
        return f"entry '{shown}' is encrypted"
    mode = info.external_attr >> 16
    if mode and info.create_system == 3:  # Unix permission bits are meaningful
        if stat.S_ISLNK(mode):
            return f"entry '{shown}' is a symbolic link"
        if not (stat.S_ISREG(mode) or stat.S_ISDIR(mode)) and stat.S_IFMT(mode):
            return f"entry '{shown}' is not a regular file or directory"
    return None


def check_archive_entries(path: str | Path, infos: list[zipfile.ZipInfo], *, what: str = "archive",
                          max_unpacked_bytes: int = MAX_UNPACKED_BYTES,
                          max_compression_ratio: float = MAX_COMPRESSION_RATIO) -> int:
    """The entry checks of :func:`check_fmu_archive` for any zip archive (e.g. an SSP), before extraction.

    Parameters
    ----------
    path : the archive, for the message.
    infos : its central directory (``ZipFile.infolist()``).
    what : what the archive is, named in the message (``"SSP"``).
    max_unpacked_bytes, max_compression_ratio : as for :func:`check_fmu_archive`.

    Returns
    -------
    int
        The bytes the entries unpack to.

    Raises
    ------
    FMUSafetyError
        ``unsafe or unusable <what> <path>: <cause>`` (absolute or ``..`` names, links, duplicates,
        overlapping entries, sizes).
    """
    return _check_entries(Path(path), infos, max_unpacked_bytes, max_compression_ratio, what)


@contextlib.contextmanager
def open_zip_archive(path: Path, fail: Callable[[str], Exception], not_zip: str = "not a zip archive",
                     ) -> Iterator[tuple[zipfile.ZipFile, list[zipfile.ZipInfo]]]:
    """The zip archive ``path`` opened, with its central directory; what keeps it from being read is one line.

    Used as ``with open_zip_archive(path, fail) as (zf, infos):`` by the FMU check and the SSP reader.
    The caller has checked that ``path`` is a file (each names the missing file its own way).

    Parameters
    ----------
    path : Path
        The archive.
    fail : callable
        ``cause -> exception``: the caller's one-line error naming ``path`` and the cause.
    not_zip : str
        The cause for a file that is not a zip archive.

    Yields
    ------
    (zipfile.ZipFile, list of zipfile.ZipInfo)
        The open archive and ``ZipFile.infolist()``.

    Raises
    ------
    Exception
        ``fail(not_zip)``, or ``fail("corrupt zip archive: <cause>")`` when opening it, or reading it in
        the ``with`` body, raises :class:`zipfile.BadZipFile`.
    """
    if not zipfile.is_zipfile(path):
        raise fail(not_zip)
    try:
        with zipfile.ZipFile(path) as zf:
            yield zf, zf.infolist()
    except zipfile.BadZipFile as exc:
        raise fail(f"corrupt zip archive: {exc}") from None


def _raw_name_length(info: zipfile.ZipInfo) -> int:
    """Length in bytes of the entry's name as stored (UTF-8 if flagged, else CP437)."""
    return len(info.orig_filename.encode("utf-8" if info.flag_bits & 0x800 else "cp437", errors="replace"))


def _check_entries(path: Path, infos: list[zipfile.ZipInfo], max_unpacked_bytes: int,
                   max_compression_ratio: float, what: str = "FMU") -> int:
    def fail(cause: str) -> FMUSafetyError:
        return _fail(path, cause, what)

    seen: set[str] = set()
    total = 0
    for info in infos:
        problem = _entry_problem(info)
        if problem:
            raise fail(problem)
        key = info.filename.rstrip("/")
        if key in seen:
            raise fail(f"entry '{info.filename}' appears twice")
        seen.add(key)
        total += info.file_size
        if total > max_unpacked_bytes:
            raise fail(f"unpacks to more than {max_unpacked_bytes} bytes (limit max_unpacked_bytes)")
        if info.file_size > RATIO_MIN_BYTES:
            ratio = info.file_size / max(info.compress_size, 1)
            if ratio > max_compression_ratio:
                raise fail(f"entry '{info.filename}' is compressed {ratio:.0f}:1 "
                                 f"(limit {max_compression_ratio:g}:1; a zip bomb?)")
    # Entries must occupy disjoint byte ranges: local header (>= 30 bytes + name) + data.
    spans = sorted((i.header_offset, i.header_offset + 30 + _raw_name_length(i) + i.compress_size, i.filename)
                   for i in infos)
    for (_, end, name), (start, _, nxt) in zip(spans, spans[1:]):
        if start < end:
            raise fail(f"entries '{name}' and '{nxt}' overlap in the archive (a zip bomb?)")
    return total


def check_no_dtd(data: bytes, path: str | Path, name: str = "modelDescription.xml") -> None:
    """Refuse an XML document that declares a DTD or an entity, decided by parsing it.

    An FMU's model description needs neither (FMI 2.0 and 3.0 define no DTD), and entities are
    how XML "billion laughs" bombs and external-file reads work. The document is parsed by
    expat, which reads the encoding from the byte-order mark or the XML declaration, so a
    UTF-16 (or UTF-32, ...) document is checked like a UTF-8 one; a byte search for
    ``<!DOCTYPE`` would miss it.

    Parameters
    ----------
    data : bytes
        The document as stored.
    path : str or Path
        The file to name in a message (the FMU or the XML file).
    name : str
        What the document is called in a message.

    Raises
    ------
    FMUSafetyError
        The document has a ``<!DOCTYPE ...>`` (with or without entities) or an ``<!ENTITY ...>``,
        or is not well-formed XML.
    """
    parser = expat.ParserCreate()

    def refuse(*_args) -> None:       # an exception raised in a handler ends Parse and propagates
        raise _fail(Path(path), f"{name} declares a DTD or XML entities (not allowed in an FMU)")

    parser.StartDoctypeDeclHandler = refuse
    parser.EntityDeclHandler = refuse
    try:
        parser.Parse(data, True)
    except expat.ExpatError as exc:
        raise _fail(Path(path), f"{name} is not well-formed XML: {exc}") from None


def _read_model_description(path: Path, zf: zipfile.ZipFile) -> ET.Element:
    """Root element and first-level children of modelDescription.xml (no entities allowed)."""
    try:
        data = zf.read("modelDescription.xml")
    except KeyError:
        raise _fail(path, "no modelDescription.xml at the archive root") from None
    except (zipfile.BadZipFile, OSError, EOFError, ValueError, NotImplementedError) as exc:
        raise _fail(path, f"modelDescription.xml cannot be read: {exc}") from None
    check_no_dtd(data, path)
    try:
        return ET.fromstring(data)
    except ET.ParseError as exc:
        raise _fail(path, f"modelDescription.xml is not well-formed XML: {exc}") from None


def _platform_dir(fmi_version: str) -> str:
    return fmpy.platform_tuple if fmi_version.startswith("3") else fmpy.platform


def check_fmu_archive(path: str | Path, *, max_unpacked_bytes: int = MAX_UNPACKED_BYTES,
                      interface_type: str = "auto", max_compression_ratio: float = MAX_COMPRESSION_RATIO,
                      require_binary: bool = True) -> ArchiveInfo:
    """Refuse an unsafe or unusable FMU before extraction (see the module docstring).

    Parameters
    ----------
    path : the ``.fmu`` file.
    max_unpacked_bytes : bound on the sum of the entries' uncompressed sizes (bytes).
    interface_type : ``"ME"``, ``"CS"`` or ``"auto"`` (ME when present, else CS — the
        rule of :class:`orchestrate.plant.adapter.Plant`); the binary is checked for this one.
    max_compression_ratio : bound on the compression ratio of entries above 1 MiB.
    require_binary : also require the shared library for this machine.

    Returns an :class:`ArchiveInfo` (callers that only need the check can ignore it);
    raises :class:`FMUSafetyError` with a one-line cause.
    """
    path = Path(path)
    if interface_type not in ("auto", "ME", "CS"):
        raise FMUSafetyError(f"{path}: interface type must be ME, CS or auto, got {interface_type!r}")
    if not path.is_file():
        raise FMUSafetyError(f"plant FMU not found: {path}")
    with open_zip_archive(path, lambda cause: _fail(path, cause)) as (zf, infos):
        if not infos:
            raise _fail(path, "the archive is empty")
        total = _check_entries(path, infos, max_unpacked_bytes, max_compression_ratio)
        root = _read_model_description(path, zf)
        names = {i.filename for i in infos}
        # platforms that really hold a file (not an empty folder or a zero-byte placeholder)
        holding = sorted({i.filename.split("/")[1] for i in infos if i.filename.startswith("binaries/")
                          and i.filename.count("/") >= 2 and not i.filename.endswith("/") and i.file_size > 0})

    tag = root.tag.rsplit("}", 1)[-1]
    if tag != "fmiModelDescription":
        raise _fail(path, f"modelDescription.xml has root element <{tag}>, not <fmiModelDescription>")
    version = root.get("fmiVersion")
    if version is None:
        raise _fail(path, "modelDescription.xml has no fmiVersion")
    if not (version == "2.0" or re.fullmatch(r"3\.\d+(\.\d+)?", version)):
        raise _fail(path, f"FMI version {version} is not supported (need 2.0 or 3.0)")

    identifiers: dict[str, str] = {}
    for short, element in _SUPPORTED_INTERFACES.items():
        node = root.find(element)
        if node is not None:
            ident = node.get("modelIdentifier")
            if not ident or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", ident):
                raise _fail(path, f"<{element}> has an invalid modelIdentifier {ident!r}")
            identifiers[short] = ident
    if not identifiers:
        raise _fail(path, "modelDescription.xml declares neither ModelExchange nor CoSimulation")
    if interface_type == "auto":
        chosen = "ME" if "ME" in identifiers else "CS"
    elif interface_type not in identifiers:
        raise _fail(path, f"no {_SUPPORTED_INTERFACES[interface_type]} interface (has "
                          f"{', '.join(_SUPPORTED_INTERFACES[k] for k in identifiers)})")
    else:
        chosen = interface_type

    binary = None
    if require_binary:
        binary = str(PurePosixPath("binaries", _platform_dir(version), identifiers[chosen] + fmpy.sharedLibraryExtension))
        if binary not in names:
            has = f"has binaries for: {', '.join(holding)}" if holding else "has no binaries"
            raise _fail(path, f"no binary for this machine: {binary} is missing ({has})")
    return ArchiveInfo(version, identifiers, chosen, binary, total)
