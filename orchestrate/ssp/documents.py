"""The archive's XML documents (SSP 1.0): ``SystemStructure.ssd`` of a loop and each component's
``.ssv``, and their check against the SSP 1.0 schemas fmpy ships (``fmpy/ssp/schema``), done before
anything is written (:func:`orchestrate.ssp.export.write_ssp`).
"""

from __future__ import annotations

from pathlib import Path

from orchestrate.ssp.loop import BASE_UNITS, Component, Loop, NS, OSP_ANNOTATION, SspExportError

__all__ = ["ssd_document", "ssv_document", "schema_dir", "validate_documents", "FMU_MIME"]

#: The MIME type of an FMU component in the ``.ssd``.
FMU_MIME = "application/x-fmu-sharedlibrary"


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def _num(x: float) -> str:
    return repr(float(x))


def _real(parent, prefix: str, unit: str | None, **attrs: str):
    from lxml import etree
    el = etree.SubElement(parent, _q(prefix, "Real"), **attrs)
    if unit:
        el.set("unit", unit)
    return el


def ssd_document(loop: Loop) -> bytes:
    """``SystemStructure.ssd`` of ``loop`` (SSP 1.0), UTF-8 bytes.

    Parameters
    ----------
    loop : Loop
        What to describe.

    Returns
    -------
    bytes
        The XML document.
    """
    from lxml import etree
    root = etree.Element(_q("ssd", "SystemStructureDescription"), nsmap=NS, version="1.0", name=loop.name)
    system = etree.SubElement(root, _q("ssd", "System"), name=loop.name, description=loop.description)
    elements = etree.SubElement(system, _q("ssd", "Elements"))
    for comp in loop.components:
        el = etree.SubElement(elements, _q("ssd", "Component"), name=comp.name, type=FMU_MIME, source=comp.source)
        conns = etree.SubElement(el, _q("ssd", "Connectors"))
        for c in comp.connectors:
            _real(etree.SubElement(conns, _q("ssd", "Connector"), name=c.name, kind=c.kind), "ssc", c.unit)
        bindings = etree.SubElement(el, _q("ssd", "ParameterBindings"))
        etree.SubElement(bindings, _q("ssd", "ParameterBinding"), source=comp.ssv)
    connections = etree.SubElement(system, _q("ssd", "Connections"))
    for c in loop.connections:
        etree.SubElement(connections, _q("ssd", "Connection"), startElement=c.start_element,
                         startConnector=c.start_connector, endElement=c.end_element, endConnector=c.end_connector)
    if loop.units:
        units = etree.SubElement(root, _q("ssd", "Units"))
        for name, dims in loop.units.items():
            u = etree.SubElement(units, _q("ssc", "Unit"), name=name)
            etree.SubElement(u, _q("ssc", "BaseUnit"), **{k: (str(int(v)) if k in BASE_UNITS else _num(v))
                                                           for k, v in dims.items()})
    exp = etree.SubElement(root, _q("ssd", "DefaultExperiment"), startTime=_num(loop.start_time),
                           stopTime=_num(loop.stop_time))
    ann = etree.SubElement(etree.SubElement(exp, _q("ssd", "Annotations")), _q("ssc", "Annotation"),
                           type=OSP_ANNOTATION)
    etree.SubElement(etree.SubElement(ann, _q("osp", "Algorithm")), _q("osp", "FixedStepAlgorithm"),
                     baseStepSize=_num(loop.step))
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def ssv_document(component: Component) -> bytes:
    """``resources/<component>.ssv``: the component's parameter values (SSP 1.0), UTF-8 bytes.

    Parameters
    ----------
    component : Component
        Whose values.

    Returns
    -------
    bytes
        The XML document.
    """
    from lxml import etree
    root = etree.Element(_q("ssv", "ParameterSet"), nsmap={"ssv": NS["ssv"], "ssc": NS["ssc"]}, version="1.0",
                         name=component.name)
    params = etree.SubElement(root, _q("ssv", "Parameters"))
    for name, (value, unit) in component.parameters.items():
        _real(etree.SubElement(params, _q("ssv", "Parameter"), name=name), "ssv", unit, value=_num(value))
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def schema_dir() -> Path:
    """The SSP 1.0 XML schemas that fmpy ships (``fmpy/ssp/schema``)."""
    import fmpy.ssp
    return Path(fmpy.ssp.__file__).resolve().parent / "schema"


def validate_documents(ssd: bytes, ssvs: dict[str, bytes]) -> None:
    """Check ``ssd`` against ``SystemStructureDescription.xsd`` and each ``.ssv`` against
    ``SystemStructureParameterValues.xsd`` (fmpy's copies of the SSP 1.0 schemas).

    Parameters
    ----------
    ssd : bytes
        The system structure description.
    ssvs : dict of str to bytes
        The parameter value files by their name in the archive.

    Raises
    ------
    SspExportError
        A document is not valid (the first schema error, with its line).
    """
    from lxml import etree
    docs = [("SystemStructure.ssd", ssd, "SystemStructureDescription.xsd")]
    docs += [(name, data, "SystemStructureParameterValues.xsd") for name, data in ssvs.items()]
    for name, data, xsd in docs:
        schema = etree.XMLSchema(etree.parse(str(schema_dir() / xsd)))
        tree = etree.fromstring(data)
        if not schema.validate(tree):
            err = schema.error_log.last_error
            raise SspExportError(f"{name} is not valid SSP 1.0 ({xsd}), line {err.line}: {err.message}")
