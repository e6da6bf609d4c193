"""FMI 3.0 Model Exchange FMU -> FMI 3.0 or 2.0 Co-Simulation FMU with an error-controlled integrator.

:func:`wrap_cosim` builds a Co-Simulation FMU from an ME FMU written by
:func:`orchestrate.compiler.fmu_writer.write_me_fmu`: it recompiles the ME FMU's
(patched) CasADi C sources together with a small hand-written Co-Simulation
layer, so the CS FMU is self-contained and exposes exactly the ME FMU's
variables (same names, value references, units, descriptions, start values).

Why not fmu-manipulation-toolbox 2.0's ``FMUContainer`` (tried, FMI 2 and 3): it
does run an ME FMU inside a CS container, but its integrator is chosen by an
extra Int32 *input* ``container.solver`` (0 = forward Euler, the default; 1 = RK4),
read once in ``ExitInitializationMode``, so an importer that does not know to set
it silently gets Euler; the internal step is fixed in ``resources/container.txt``
(its ``container.ts_multiplier`` input does not change the ME integration). It
also drops every unit, replaces the model's description, renames auto-exposed
parameters ``<fmu>.<name>``, lists exact outputs as InitialUnknowns (fmpy
validation fails), prints ``[ERROR] Solver configure....`` at each
instantiation, and for a communication step that is not a multiple of its
internal step integrates only whole internal steps (outputs lag behind the
reported ``lastSuccessfulTime``). Why not fmpy's ``fmpy.cswrapper`` (CVode over an
ME FMU): it is a Python-side wrapper that needs fmpy and its SUNDIALS libraries at
run time, not a self-contained FMU another importer can load.

Semantics of ``doStep(t, H)`` (``c/wmr_dopri5.h``): the inputs (and tunable parameters) set
before the call are held constant over the step; the states are advanced by the explicit
Dormand--Prince 5(4) pair (7 stages, first same as last, the 5th-order solution propagated) with
the step-size control of Hairer, Norsett & Wanner's DOPRI5 (PI control, ratio in [0.2, 10], safety
0.9, their initial-step heuristic). The local error estimate is held below 1 in the largest over
the states of ``|err_i| / (rtol |nominal_i| + rtol max(|x_i|, |x_new_i|))``: a maximum rather than
an RMS norm so that no state's error hides behind the others', ``atol = rtol * nominal`` as the FMI
standard suggests and fmpy's CVode does. ``rtol`` is the tolerance passed at initialization
(``fmi3EnterInitializationMode`` / ``fmi2SetupExperiment`` with ``toleranceDefined``), else the
FMU's ``DefaultExperiment`` tolerance (:data:`~.fmu_writer.DEFAULT_TOLERANCE`, compiled in as
``WMR_CS_TOLERANCE``). The proposed step carries over between ``doStep`` calls; the last step of a
call ends exactly at ``t + H``. More than 100000 steps in one call, a step below the time's
resolution or non-finite derivatives at an accepted point return ``fmi3Error``/``fmi2Error`` with a
message to the importer's logger; with ``loggingOn`` each call logs its step counts.

Why an explicit pair: the models are non-stiff or mildly stiff (the motor plants' armature, 0.93 ms),
where an explicit method needs no Jacobian or linear solve and is cheaper per step than BDF; on a
stiff model the error control keeps the step near the stability limit (rejecting unstable
steps), so a large communication step costs steps, never accuracy or a blow-up. DP5 over the older
4(5) pairs (Fehlberg, Cash--Karp): smaller error constants and first-same-as-last; over DOP853:
6 rather than 12 evaluations per step, which matters at the stability limit, where the step, not
the order, sets the cost.

Events (a model with :class:`~orchestrate.compiler.ode.Events`, ``c/wmr_dopri5_events.h``): the event
iteration runs at the start of ``doStep`` (inputs and parameters set since the last step); each
step is taken with the modes and discrete values held and accepted by the error control; when an
event is due at its end (some mode or discrete value disagrees with its update), the first such
time is bracketed by bisection to 1e-12 of the step, each trial point a fresh Dormand--Prince step
from the step's start with the same held values; the state is advanced to the bracket's right
end, the event iteration runs and the integration restarts there (at most 1000 events per
``doStep``: chattering is an error). State events are looked for with the time events masked: a
``sample()`` instant inside a ``doStep`` ends a step of its own and fires there; one at a communication
point (within the snap ``min(1e-8 (|T| + H), 0.01 H)``, or due there by the model's slack) fires at
the start of the next ``doStep``, with the inputs set for it. The FMI 3 CS FMU has ``hasEventMode="false"``: the importer
never sees the events.

``<ModelStructure>``: ``dependencies`` are computed from the ME FMU's serialized CasADi
model (:mod:`.dependencies`) by the Co-Simulation reading of the knowns at a communication
point: time, inputs and (FMI 3) parameters -- not the states, which are not exposed as
such (no derivatives, no directional derivatives), so an output's list is its direct
feedthrough; InitialUnknowns depend on the time, inputs and ``initial="exact"`` start values.

The C layer is package data in ``orchestrate/compiler/c/`` (:data:`LAYERS`): ``cs3_layer.c`` /
``cs2_layer.c`` with the integrator of ``wmr_dopri5.h`` and its per-instance state
``wmr_cs_memory.h``; the FMU's C file is a generated head of ``#define`` lines
(``WMR_FMU_BUILD``, the token, the default tolerance), the patched CasADi wrapper with a few of its
functions renamed and the integrator's state added to its instance (:data:`_CS_PATCHES`) and the
layer (:func:`write_layer_source`), compiled with ``-Wall`` and shipped in ``sources/`` with the
layer's headers. The FMI 2 functions that are not Co-Simulation specific (``wmr_fmi2_common.h``),
the FMI 2 ``modelDescription.xml`` skeleton (:func:`fmi2_description`) and the build itself
(:func:`build_from_me_fmu`: unpack the ME FMU, write the C file, compile, write the description, zip)
are shared with :mod:`.me2_wrap` (FMI 2.0 Model Exchange); each wrapper supplies only its C layer
and its ``modelDescription.xml``.
"""

