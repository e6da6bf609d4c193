"""The patches of CasADi 3.8.2's generated FMI 3 wrapper (``<model>_wrap.c``), each one anchored.

:func:`patch_wrapper` applies :data:`WRAP_PATCHES` (each anchor must be found the expected number of
times, else :class:`~.fmu_package.FMUBuildError`), and for a model with events renames CasADi's event
functions out of the way and appends ``c/wmr_events.h`` after the generated ``#define`` head.
"""

from __future__ import annotations

import re
from pathlib import Path

from orchestrate.compiler.fmu_package import build_error
from orchestrate.native_build import read_c_source

__all__ = ["PATCH_MARKER", "WRAP_PATCHES", "NOMINALS_RENAME", "nominals_head", "patch_wrapper"]

#: Comment written at the top of the patched CasADi wrapper; :mod:`cosim_wrap` checks it.
PATCH_MARKER = "/* wmr-cosim fmu_writer: patched CasADi 3.8.2 FMI 3 wrapper */"


# (what it fixes, anchor in CasADi's <model>_wrap.c, replacement, expected number of anchors)
WRAP_PATCHES: tuple[tuple[str, str, str, int], ...] = (
    (
        "fmi3SetTime/EnterInitializationMode keep a stale cached evaluation",
        "  // Initialize time\n  m->t = time;\n",
        "  // Initialize time\n  m->t = time;\n  m->up_to_date = 0;  /* wmr-cosim: time changed */\n",
        1,
    ),
    (
        "fmi3EnterInitializationMode keeps a stale cached evaluation",
        "  // Initialize time\n  m->t = startTime;\n",
        "  // Initialize time\n  m->t = startTime;\n  m->up_to_date = 0;  /* wmr-cosim: time changed */\n",
        1,
    ),
    (
        "derivative evaluations read a null (zero) time",
        "  m->arg[i++] = 0;  // t\n",
        "  m->arg[i++] = &m->t;  // t (wmr-cosim: current time, not 0)\n",
        2,
    ),
    (
        "fmi3GetDirectionalDerivative ignores a seed on the time",
        "  // Map forward seeds\n  m->arg[i++] = 0;\n",
        "  // Map forward seeds\n  m->arg[i++] = m->d + var_offset[0];  /* wmr-cosim: the time's seed (vr 0) */\n",
        1,
    ),
    (
        "fmi3Reset leaves the time uninitialised",
        "  // Initialize variables\n  for (i = 0; i < SZ_MEM; ++i) m->v[i] = start[i];\n",
        "  // Initialize variables\n  for (i = 0; i < SZ_MEM; ++i) m->v[i] = start[i];\n"
        "  m->t = 0;  /* wmr-cosim: was left uninitialised */\n",
        1,
    ),
    (
        "fmi3CompletedIntegratorStep leaves its output flags unwritten",
        "  // We should not need this as there are no internal iterations\n  return fmi3OK;\n",
        "  // We should not need this as there are no internal iterations\n"
        "  (void)instance;\n  (void)noSetFMUStatePriorToCurrentPoint;\n"
        "  if (enterEventMode) *enterEventMode = fmi3False;  /* wmr-cosim */\n"
        "  if (terminateSimulation) *terminateSimulation = fmi3False;  /* wmr-cosim */\n"
        "  return fmi3OK;\n",
        1,
    ),
    (
        "fmi3GetEventIndicators fails for a model without event indicators",
        "#else\n  // No zero crossings\n  return fmi3Fatal;\n#endif\n",
        "#else\n  // No zero crossings\n  (void)instance;\n  (void)eventIndicators;\n"
        "  return nEventIndicators == 0 ? fmi3OK : fmi3Error;  /* wmr-cosim */\n#endif\n",
        1,
    ),
    (
        "fmi3GetDirectionalDerivative is not declared exported",
        "\nfmi3Status fmi3GetDirectionalDerivative(\n",
        "\nFMI3_Export fmi3Status fmi3GetDirectionalDerivative(\n",
        1,
    ),
    (
        "fmi3GetAdjointDerivative is not declared exported",
        "\nfmi3Status fmi3GetAdjointDerivative(\n",
        "\nFMI3_Export fmi3Status fmi3GetAdjointDerivative(\n",
        1,
    ),
)


