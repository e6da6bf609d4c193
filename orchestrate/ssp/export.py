"""The scenario's closed loop as an SSP 1.0 archive: plant FMU + controller FMU, connected, parameterized.

    path = export_ssp("scenario.toml", "loop.ssp")                  # the scenario's plant, as FMI 2 CS
    path = export_ssp(None, "loop.ssp", plant="My_CS2.fmu", controller="DixonController_CS2.fmu")

    wmr-cosim export-ssp [SCENARIO.toml] [--plant FMU] [--controller FMU] --out LOOP.ssp

What the archive holds (SSP 1.0, the version fmpy's runner and libcosim read; both read FMI 2
Co-Simulation FMUs only, so the default plant is the ``_CS2`` variant of the scenario's project plant):

* ``SystemStructure.ssd``: one system ``loop`` with two components, ``plant`` and ``controller``
  (``resources/<fmu name>``); their connectors (type ``Real``, with the unit the FMU declares, else
  the SI unit of the role it serves); five connections, the measured pose to the controller's inputs
  (``plant.x -> controller.x``, ``y``, ``theta``) and the commands to the plant
  (``controller.v -> plant.v``, ``omega``); ``<Units>`` with each unit's SI base exponents; the
  default experiment (``startTime`` 0, ``stopTime`` the scenario's) with the communication step in the
  Open Simulation Platform's annotation ``<osp:FixedStepAlgorithm baseStepSize>`` (SSP 1.0 has no
  step attribute; libcosim reads this one, and :func:`read_default_experiment` reads it back).
* ``resources/controller.ssv``: the setpoint ``x_d, y_d, theta_d``, the gains ``k, alpha0, alpha1,
  delta_min``, ``phase0`` (``"aligned"`` resolved, as ``run`` does) and ``sample_period`` = the
  scenario's step (the controller samples once per communication step, as the master's sampled mode).
* ``resources/plant.ssv``: the initial pose as the start values of the plant's pose outputs, and the
  scenario's ``start_values``.

Refused with one line (:class:`SspExportError`, exit code 2 in the CLI): a missing or unreadable
FMU, an FMU without Co-Simulation, a plant that is not kinematic (the controller commands ``v``,
``omega``), a controller without one of the inputs, outputs or parameters above, a connection whose
two ends declare different units (no engine here converts units), a scenario with sensors or
another controller type, an output name not ending in ``.ssp`` or naming something that exists.
Before anything is written the ``.ssd`` and both ``.ssv`` are validated against the SSP 1.0
schemas fmpy ships (``fmpy/ssp/schema``). The archive is written under a temporary name in the
target folder (``O_CREAT | O_EXCL``) and linked to its name, which fails if the name was taken
meanwhile: no file the project did not write is ever replaced.
"""

from __future__ import annotations

import os
import tempfile
import zipfile
from pathlib import Path

from orchestrate.errors import first_line
from orchestrate.scenario.scenario import Scenario
# the archive's documents and their schema check (split out; re-exported here)
from orchestrate.ssp.documents import schema_dir, ssd_document, ssv_document, validate_documents
# the loop the archive describes (split out; re-exported here: the names this module has always offered)
from orchestrate.ssp.loop import (as_scenario, COMMANDS, Component, Connection, Connector, CONTROLLER,
                                  CONTROLLER_FMU, CONTROLLER_OUTPUTS, CONTROLLER_PARAMETERS, finite, Loop,
                                  loop_of_scenario, NS, PLANT, POSE, SspExportError)
# one parse of an archive's SystemStructure.ssd, as the reader parses it
from orchestrate.ssp.read import SspError, ssd_root

__all__ = ["SspExportError", "Connector", "Component", "Connection", "Loop", "NS", "PLANT", "CONTROLLER",
           "CONTROLLER_FMU", "CONTROLLER_PARAMETERS", "CONTROLLER_OUTPUTS", "POSE", "COMMANDS",
           "loop_of_scenario", "ssd_document", "ssv_document", "validate_documents", "write_ssp", "export_ssp",
           "read_default_experiment", "schema_dir", "as_scenario"]