from __future__ import annotations

import tempfile
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

from orchestrate.checks import is_number
from orchestrate.compiler.dependencies import (
    ORACLE,
    DependencyError,
    add_fmi2_unknown,
    fmi2_runtime_knowns,
    initial_knowns,
    me_fmu_dependencies,
    set_fmi3_dependencies,
)
from orchestrate.compiler.casadi_patches import PATCH_MARKER
from orchestrate.compiler.fmu_package import (
    PLATFORM_FMI2,
    PLATFORM_FMI3,
    FMUBuildError,
    atomic_write_fmu,
    compile_shared_library,
    fmi_headers_dir,
)
from orchestrate.compiler.fmu_defaults import checked_tolerance
from orchestrate.compiler.fmu_writer import DEFAULT_TOLERANCE
from orchestrate.native_build import read_c_source

__all__ = ["wrap_cosim", "experiment_tolerance", "FMUBuildError", "LAYERS", "EVENT_HEADERS",
           # shared with me2_wrap (FMI 2.0 Model Exchange)
           "fmi2_source_head", "write_layer_source", "fmi2_description", "unpack_me_fmu", "UnpackedME", "write_xml",
           "build_from_me_fmu"]

_C_PACKAGE = "orchestrate.compiler"  # its c/ folder holds the layers

_GENERATION_TOOL = "wmr-cosim cosim_wrap (error-controlled Dormand-Prince 5(4) around the CasADi model)"


def experiment_tolerance(root: ET.Element) -> float | None:
    """The ``tolerance`` of a model description's ``<DefaultExperiment>`` (FMI 2 or 3), or None.

    Parameters
    ----------
    root : Element
        ``<fmiModelDescription>``.

    Returns
    -------
    float or None
        The tolerance, None if there is no such attribute.

    Raises
    ------
    FMUBuildError
        The attribute is there but not a positive finite number.
    """
    experiment = root.find("DefaultExperiment")
    text = None if experiment is None else experiment.get("tolerance")
    return None if text is None else checked_tolerance(text, root.get("modelName"), attribute=True)


# --------------------------------------------------------------------------------------
# C code
# --------------------------------------------------------------------------------------

