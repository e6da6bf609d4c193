"""Read an SSP 1.0 archive (System Structure and Parameterization): its ``SystemStructure.ssd``, the
parameter sets (``.ssv``) it binds and the FMUs it names, checked before anything is extracted.

    ssd = read_ssp("LOOP.ssp")          # SystemDescription, or SspError with one line

What is read (SSP 1.0, the schemas ``http://ssp-standard.org/SSP1/...``):

* one ``<ssd:System>`` whose ``<ssd:Elements>`` are FMU components
  (``type="application/x-fmu-sharedlibrary"``, ``source`` an FMU inside the archive); a nested
  system, a ``<ssd:SignalDictionary>`` or a ``<ssd:ParameterMapping>`` is refused;
* the ``<ssd:Connectors>`` of the system and of each component (``kind`` input, output, parameter,
  calculatedParameter; the unit of an ``<ssc:Real unit=...>``);
* the ``<ssd:Connections>`` (no ``startElement``/``endElement``: a connector of the system); a
  connection with a ``<ssc:LinearTransformation>`` or ``<ssc:UnitConversion>`` is refused;
* ``<ssd:ParameterBindings>`` of the system and of each component, inline
  (``<ssd:ParameterValues>``) or as an ``.ssv`` file inside the archive, numbers only (Real,
  Integer, Boolean); at the system the names are ``component.variable``;
* ``<ssd:DefaultExperiment startTime stopTime>``.

The XML is parsed by ``defusedxml`` (no DTD, no entities); the archive's entries are checked as an
FMU's are (:func:`orchestrate.plant.safety.check_archive_entries`: no absolute or ``..`` names, no
links, bounded sizes), and a ``source`` must name a regular entry of the archive.
"""

from __future__ import annotations

import contextlib
import math
import zipfile
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from typing import Iterator, Mapping
from xml.etree.ElementTree import Element

from defusedxml import DefusedXmlException
from defusedxml.ElementTree import ParseError, fromstring

from orchestrate.errors import WmrCosimError
from orchestrate.plant.safety import FMUSafetyError, check_archive_entries, open_zip_archive

__all__ = ["SspError", "Connector", "Component", "Connection", "SystemDescription", "read_ssp", "ssd_root",
           "SSD_NAME", "member_path"]

SSD = "{http://ssp-standard.org/SSP1/SystemStructureDescription}"
SSC = "{http://ssp-standard.org/SSP1/SystemStructureCommon}"
SSV = "{http://ssp-standard.org/SSP1/SystemStructureParameterValues}"
#: The system structure's entry in the archive (SSP 1.0, 5.1).
SSD_NAME = "SystemStructure.ssd"
#: Largest ``.ssd`` or ``.ssv`` read (bytes): a system description is a few kB.
MAX_XML_BYTES = 16 * 2**20
FMU_TYPE = "application/x-fmu-sharedlibrary"
CONNECTOR_KINDS = ("input", "output", "parameter", "calculatedParameter", "inout")


class SspError(WmrCosimError, ValueError):
    """An SSP that cannot be run: unreadable, malformed, or naming what it does not hold."""


@dataclass(frozen=True)
class Connector:
    """One connector of the system or of a component: ``unit`` None when the SSD gives none."""

    name: str
    kind: str
    unit: str | None = None


@dataclass(frozen=True)
class Component:
    """One FMU of the system: ``source`` its entry in the archive, ``parameters`` its bound values."""

    name: str
    source: str
    connectors: tuple[Connector, ...]
    parameters: Mapping[str, float] = field(default_factory=dict)

    def connector(self, name: str) -> Connector | None:
        """The connector called ``name``, None if the component declares none."""
        return next((c for c in self.connectors if c.name == name), None)


@dataclass(frozen=True)
class Connection:
    """``start -> end``; an element None is the system itself."""

    start_element: str | None
    start_connector: str
    end_element: str | None
    end_connector: str

    @property
    def start(self) -> str:
        return f"{self.start_element}.{self.start_connector}" if self.start_element else self.start_connector

    @property
    def end(self) -> str:
        return f"{self.end_element}.{self.end_connector}" if self.end_element else self.end_connector