def write_ssp(loop: Loop, out: str | Path) -> Path:
    """Write ``loop`` as the archive ``out`` (validated first; never replaces anything).

    Parameters
    ----------
    loop : Loop
        What to write.
    out : str or Path
        The archive, ``*.ssp``; nothing may exist at that name.

    Returns
    -------
    Path
        ``out``.

    Raises
    ------
    SspExportError
        ``out`` does not end in ``.ssp``, exists, or its folder is missing; a document is not valid.
    """
    out = Path(out)
    if out.suffix != ".ssp":
        raise SspExportError(f"the SSP archive's name must end in .ssp (libcosim reads it by that), got {out.name}")
    if os.path.lexists(out):
        raise SspExportError(f"{out} exists: not replaced (remove it or choose another name)")
    if not out.parent.is_dir():
        raise SspExportError(f"folder {out.parent} does not exist")
    ssd = ssd_document(loop)
    ssvs = {c.ssv: ssv_document(c) for c in loop.components}
    validate_documents(ssd, ssvs)
    fd, tmp = tempfile.mkstemp(prefix=f".{out.name}.", suffix=".part", dir=out.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            with zipfile.ZipFile(f, "w", compression=zipfile.ZIP_DEFLATED) as zf:
                zf.writestr("SystemStructure.ssd", ssd)
                for name, data in ssvs.items():
                    zf.writestr(name, data)
                for comp in loop.components:
                    zf.write(comp.fmu, comp.source)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)
        try:
            os.link(tmp, out)              # fails if the name was taken meanwhile: nothing replaced
        except FileExistsError:
            raise SspExportError(f"{out} appeared while writing: not replaced (remove it or choose another name)") \
                from None
    finally:
        Path(tmp).unlink(missing_ok=True)
    return out


def export_ssp(scenario: Scenario | str | Path | None, out: str | Path, *, plant: str | Path | None = None,
               controller: str | Path | None = None) -> Path:
    """Write the scenario's closed loop as the SSP 1.0 archive ``out`` (see the module docstring).

    Parameters
    ----------
    scenario : Scenario, str, Path or None
        The scenario (None: the shipped default).
    out : str or Path
        The archive to create (``*.ssp``, must not exist).
    plant, controller : str or Path, optional
        The FMUs (see :func:`loop_of_scenario`).

    Returns
    -------
    Path
        ``out``.
    """
    return write_ssp(loop_of_scenario(scenario, plant=plant, controller=controller), out)


def read_default_experiment(ssp: str | Path) -> tuple[float, float, float]:
    """``(start_time, stop_time, step)`` of an archive this module wrote (the step from the OSP annotation).

    Parameters
    ----------
    ssp : str or Path
        The archive.

    Returns
    -------
    tuple of float
        Start time, stop time and communication step [s].

    Raises
    ------
    SspExportError
        The archive has no ``SystemStructure.ssd``, no default experiment or no step.
    """
    try:
        root = ssd_root(ssp)        # checked and parsed as the reader parses it (no DTD, bounded)
    except SspError as exc:
        raise SspExportError(f"cannot read {ssp}: {first_line(exc).removeprefix(f'{Path(ssp)}: ')}") from None
    exp = root.find("ssd:DefaultExperiment", NS)
    step = None if exp is None else exp.find(".//osp:FixedStepAlgorithm", NS)
    if exp is None or exp.get("stopTime") is None or step is None or step.get("baseStepSize") is None:
        raise SspExportError(f"{ssp}: no default experiment with stopTime and an osp:FixedStepAlgorithm baseStepSize")
    start = finite(exp.get("startTime", "0"), "startTime")
    stop, h = finite(exp.get("stopTime"), "stopTime"), finite(step.get("baseStepSize"), "baseStepSize")
    if not (h > 0 and stop > start):
        raise SspExportError(f"{ssp}: the default experiment needs stopTime > startTime and a step > 0")
    return start, stop, h