#: The hand-written C layers (package data, ``orchestrate/compiler/c/``) and the headers each one
#: includes: ``wmr_dopri5.h`` (the error-controlled Dormand-Prince 5(4) over the FMI 3 ME functions)
#: with ``wmr_cs_memory.h`` (its state, a field of CasADi's instance) and ``wmr_fmi2_common.h`` (the
#: FMI 2.0 functions common to CS and ME, shared with :mod:`.me2_wrap`). Without ``WMR_FMU_BUILD``
#: they include ``wmr_standalone.h`` (placeholders), so each file is valid C on its own.
LAYERS: dict[str, tuple[str, ...]] = {
    "cs3_layer.c": ("wmr_dopri5.h", "wmr_cs_memory.h"),
    "cs2_layer.c": ("wmr_dopri5.h", "wmr_cs_memory.h", "wmr_fmi2_common.h"),
    "me2_layer.c": ("wmr_fmi2_common.h",),
}

# The CasADi wrapper's Co-Simulation stubs ("Not implemented") are renamed out of the way (FMI 3).
_FMI3_STUBS = (
    ("FMI3_Export fmi3Instance fmi3InstantiateCoSimulation(", "static fmi3Instance wmr_unused_InstantiateCoSimulation("),
    ("FMI3_Export fmi3Status fmi3EnterStepMode(", "static fmi3Status wmr_unused_EnterStepMode("),
    ("FMI3_Export fmi3Status fmi3DoStep(", "static fmi3Status wmr_unused_DoStep("),
)

_INSTANCE = "typedef struct {\n  // Name of instance\n"
#: Both CS builds: CasADi's instantiation, reset and initialization renamed (``c/wmr_dopri5.h`` defines
#: the FMI functions, which call them and keep the integrator's state), and that state
#: (``c/wmr_cs_memory.h``) added to CasADi's instance struct, so each instance has its own.
_CS_PATCHES = (
    ("FMI3_Export fmi3Instance fmi3InstantiateModelExchange(", "static fmi3Instance wmr_casadi_InstantiateModelExchange("),
    ("FMI3_Export fmi3Status fmi3Reset(", "static fmi3Status wmr_casadi_Reset("),
    ("FMI3_Export fmi3Status fmi3EnterInitializationMode(", "static fmi3Status wmr_casadi_EnterInitializationMode("),
    (_INSTANCE, '#include "wmr_cs_memory.h" /* wmr-cosim cosim_wrap: the integrator\'s state */\n' + _INSTANCE),
    ("} casadi_fmi_memory;", "  wmr_cs_memory wmr_cs;  /* wmr-cosim cosim_wrap: the integrator's state */\n} casadi_fmi_memory;"),
)


def _c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def fmi2_source_head(*, what: str, token: str, fmi2_type: str) -> list[str]:
    """First lines of an FMI 2 layer's C file: the FMI 3 ME functions get a prefix (and, compiled with
    ``-fvisibility=hidden`` like every source, are not exported); ``wmr_fmi2_common.h`` calls them."""
    return [f"/* wmr-cosim: {what} */", "#define WMR_FMU_BUILD 1", f"#define WMR_TOKEN {_c_string(token)}",
            f"#define WMR_FMI2_TYPE {fmi2_type}", "#define FMI3_FUNCTION_PREFIX wmr_me_"]


#: Included by ``wmr_dopri5.h`` when the model has events (``WMR_EVENTS`` in the wrapper, from
#: fmu_writer): the events located inside the steps, shipped only with such models.
EVENT_HEADERS: tuple[str, ...] = ("wmr_dopri5_events.h",)


def write_layer_source(path: Path, head: list[str], wrap_text: str, layer: str) -> list[Path]:
    """Write an FMU's C file: the generated ``head``, CasADi's patched wrapper and a C layer.

    Parameters
    ----------
    path : Path
        The C file to write; the headers the layer includes are written beside it.
    head : list[str]
        The generated head: ``#define WMR_FMU_BUILD 1`` and the model's values (``WMR_TOKEN``,
        ``WMR_CS_TOLERANCE``, ...), the lines the layers read in place of ``wmr_standalone.h``.
    wrap_text : str
        The patched CasADi FMI 3 wrapper (it defines ``N_X``).
    layer : str
        A key of :data:`LAYERS`, e.g. ``"cs3_layer.c"``.

    Returns
    -------
    list[Path]
        ``path`` and the headers beside it: the C sources the FMU compiles and ships.
    """
    path.write_text("\n".join(head) + "\n" + wrap_text + read_c_source(_C_PACKAGE, layer))
    names = LAYERS[layer]
    if "wmr_dopri5.h" in names and "\n#define WMR_EVENTS 1\n" in wrap_text:
        names = (*names, *EVENT_HEADERS)
    headers = [path.parent / name for name in names]
    for header in headers:
        header.write_text(read_c_source(_C_PACKAGE, header.name))
    return [path, *headers]


