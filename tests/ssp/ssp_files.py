"""SSP 1.0 archives written by the tests (the SSD text by hand, from the standard's schema, so that the
reader is not checked against a writer of the project's own)."""

from __future__ import annotations

import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from xml.sax.saxutils import quoteattr

NS = ('xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
      'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
      'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"')


@dataclass
class Comp:
    """One FMU component: ``connectors`` as ``(name, kind, unit or None)``."""

    name: str
    fmu: Path
    connectors: list[tuple[str, str, str | None]]
    entry: str | None = None          # the source attribute (default resources/<fmu name>)
    params: dict[str, float] = field(default_factory=dict)   # bound inline at the component


def _connector(name: str, kind: str, unit: str | None) -> str:
    real = f'<ssc:Real unit={quoteattr(unit)}/>' if unit else "<ssc:Real/>"
    return f'<ssd:Connector name={quoteattr(name)} kind="{kind}">{real}</ssd:Connector>'


def _parameter_set(values: dict[str, float]) -> str:
    rows = "".join(f'<ssv:Parameter name={quoteattr(k)}><ssv:Real value="{v!r}"/></ssv:Parameter>'
                   for k, v in values.items())
    return (f'<ssv:ParameterSet version="1.0" name="parameters" {NS}><ssv:Parameters>{rows}</ssv:Parameters>'
            f'</ssv:ParameterSet>')


def ssd_text(comps: list[Comp], connections: list[tuple[str, str, str, str]], *, ssv: str | None = None,
             system_connectors: list[tuple[str, str, str | None]] = (), stop_time: float | None = None) -> str:
    """``SystemStructure.ssd``: ``connections`` as ``(startElement, startConnector, endElement, endConnector)``
    (an empty element: the system); ``ssv`` an ``.ssv`` entry bound at the system."""
    elements = []
    for c in comps:
        binding = (f"<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>{_parameter_set(c.params)}"
                   f"</ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>" if c.params else "")
        elements.append(f'<ssd:Component name={quoteattr(c.name)} type="application/x-fmu-sharedlibrary" '
                        f'source={quoteattr(c.entry or "resources/" + c.fmu.name)}><ssd:Connectors>'
                        + "".join(_connector(*k) for k in c.connectors) + f"</ssd:Connectors>{binding}</ssd:Component>")
    conns = "".join(f'<ssd:Connection {"startElement=" + quoteattr(a) + " " if a else ""}startConnector={quoteattr(b)} '
                    f'{"endElement=" + quoteattr(c) + " " if c else ""}endConnector={quoteattr(d)}/>'
                    for a, b, c, d in connections)
    sysconn = ("<ssd:Connectors>" + "".join(_connector(*k) for k in system_connectors) + "</ssd:Connectors>"
               if system_connectors else "")
    bind = f'<ssd:ParameterBindings><ssd:ParameterBinding source="{ssv}"/></ssd:ParameterBindings>' if ssv else ""
    exp = f'<ssd:DefaultExperiment startTime="0" stopTime="{stop_time!r}"/>' if stop_time is not None else ""
    return (f'<?xml version="1.0" encoding="UTF-8"?>\n<ssd:SystemStructureDescription {NS} version="1.0" name="test">'
            f'<ssd:System name="system">{sysconn}{bind}<ssd:Elements>{"".join(elements)}</ssd:Elements>'
            f'<ssd:Connections>{conns}</ssd:Connections></ssd:System>{exp}</ssd:SystemStructureDescription>')


def write_ssp(path: Path, comps: list[Comp], connections: list[tuple[str, str, str, str]], *,
              parameters: dict[str, float] | None = None, ssd: str | None = None, stop_time: float | None = None,
              system_connectors: list[tuple[str, str, str | None]] = (), skip_fmus: tuple[str, ...] = (),
              extra: dict[str, bytes] | None = None) -> Path:
    """An ``.ssp`` holding the components' FMUs under ``resources/`` (not those named in ``skip_fmus``),
    ``parameters`` (``component.variable``) as ``resources/parameters.ssv`` bound at the system, and the
    SSD (``ssd`` replaces the generated text); ``extra`` adds entries as given."""
    ssv = "resources/parameters.ssv" if parameters else None
    text = ssd if ssd is not None else ssd_text(comps, connections, ssv=ssv, stop_time=stop_time,
                                                system_connectors=system_connectors)
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("SystemStructure.ssd", text)
        written: set[str] = set()
        for c in comps:
            entry = c.entry or "resources/" + c.fmu.name
            if c.name not in skip_fmus and entry.startswith("resources/") and entry not in written | set(extra or ()):
                zf.write(c.fmu, entry)          # components that share an FMU share its entry
                written.add(entry)
        if parameters:
            zf.writestr(ssv, _parameter_set(parameters))
        for name, data in (extra or {}).items():
            zf.writestr(name, data)
    return path