# A model with events: CasADi's event functions (one-directional zero crossings of its own `when`
# transitions, no discrete states) are renamed out of the way; c/wmr_events.h defines them.
_EVENT_RENAMES: tuple[tuple[str, str], ...] = tuple(
    (f"FMI3_Export fmi3Status fmi3{name}(", f"{'' if name == 'ExitInitializationMode' else '__attribute__((unused)) '}"
                                            f"static fmi3Status wmr_casadi_{name}(")
    for name in ("GetNumberOfEventIndicators", "GetEventIndicators", "EnterEventMode", "UpdateDiscreteStates",
                 "ExitInitializationMode"))


#: CasADi's fmi3GetNominalsOfContinuousStates ("Not implemented: Assume 1"), renamed out of the way:
#: c/wmr_nominals.h defines it with the model's nominal values.
NOMINALS_RENAME = ("FMI3_Export fmi3Status fmi3GetNominalsOfContinuousStates(",
                   "__attribute__((unused)) static fmi3Status wmr_casadi_GetNominalsOfContinuousStates(")

_STATE_VRS = re.compile(r"^fmi3ValueReference x_vr\[N_X\] = \{([0-9, ]*)\};$", re.MULTILINE)


def nominals_head(text: str, nominal_of: dict[int, float], ode_name: str) -> list[str]:
    """The generated ``#define`` lines ``c/wmr_nominals.h`` reads, in the wrapper's order of the states.

    Parameters
    ----------
    text : str
        CasADi's ``<model>_wrap.c`` (its ``x_vr[N_X]``, the value references of the states in the order
        of the continuous-state vector, is read).
    nominal_of : dict
        ``{value reference of a state: nominal}``; a state not in it has nominal 1.
    ode_name : str
        Names the model in an error message.

    Returns
    -------
    list of str
        ``#define WMR_NOMINAL_N`` and ``#define WMR_NOMINALS``.
    """
    found = _STATE_VRS.findall(text)
    if len(found) != 1:
        raise build_error(ode_name, f"cannot patch CasADi's wrapper (nominals): x_vr[N_X] found {len(found)} times")
    vrs = [int(v) for v in found[0].replace(" ", "").split(",") if v]
    unknown = sorted(set(nominal_of) - set(vrs))
    if unknown:
        raise build_error(ode_name, f"nominal values given for value references {unknown}, which are no states")
    values = [repr(float(nominal_of.get(vr, 1.0))) for vr in vrs]
    return ["/* wmr-cosim fmu_writer: nominal values of the states (generated) */", "#define WMR_FMU_BUILD 1",
            f"#define WMR_NOMINAL_N {len(vrs)}", "#define WMR_NOMINALS {" + (", ".join(values) or "0") + "}"]


def patch_wrapper(path: Path, ode_name: str, events_head: list[str] | None = None,
                  nominal_of: dict[int, float] | None = None) -> None:
    """Patch CasADi's wrapper ``path`` in place and mark it with :data:`PATCH_MARKER`.

    Parameters
    ----------
    path : Path
        ``<model>_wrap.c`` as CasADi's ``export_fmu`` wrote it.
    ode_name : str
        Names the model in an error message.
    events_head : list of str, optional
        The generated ``#define`` lines of a model with events (``fmu_writer.event_head``): CasADi's
        event functions are renamed and ``c/wmr_events.h`` appended after them.
    nominal_of : dict, optional
        ``{value reference of a state: nominal}`` (:func:`nominals_head`): CasADi's
        ``fmi3GetNominalsOfContinuousStates`` is renamed and ``c/wmr_nominals.h`` appended. None: left
        as CasADi wrote it (every nominal 1).
    """
    text = path.read_text()
    patches = list(WRAP_PATCHES)
    if events_head is not None:
        patches += [(f"events: {anchor.split('(')[0].split()[-1]}", anchor, replacement, 1)
                    for anchor, replacement in _EVENT_RENAMES]
    head = None if nominal_of is None else nominals_head(text, nominal_of, ode_name)
    if head is not None:
        patches.append(("nominals", *NOMINALS_RENAME, 1))
    for what, anchor, replacement, count in patches:
        found = text.count(anchor)
        if found != count:
            raise build_error(ode_name, f"cannot patch CasADi's wrapper ({what}): anchor found {found} times, expected {count}")
        text = text.replace(anchor, replacement)
    if events_head is not None:
        text += "\n" + "\n".join(events_head) + "\n" + read_c_source("orchestrate.compiler", "wmr_events.h")
    if head is not None:
        text += "\n" + "\n".join(head) + "\n" + read_c_source("orchestrate.compiler", "wmr_nominals.h")
    path.write_text(PATCH_MARKER + "\n" + text)