def _patched(wrap_text: str, patches: tuple[tuple[str, str], ...], model: str) -> str:
    for anchor, replacement in patches:
        if wrap_text.count(anchor) != 1:
            raise FMUBuildError(f"{model}: cannot find CasADi's {anchor.split('(')[0].strip()!r} in its wrapper")
        wrap_text = wrap_text.replace(anchor, replacement)
    return wrap_text


def _cs_sources(path: Path, wrap_text: str, *, fmi_version: int, tolerance: float, token: str,
                model: str) -> list[Path]:
    what = f"FMI {fmi_version}.0 Co-Simulation, Dormand-Prince 5(4), default tolerance {tolerance!r}"
    wrap_text = _patched(wrap_text, _CS_PATCHES, model)
    if fmi_version == 3:
        wrap_text = _patched(wrap_text, tuple((a, "__attribute__((unused)) " + r) for a, r in _FMI3_STUBS), model)
        head = [f"/* wmr-cosim cosim_wrap: {what} */", "#define WMR_FMU_BUILD 1",
                f"#define WMR_CS_TOLERANCE {tolerance!r}", f"#define WMR_TOKEN {_c_string(token)}",
                "#include <string.h>"]
        return write_layer_source(path, head, wrap_text, "cs3_layer.c")
    # FMI 2: the FMI 3 ME functions get a prefix (and hidden visibility), the FMI 2 layer calls them.
    head = fmi2_source_head(what=what, token=token, fmi2_type="fmi2CoSimulation") + [
        f"#define WMR_CS_TOLERANCE {tolerance!r}"]
    return write_layer_source(path, head, wrap_text, "cs2_layer.c")


# --------------------------------------------------------------------------------------
# modelDescription.xml
# --------------------------------------------------------------------------------------


def _now() -> str:
    return datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def _strip_derivatives(root: ET.Element) -> None:
    """Drop ``der(x)`` variables and ME-only structure, and the ``dependencies`` (ME semantics)."""
    variables, structure = root.find("ModelVariables"), root.find("ModelStructure")
    der_vrs = {e.get("valueReference") for e in structure.findall("ContinuousStateDerivative")}
    for var in list(variables):
        if var.get("derivative") is not None:
            variables.remove(var)
    for element in list(structure):
        if element.tag in ("ContinuousStateDerivative", "EventIndicator") or element.get("valueReference") in der_vrs:
            structure.remove(element)
        else:
            element.attrib.pop("dependencies", None)
            element.attrib.pop("dependenciesKind", None)


def _cs3_description(me_root: ET.Element, *, step: float, tolerance: float,
                     deps: dict[int, set[int]] | None) -> ET.Element:
    root = ET.fromstring(ET.tostring(me_root))
    me = root.find("ModelExchange")
    ident = me.get("modelIdentifier")
    cs = ET.Element("CoSimulation", {
        "modelIdentifier": ident,
        "canHandleVariableCommunicationStepSize": "true",
        "canGetAndSetFMUState": "false",
        "canSerializeFMUState": "false",
        "providesDirectionalDerivatives": "false",
        "providesAdjointDerivatives": "false",
        "hasEventMode": "false",
        "providesIntermediateUpdate": "false",
        "mightReturnEarlyFromDoStep": "false",
    })
    position = list(root).index(me)
    root.remove(me)
    root.insert(position, cs)
    root.set("generationTool", _GENERATION_TOOL)
    root.set("generationDateAndTime", _now())
    experiment = root.find("DefaultExperiment")
    if experiment is None:
        experiment = ET.Element("DefaultExperiment")
        root.insert(list(root).index(root.find("ModelVariables")), experiment)
    experiment.set("stepSize", repr(step))
    experiment.set("tolerance", repr(tolerance))
    _strip_derivatives(root)
    set_fmi3_dependencies(root, deps, states=False)
    return root