@dataclass(frozen=True)
class SystemDescription:
    """What ``SystemStructure.ssd`` of one archive describes."""

    path: Path
    name: str
    components: tuple[Component, ...]
    connectors: tuple[Connector, ...]
    connections: tuple[Connection, ...]
    start_time: float | None = None
    stop_time: float | None = None


def member_path(source: str) -> str | None:
    """The archive entry a component's ``source`` names (relative, ``/``-separated, inside the
    archive), None when it names something outside it (an absolute path, a URI, ``..``)."""
    if not source or "\\" in source or ":" in source or "\x00" in source:
        return None
    parts = PurePosixPath(source).parts
    if source.startswith("/") or ".." in parts or not parts:
        return None
    return "/".join(p for p in parts if p != ".")


def _fail(path: Path, cause: str) -> SspError:
    return SspError(f"{path}: {cause}")


def _local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1]


def _parse(path: Path, zf: zipfile.ZipFile, name: str) -> Element:
    info = zf.getinfo(name)
    if info.file_size > MAX_XML_BYTES:
        raise _fail(path, f"{name} is {info.file_size} bytes (at most {MAX_XML_BYTES} are read)")
    data = zf.read(info)
    try:
        return fromstring(data, forbid_dtd=True)
    except DefusedXmlException as exc:
        raise _fail(path, f"malformed {name}: it declares a DTD or entities ({type(exc).__name__})") from None
    except ParseError as exc:
        raise _fail(path, f"malformed {name}: {exc}") from None


def _number(path: Path, where: str, text: str | None) -> float:
    try:
        value = float(text) if text is not None else math.nan
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise _fail(path, f"malformed {where}: {text!r} is not a finite number")
    return value


def _connectors(path: Path, node: Element, where: str) -> tuple[Connector, ...]:
    out: list[Connector] = []
    box = node.find(f"{SSD}Connectors")
    for c in (box if box is not None else ()):
        if c.tag != f"{SSD}Connector":
            continue
        name, kind = c.get("name"), c.get("kind")
        if not name or kind not in CONNECTOR_KINDS:
            raise _fail(path, f"malformed {SSD_NAME}: a connector of {where} has name {name!r} and kind {kind!r} "
                              f"(kind is one of {', '.join(CONNECTOR_KINDS)})")
        if any(o.name == name for o in out):
            raise _fail(path, f"malformed {SSD_NAME}: {where} declares connector '{name}' twice")
        real = c.find(f"{SSC}Real")
        out.append(Connector(name, kind, real.get("unit") if real is not None else None))
    return tuple(out)


def _parameter_set(path: Path, root: Element, where: str) -> dict[str, float]:
    """``{name: value}`` of one ``<ssv:ParameterSet>`` (numbers only)."""
    if root.tag != f"{SSV}ParameterSet":
        raise _fail(path, f"malformed {where}: root element <{_local(root.tag)}>, not <ssv:ParameterSet>")
    values: dict[str, float] = {}
    box = root.find(f"{SSV}Parameters")
    for p in (box if box is not None else ()):
        name = p.get("name")
        if p.tag != f"{SSV}Parameter" or not name:
            raise _fail(path, f"malformed {where}: a parameter without a name")
        typed = list(p)
        kind = _local(typed[0].tag) if typed else None
        if kind in ("Real", "Integer"):
            values[name] = _number(path, f"{where} (parameter '{name}')", typed[0].get("value"))
        elif kind == "Boolean":
            text = typed[0].get("value")
            if text not in ("true", "false", "1", "0"):
                raise _fail(path, f"malformed {where}: parameter '{name}' has Boolean value {text!r}")
            values[name] = 1.0 if text in ("true", "1") else 0.0
        else:
            raise _fail(path, f"{where}: parameter '{name}' is of type {kind}: only Real, Integer and Boolean "
                              f"values are bound")
    return values


