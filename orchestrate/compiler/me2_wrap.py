"""FMI 3.0 Model Exchange FMU -> FMI 2.0 Model Exchange FMU (the same model, FMI 2 calls).

:func:`wrap_me2` builds an FMI 2.0 ME FMU from an ME FMU written by
:func:`orchestrate.compiler.fmu_writer.write_me_fmu`, the way
:func:`~orchestrate.compiler.cosim_wrap.wrap_cosim` builds the FMI 2.0 CS one: the ME FMU's
patched CasADi C sources are recompiled with their FMI 3 functions prefixed (``wmr_me_``,
hidden) under a hand-written FMI 2.0 layer that calls them, package data in
``orchestrate/compiler/c/``: the functions common to CS and ME (``wmr_fmi2_common.h``) and the ME
ones (``me2_layer.c``; :func:`~orchestrate.compiler.cosim_wrap.write_layer_source` appends it to the
wrapper after a generated head of ``#define`` lines). So the equations and their compiled code are
those of the ME3 FMU: derivatives and outputs are bit-identical.

The layer is a thin translation; what it relies on from the patched FMI 3 wrapper:

* ``fmi2SetTime`` is ``fmi3SetTime``, which (patched in fmu_writer) drops the cached
  evaluation, and ``fmi2SetupExperiment(startTime)`` is ``fmi3EnterInitializationMode``
  (sets the time, same patch): a time-dependent right-hand side sees the FMI 2 time.
  Start values may be set between ``fmi2SetupExperiment`` and
  ``fmi2EnterInitializationMode`` (CasADi's ``fmi3EnterInitializationMode`` only sets
  the time).
* Events: ``numberOfEventIndicators`` is the ME3 FMU's number of ``<EventIndicator>``;
  ``fmi2GetEventIndicators``, ``fmi2EnterEventMode`` and ``fmi2NewDiscreteStates`` are the FMI 3
  functions (``c/wmr_events.h`` for a model with events: the whole event iteration runs in one
  ``fmi2NewDiscreteStates``, which then reports ``newDiscreteStatesNeeded = false``); no time
  events (``nextEventTimeDefined = false``), no reinit (``valuesOfContinuousStatesChanged = false``);
  ``fmi2CompletedIntegratorStep`` reports ``enterEventMode = terminateSimulation = false``.
* ``fmi2GetDirectionalDerivative`` is ``fmi3GetDirectionalDerivative`` (patched to the
  current time); ``providesDirectionalDerivative`` follows the ME3 FMU's flag.
* The state-vector functions check that the caller's length is the number of states
  (CasADi's ``fmi3GetContinuousStateDerivatives`` ignores it).
* FMU state get/set/serialize: ``fmi2Error`` (``canGetAndSetFMUstate="false"``).

``modelDescription.xml``: every variable of the ME3 FMU (name, value reference, unit,
description, start, ``der(x)`` with ``derivative`` = the state's 1-based index), and a
``<ModelStructure>`` whose ``dependencies`` follow the FMI 2.0 definition of the knowns:
inputs, continuous states and time for ``<Outputs>`` and ``<Derivatives>``; inputs,
``initial="exact"`` variables (states' and parameters' start values) and time for
``<InitialUnknowns>``. They are computed, as the ME3 FMU's, from the structural Jacobians
of the ME FMU's serialized CasADi model (``extra/org.casadi.fmi-ls-serialization/oracle.casadi``,
:mod:`.dependencies`), checked against the ME3 FMU's FMI 3 lists; without that file,
``dependencies`` are left out (the FMI 2 reading is then "depends on every known").
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from orchestrate.compiler.cosim_wrap import UnpackedME, build_from_me_fmu, fmi2_description, fmi2_source_head, write_layer_source
from orchestrate.compiler.dependencies import add_fmi2_unknown, fmi2_runtime_knowns, initial_knowns
from orchestrate.compiler.fmu_package import PLATFORM_FMI2, FMUBuildError

__all__ = ["wrap_me2", "FMUBuildError"]

_GENERATION_TOOL = "wmr-cosim me2_wrap (FMI 2.0 Model Exchange around the CasADi model)"

# --------------------------------------------------------------------------------------
# C code
# --------------------------------------------------------------------------------------


def _me2_sources(path: Path, wrap_text: str, *, token: str, directional: bool) -> list[Path]:
    head = fmi2_source_head(what="FMI 2.0 Model Exchange", token=token, fmi2_type="fmi2ModelExchange")
    head.append(f"#define WMR_DIRECTIONAL {int(directional)}")
    return write_layer_source(path, head, wrap_text, "me2_layer.c")


# --------------------------------------------------------------------------------------
# modelDescription.xml
# --------------------------------------------------------------------------------------


def _me2_description(me_root: ET.Element, deps: dict[int, set[int]] | None) -> ET.Element:
    src = ET.fromstring(ET.tostring(me_root))
    me = src.find("ModelExchange")
    fmi3_structure = src.find("ModelStructure")
    directional = me.get("providesDirectionalDerivatives", "false")
    interface = ET.Element("ModelExchange", {
        "modelIdentifier": me.get("modelIdentifier"),
        "completedIntegratorStepNotNeeded": "true",
        "canBeInstantiatedOnlyOncePerProcess": "false",
        "canNotUseMemoryManagementFunctions": "true",
        "canGetAndSetFMUstate": "false",
        "canSerializeFMUstate": "false",
        "providesDirectionalDerivative": directional,
    })
    experiment = src.find("DefaultExperiment")
    root, index = fmi2_description(src, interface, tool=_GENERATION_TOOL,
                                   experiment=None if experiment is None else dict(experiment.attrib))
    root.set("numberOfEventIndicators", str(len(fmi3_structure.findall("EventIndicator"))))

    variables = {int(v.get("valueReference")): v for v in src.find("ModelVariables")}
    runtime = fmi2_runtime_knowns(src)      # Outputs, Derivatives (FMI 2.0, 2.2.8)
    initial = initial_knowns(src)           # InitialUnknowns

    def unknown(section: ET.Element, vr: int, knowns: set[int]) -> None:
        add_fmi2_unknown(section, vr, index, deps, knowns)

    structure = ET.SubElement(root, "ModelStructure")
    outputs = [vr for vr, v in variables.items() if v.get("causality") == "output"]
    if outputs:
        section = ET.SubElement(structure, "Outputs")
        for vr in sorted(outputs, key=index.get):
            unknown(section, vr, runtime)
    derivatives = fmi3_structure.findall("ContinuousStateDerivative")
    if derivatives:  # none for a model of discrete variables only (a sampled controller)
        section = ET.SubElement(structure, "Derivatives")  # in the state order of the C code
        for element in derivatives:
            unknown(section, int(element.get("valueReference")), runtime)
    initial_unknowns = [int(e.get("valueReference")) for e in fmi3_structure.findall("InitialUnknown")]
    if initial_unknowns:
        section = ET.SubElement(structure, "InitialUnknowns")
        for vr in sorted(initial_unknowns, key=index.get):
            unknown(section, vr, initial)
    return root


# --------------------------------------------------------------------------------------
# Public function
# --------------------------------------------------------------------------------------


def wrap_me2(me_fmu: Path, out_path: Path, *, object_cache: Path | None = None) -> Path:
    """Write an FMI 2.0 Model Exchange FMU of ``me_fmu`` at ``out_path``; return ``out_path``.

    ``me_fmu`` must come from :func:`~orchestrate.compiler.fmu_writer.write_me_fmu` (its
    patched C sources are recompiled). The FMU has all the ME FMU's variables (with
    ``der(x)``), units, descriptions and directional derivatives. Built in a temporary
    directory, validated with fmpy, moved to ``out_path`` atomically
    (:func:`~orchestrate.compiler.cosim_wrap.build_from_me_fmu`, ``object_cache`` as there). Raises
    :class:`FMUBuildError` on failure.
    """

    def layer(path: Path, me: UnpackedME) -> list[Path]:
        directional = me.root.find("ModelExchange").get("providesDirectionalDerivatives") == "true"
        return _me2_sources(path, me.wrap_text, token=me.root.get("instantiationToken", ""), directional=directional)

    return build_from_me_fmu(me_fmu, out_path, kind="me2", platform=PLATFORM_FMI2, optimise="-O2",
                             layer=layer, description=lambda me, deps: _me2_description(me.root, deps),
                             object_cache=object_cache)