def fmi2_description(src: ET.Element, interface: ET.Element, *, tool: str,
                     experiment: dict[str, str] | None = None) -> tuple[ET.Element, dict[str, int]]:
    """The FMI 2.0 ``<fmiModelDescription>`` of the FMI 3.0 description ``src`` up to its ``<ModelVariables>``.

    ``interface`` is the ``<CoSimulation>`` or ``<ModelExchange>`` element. Every variable of
    ``src`` (Float64 only) becomes a ``<ScalarVariable>`` with the same name, value reference,
    description, causality, variability, initial, unit, nominal and start; a ``derivative`` (the
    state's value reference in FMI 3) becomes the state's 1-based index. Returns the root
    (``<ModelStructure>`` is the caller's) and ``{value reference: index}``.
    """
    attrs = {"fmiVersion": "2.0", "modelName": src.get("modelName"), "guid": src.get("instantiationToken")}
    if src.get("description"):
        attrs["description"] = src.get("description")
    attrs.update({"generationTool": tool, "generationDateAndTime": _now(),
                  "variableNamingConvention": src.get("variableNamingConvention", "structured")})
    root = ET.Element("fmiModelDescription", attrs)
    root.append(interface)
    units = src.find("UnitDefinitions")
    if units is not None:
        root.append(units)  # same <Unit>/<BaseUnit> form in FMI 2.0
    if experiment:
        ET.SubElement(root, "DefaultExperiment", experiment)
    variables = ET.SubElement(root, "ModelVariables")
    src_vars = list(src.find("ModelVariables"))
    index = {var.get("valueReference"): position for position, var in enumerate(src_vars, start=1)}
    for var in src_vars:
        if var.tag != "Float64":
            raise FMUBuildError(f"{src.get('modelName')}: FMI 2 wrapper supports Float64 variables only, "
                                f"not {var.tag} {var.get('name')!r}")
        sv = ET.SubElement(variables, "ScalarVariable", {
            k: var.get(k) for k in ("name", "valueReference", "description", "causality", "variability", "initial")
            if var.get(k) is not None})
        if var.get("causality") == "independent":
            sv.set("variability", "continuous")
        real = ET.SubElement(sv, "Real", {k: var.get(k) for k in ("unit", "nominal", "start")
                                          if var.get(k) is not None})
        if var.get("derivative") is not None:
            real.set("derivative", str(index[var.get("derivative")]))
    return root, {int(vr): i for vr, i in index.items()}


def _cs2_description(me_root: ET.Element, *, step: float, tolerance: float,
                     deps: dict[int, set[int]] | None) -> ET.Element:
    src = ET.fromstring(ET.tostring(me_root))
    _strip_derivatives(src)
    knowns = {"Output": fmi2_runtime_knowns(src, states=False), "InitialUnknown": initial_knowns(src)}
    cs = ET.Element("CoSimulation", {
        "modelIdentifier": src.find("ModelExchange").get("modelIdentifier"),
        "canHandleVariableCommunicationStepSize": "true",
        "canBeInstantiatedOnlyOncePerProcess": "false",
        "canNotUseMemoryManagementFunctions": "true",
        "canGetAndSetFMUstate": "false",
        "canSerializeFMUstate": "false",
        "providesDirectionalDerivative": "false",
    })
    own = src.find("DefaultExperiment")   # the model's start and stop time, as the ME FMU has them
    experiment = {k: own.get(k) for k in ("startTime", "stopTime") if own is not None and own.get(k) is not None}
    experiment.update({"stepSize": repr(step), "tolerance": repr(tolerance)})
    root, index = fmi2_description(src, cs, tool=_GENERATION_TOOL, experiment=experiment)
    structure = ET.SubElement(root, "ModelStructure")
    for fmi3_tag, fmi2_tag in (("Output", "Outputs"), ("InitialUnknown", "InitialUnknowns")):
        unknowns = src.find("ModelStructure").findall(fmi3_tag)
        if unknowns:
            section = ET.SubElement(structure, fmi2_tag)
            for unknown in unknowns:
                add_fmi2_unknown(section, int(unknown.get("valueReference")), index, deps, knowns[fmi3_tag])
    return root


def write_xml(root: ET.Element, path: Path) -> None:
    tree = ET.ElementTree(root)
    ET.indent(tree, space="    ")
    tree.write(path, encoding="UTF-8", xml_declaration=True)