def _bindings(path: Path, zf: zipfile.ZipFile, node: Element, where: str, names: set[str]) -> dict[str, float]:
    """The values the ``<ssd:ParameterBindings>`` of ``node`` bind, under the names they bind them to."""
    values: dict[str, float] = {}
    box = node.find(f"{SSD}ParameterBindings")
    for b in (box if box is not None else ()):
        if b.tag != f"{SSD}ParameterBinding":
            continue
        if b.find(f"{SSD}ParameterMapping") is not None:
            raise _fail(path, f"{where}: parameter mappings (ssm) are not supported; bind the names as they are")
        source, prefix = b.get("source"), b.get("prefix", "")
        if source is not None:
            member = member_path(source)
            if member is None or member not in names:
                raise _fail(path, f"{where} binds parameter set '{source}', which is not in the archive")
            root = _parse(path, zf, member)
            found = _parameter_set(path, root, member)
        else:
            inline = b.find(f"{SSD}ParameterValues")
            sets = list(inline) if inline is not None else []
            if len(sets) != 1:
                raise _fail(path, f"malformed {SSD_NAME}: a parameter binding of {where} has neither a source nor "
                                  f"one inline parameter set")
            found = _parameter_set(path, sets[0], f"{SSD_NAME} ({where})")
        values |= {prefix + k: v for k, v in found.items()}
    return values


def read_ssp(path: str | Path) -> SystemDescription:
    """The system an SSP archive describes, checked (see the module docstring).

    Parameters
    ----------
    path : the ``.ssp`` file.

    Returns
    -------
    SystemDescription
        Components (with their bound parameter values), connectors, connections, default experiment.

    Raises
    ------
    SspError
        One line naming the file and the cause: not a zip archive, unsafe entries, no or a malformed
        ``SystemStructure.ssd``, a component whose FMU is not in the archive, a connection naming an
        element or connector the SSD does not declare.
    """
    path = Path(path)
    with _archive(path) as (zf, names):
        return _describe(path, zf, _parse(path, zf, SSD_NAME), names)


def ssd_root(path: str | Path) -> Element:
    """The root element of an archive's ``SystemStructure.ssd``, parsed as :func:`read_ssp` parses it
    (entries checked, no DTD or entities, bounded size) but not interpreted.

    Parameters
    ----------
    path : the ``.ssp`` file.

    Returns
    -------
    xml.etree.ElementTree.Element

    Raises
    ------
    SspError
        Not a zip archive, unsafe entries, no or a malformed ``SystemStructure.ssd``.
    """
    path = Path(path)
    with _archive(path) as (zf, _):
        return _parse(path, zf, SSD_NAME)


@contextlib.contextmanager
def _archive(path: Path) -> Iterator[tuple[zipfile.ZipFile, set[str]]]:
    """The open archive and its file entries' names, its entries checked and ``SystemStructure.ssd``
    among them (SspError otherwise)."""
    if not path.is_file():
        raise SspError(f"SSP not found: {path}")
    with open_zip_archive(path, lambda cause: _fail(path, cause), "not an SSP (not a zip archive)") as (zf, infos):
        try:
            check_archive_entries(path, infos, what="SSP")
        except FMUSafetyError as exc:
            raise SspError(str(exc)) from None
        names = {i.filename for i in infos if not i.is_dir()}
        if SSD_NAME not in names:
            raise _fail(path, f"not an SSP: no {SSD_NAME} at the root of the archive")
        yield zf, names