# --------------------------------------------------------------------------------------
# Public function
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class UnpackedME:
    """An ME FMU of :func:`~orchestrate.compiler.fmu_writer.write_me_fmu`, extracted and checked."""

    root: ET.Element  # its FMI 3.0 modelDescription.xml
    ident: str  # modelIdentifier
    model: str  # modelName
    wrap_text: str  # the patched CasADi FMI 3 wrapper (C)
    model_c: Path  # the CasADi model (C) and its header
    model_h: Path


def unpack_me_fmu(me_fmu: Path, where: Path) -> UnpackedME:
    """Extract ``me_fmu`` into ``where`` and check it has fmu_writer's patched CasADi sources."""
    me_fmu = Path(me_fmu)
    try:
        with zipfile.ZipFile(me_fmu) as archive:
            archive.extractall(where)
    except zipfile.BadZipFile as exc:
        raise FMUBuildError(f"{me_fmu.name}: not an FMU archive ({exc})") from exc
    try:
        me_root = ET.parse(where / "modelDescription.xml").getroot()
    except (OSError, ET.ParseError) as exc:
        raise FMUBuildError(f"{me_fmu.name}: unreadable modelDescription.xml ({exc})") from exc
    me = me_root.find("ModelExchange")
    if me_root.get("fmiVersion") != "3.0" or me is None:
        raise FMUBuildError(f"{me_fmu.name}: not an FMI 3.0 Model Exchange FMU")
    ident, model = me.get("modelIdentifier"), me_root.get("modelName", me_fmu.stem)
    sources = where / "sources"
    wrap_c, model_c, model_h = (sources / f"{ident}_wrap.c", sources / f"{ident}.c", sources / f"{ident}.h")
    if not (wrap_c.is_file() and model_c.is_file() and model_h.is_file()):
        raise FMUBuildError(f"{model}: {me_fmu.name} has no CasADi sources (not written by write_me_fmu)")
    wrap_text = wrap_c.read_text()
    if not wrap_text.startswith(PATCH_MARKER):
        raise FMUBuildError(f"{model}: {me_fmu.name}'s C wrapper lacks the fmu_writer patches")
    return UnpackedME(me_root, ident, model, wrap_text, model_c, model_h)


def build_from_me_fmu(me_fmu: Path, out_path: Path, *, kind: str, platform: str, optimise: str,
                      layer: Callable[[Path, UnpackedME], list[Path]],
                      description: Callable[[UnpackedME, dict[int, set[int]] | None], ET.Element],
                      object_cache: Path | None = None) -> Path:
    """The build every wrapper of an ME FMU shares; return ``out_path``.

    Unpacks ``me_fmu`` (:func:`unpack_me_fmu`), computes its ``dependencies``
    (:func:`~.dependencies.me_fmu_dependencies`), writes the FMU's C file with ``layer``,
    compiles it with the CasADi model, writes ``description`` as ``modelDescription.xml``
    and zips the FMU at ``out_path`` (validated with fmpy, moved there atomically).

    Parameters
    ----------
    me_fmu, out_path : Path
        The FMI 3.0 ME FMU of :func:`~orchestrate.compiler.fmu_writer.write_me_fmu` and the FMU to write.
    kind : str
        Names the temporary directory (``wmr-<kind>-``) and the C file (``<ident>_<kind>.c``).
    platform : str
        The ``binaries/`` folder (:data:`~.fmu_writer.PLATFORM_FMI3` or ``PLATFORM_FMI2``).
    optimise : str
        The compiler's optimisation flags (every source is compiled with hidden visibility,
        :func:`~.fmu_package.compile_shared_library`'s ``hidden``).
    layer : callable
        ``layer(path, me)`` writes the C file ``path`` (:func:`write_layer_source`) and returns the
        C sources the FMU ships beside the CasADi model.
    description : callable
        ``description(me, deps)`` returns the ``<fmiModelDescription>`` root.
    object_cache : Path, optional
        Compiled objects to reuse (:func:`~.fmu_writer.compile_shared_library`).

    Raises
    ------
    FMUBuildError
        ``me_fmu`` is missing or not fmu_writer's, its dependencies disagree, or the build fails.
    """
    me_fmu, out_path = Path(me_fmu), Path(out_path)
    if not me_fmu.is_file():
        raise FMUBuildError(f"{me_fmu.name}: ME FMU not found at {me_fmu}")
    with tempfile.TemporaryDirectory(prefix=f"wmr-{kind}-") as tmp_dir:
        tmp = Path(tmp_dir)
        me = unpack_me_fmu(me_fmu, tmp / "me")
        try:
            deps = me_fmu_dependencies(tmp / "me" / ORACLE, me.wrap_text, me.root)
        except DependencyError as exc:
            raise FMUBuildError(f"{me.model}: {exc}") from None

        build = tmp / "build"
        build.mkdir()
        layer_c = build / f"{me.ident}_{kind}.c"
        layer_files = layer(layer_c, me)
        for src in (me.model_c, me.model_h):
            (build / src.name).write_bytes(src.read_bytes())
        library = build / f"{me.ident}.so"
        compile_shared_library([build / me.model_c.name, layer_c], library, optimise=optimise,
                               include_dirs=[fmi_headers_dir(), build], model=me.model, object_cache=object_cache,
                               hidden=True)
        write_xml(description(me, deps), build / "modelDescription.xml")
        files = {
            "modelDescription.xml": build / "modelDescription.xml",
            f"binaries/{platform}/{me.ident}.so": library,
            f"sources/{me.model_c.name}": build / me.model_c.name,
            f"sources/{me.model_h.name}": build / me.model_h.name,
            **{f"sources/{f.name}": f for f in layer_files},
        }
        return atomic_write_fmu(files, out_path, model=me.model)


def wrap_cosim(me_fmu: Path, out_path: Path, *, fmi_version: int, step: float = 1e-3,
               object_cache: Path | None = None, tolerance: float | None = None) -> Path:
    """Write a Co-Simulation FMU (FMI ``fmi_version`` 3 or 2) of ``me_fmu`` at ``out_path``; return ``out_path``.

    ``me_fmu`` must come from :func:`~orchestrate.compiler.fmu_writer.write_me_fmu` (its
    patched C sources are recompiled). The CS FMU has the ME FMU's inputs, outputs, parameters
    (settable before initialisation), units and descriptions; ``der(x)`` variables are not exposed.
    Built in a temporary directory, validated with fmpy, moved to ``out_path`` atomically.

    Parameters
    ----------
    me_fmu, out_path : Path
        The FMI 3.0 ME FMU and the CS FMU to write.
    fmi_version : int
        3 or 2.
    step : float
        The ``DefaultExperiment`` ``stepSize`` [s]: the communication step suggested to importers
        (the internal steps are chosen by the error control, whatever the communication step).
    tolerance : float, optional
        The default relative tolerance (``DefaultExperiment`` ``tolerance``), used when the importer
        passes none at initialization; default: the ME FMU's, else
        :data:`~.fmu_writer.DEFAULT_TOLERANCE`.
    object_cache : Path, optional
        A folder of compiled objects to reuse, as in :func:`build_from_me_fmu`.

    Returns
    -------
    Path
        ``out_path``.

    Raises
    ------
    FMUBuildError
        Bad arguments, an ME FMU not written by ``write_me_fmu``, or a failed build.
    """
    me_fmu = Path(me_fmu)
    if fmi_version not in (2, 3):
        raise FMUBuildError(f"{me_fmu.name}: fmi_version must be 2 or 3, not {fmi_version!r}")
    if not (is_number(step) and step > 0 and step < float("inf")):
        raise FMUBuildError(f"{me_fmu.name}: the default step size must be a positive number, not {step!r}")
    tolerance = None if tolerance is None else checked_tolerance(tolerance, me_fmu.name)
    step = float(step)

    def default_tolerance(me: UnpackedME) -> float:
        if tolerance is not None:
            return tolerance
        own = experiment_tolerance(me.root)
        return DEFAULT_TOLERANCE if own is None else own

    def layer(path: Path, me: UnpackedME) -> list[Path]:
        return _cs_sources(path, me.wrap_text, fmi_version=fmi_version, tolerance=default_tolerance(me),
                           token=me.root.get("instantiationToken", ""), model=me.model)

    def description(me: UnpackedME, deps: dict[int, set[int]] | None) -> ET.Element:
        write = _cs3_description if fmi_version == 3 else _cs2_description
        return write(me.root, step=step, tolerance=default_tolerance(me), deps=deps)

    return build_from_me_fmu(me_fmu, out_path, kind=f"cs{fmi_version}",
                             platform=PLATFORM_FMI3 if fmi_version == 3 else PLATFORM_FMI2,
                             optimise="-O2",
                             layer=layer, description=description, object_cache=object_cache)