def _describe(path: Path, zf: zipfile.ZipFile, root: Element, names: set[str]) -> SystemDescription:
    if root.tag != f"{SSD}SystemStructureDescription":
        raise _fail(path, f"malformed {SSD_NAME}: root element <{_local(root.tag)}>, not "
                          f"<ssd:SystemStructureDescription> of SSP 1.0")
    systems = root.findall(f"{SSD}System")
    if len(systems) != 1:
        raise _fail(path, f"malformed {SSD_NAME}: {len(systems)} <ssd:System> elements (one is needed)")
    system = systems[0]
    if system.find(f"{SSD}SignalDictionaries") is not None:
        raise _fail(path, "signal dictionaries are not supported: connect the components directly")
    components: list[Component] = []
    elements = system.find(f"{SSD}Elements")
    for e in (elements if elements is not None else ()):
        name = e.get("name")
        if _local(e.tag) == "System":
            raise _fail(path, f"nested system '{name}' is not supported: one flat system of FMUs")
        if e.tag != f"{SSD}Component":
            raise _fail(path, f"element <{_local(e.tag)}> '{name}' is not supported (FMU components only)")
        if not name or "." in name:
            raise _fail(path, f"malformed {SSD_NAME}: component name {name!r} (non-empty, without '.')")
        if any(c.name == name for c in components):
            raise _fail(path, f"malformed {SSD_NAME}: two components are called '{name}'")
        kind = e.get("type", FMU_TYPE)
        if kind != FMU_TYPE:
            raise _fail(path, f"component '{name}' is of type {kind}: only FMUs ({FMU_TYPE}) are supported")
        source = e.get("source") or ""
        member = member_path(source)
        if member is None or member not in names:
            raise _fail(path, f"component '{name}' references FMU '{source}', which is not in the archive")
        params = _bindings(path, zf, e, f"component '{name}'", names)
        components.append(Component(name, member, _connectors(path, e, f"component '{name}'"), params))
    if not components:
        raise _fail(path, f"malformed {SSD_NAME}: the system has no components")
    by_name = {c.name: c for c in components}
    for name, value in _bindings(path, zf, system, "the system", names).items():
        comp, _, var = name.partition(".")
        if comp not in by_name or not var:
            raise _fail(path, f"the system binds parameter '{name}', which names no component (component.variable)")
        c = by_name[comp]
        by_name[comp] = Component(c.name, c.source, c.connectors, dict(c.parameters) | {var: value})
    components = [by_name[c.name] for c in components]
    sys_connectors = _connectors(path, system, "the system")
    connections = _connections(path, system, by_name, {c.name: c for c in sys_connectors})
    start = stop = None
    exp = root.find(f"{SSD}DefaultExperiment")
    if exp is not None:
        start = _number(path, "DefaultExperiment startTime", exp.get("startTime")) if exp.get("startTime") else None
        stop = _number(path, "DefaultExperiment stopTime", exp.get("stopTime")) if exp.get("stopTime") else None
    return SystemDescription(path, root.get("name") or system.get("name") or path.stem, tuple(components),
                             sys_connectors, connections, start, stop)


def _connections(path: Path, system: Element, comps: Mapping[str, Component],
                 sys_connectors: Mapping[str, Connector]) -> tuple[Connection, ...]:
    out: list[Connection] = []
    box = system.find(f"{SSD}Connections")
    for c in (box if box is not None else ()):
        if c.tag != f"{SSD}Connection":
            continue
        conn = Connection(c.get("startElement"), c.get("startConnector") or "", c.get("endElement"),
                          c.get("endConnector") or "")
        for k in c:             # a transformation or unit conversion: the values would not be what they seem
            if _local(k.tag) not in ("ConnectionGeometry", "Annotations"):
                raise _fail(path, f"connection {conn.start} -> {conn.end} has a <{_local(k.tag)}>: only direct "
                                  f"connections (no transformations or unit conversions)")
        for element, connector, side in ((conn.start_element, conn.start_connector, "starts"),
                                         (conn.end_element, conn.end_connector, "ends")):
            if not connector:
                raise _fail(path, f"malformed {SSD_NAME}: a connection without its {side[:-1]} connector")
            if element is None:
                if connector not in sys_connectors:
                    raise _fail(path, f"connection {conn.start} -> {conn.end} {side} at '{connector}', which is no "
                                      f"connector of the system")
            elif element not in comps:
                raise _fail(path, f"connection {conn.start} -> {conn.end} {side} at element '{element}', which the "
                                  f"system does not have")
            elif comps[element].connector(connector) is None:
                raise _fail(path, f"connection {conn.start} -> {conn.end} {side} at '{element}.{connector}', an "
                                  f"unknown variable: component '{element}' declares no such connector")
        if conn.start_element is None and conn.end_element is None:
            raise _fail(path, f"connection {conn.start} -> {conn.end} joins two connectors of the system")
        out.append(conn)
    return tuple(out)
