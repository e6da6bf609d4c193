"""Incremental build of the plant FMUs: Modelica -> ExplicitODE -> ME3, ME2, CS3 and CS2 FMUs.

For every model ``<Short>`` (see :data:`DEFAULT_MODELS`) :func:`build_all` writes
``out_dir/<Short>_ME3.fmu`` (FMI 3.0 Model Exchange, :func:`~.fmu_writer.write_me_fmu`),
``<Short>_ME2.fmu`` (FMI 2.0 Model Exchange, the same compiled model, :func:`~.me2_wrap.wrap_me2`),
``<Short>_CS3.fmu`` and ``<Short>_CS2.fmu`` (FMI 3.0 / 2.0 Co-Simulation, an error-controlled
Dormand-Prince 5(4) inside ``doStep``, :func:`~.cosim_wrap.wrap_cosim`). Every FMU's
``<DefaultExperiment>`` carries the model's ``experiment`` annotation (``startTime``, ``stopTime``,
``stepSize`` = ``Interval``, ``tolerance``, those given) and otherwise the tolerance
:data:`~.fmu_writer.DEFAULT_TOLERANCE`; the CS FMUs' ``stepSize`` is the ``Interval``, else
:data:`COSIM_STEP`.

Incremental: ``out_dir/.build/<Short>.json`` records what a model was built from -- the
content hashes of the Modelica files it depends on (``ExplicitODE.source_files``), the
list of ``.mo`` files of its package (a new or removed file may change name lookup), the
build code (this package's modules and the versions of CasADi, pymoca and fmpy) and the
options. A model is rebuilt when any of them changed or one of its FMUs is missing.

The FMUs of a model are written into a staging directory inside ``out_dir`` and moved
into place only when all of them are built; on an error nothing half-written is left in
``out_dir`` (the previous FMUs, if any, stay, and the record is removed so the next call
rebuilds).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import sys
import tempfile
import threading
import time
from importlib import metadata
from pathlib import Path
from typing import Callable

from orchestrate.compiler.cosim_wrap import wrap_cosim
from orchestrate.compiler.fmu_writer import DEFAULT_TOLERANCE, write_me_fmu
from orchestrate.compiler.frontend import ParseCache, load_explicit_ode, model_source_files, ModelicaBuildError
from orchestrate.compiler.me2_wrap import wrap_me2
from orchestrate.textfile import atomic_write_text

__all__ = ["DEFAULT_MODELS", "MODEL_KINDS", "models_of_kind", "VARIANTS", "COSIM_STEP", "build_all", "build_model", "library_models",
           "check_model_name"]

#: Short name -> Modelica class of the models built by default (what each is: :data:`MODEL_KINDS`).
DEFAULT_MODELS: dict[str, str] = {
    "Kinematic": "WMR.Plants.Kinematic",
    "RigidBody": "WMR.Plants.RigidBody",
    "MotorDriven": "WMR.Plants.MotorDriven",
    "MotorDrivenFlat": "WMR.Plants.MotorDrivenFlat",
    "MotorDrivenFriction": "WMR.Plants.MotorDrivenFriction",
    "KinematicClosedLoop": "WMR.Examples.KinematicClosedLoop",
    "DixonController": "WMR.Control.DixonController",
    # MotorDriven cut into three FMUs for an SSP system (docs/ssp.md)
    "MotorStage": "WMR.Plants.Split.MotorStage",
    "Gearbox": "WMR.Plants.Split.Gearbox",
    "DriveBody": "WMR.Plants.Split.DriveBody",
}

#: The package of a model of :data:`DEFAULT_MODELS` -> what the model is (the first prefix that
#: matches): ``"component"`` (one FMU of a plant cut into several for an SSP system, docs/ssp.md),
#: ``"plant"`` (a whole robot that the adapter drives, the commands in and the pose out),
#: ``"controller"`` (the Dixon law as a sampled FMU, the pose in and the commands out) or
#: ``"closed loop"`` (plant and controller in one model, no inputs).
_KIND_OF_PACKAGE: tuple[tuple[str, str], ...] = (("WMR.Plants.Split.", "component"), ("WMR.Plants.", "plant"),
                                                 ("WMR.Control.", "controller"), ("WMR.Examples.", "closed loop"))

#: Short name of each of :data:`DEFAULT_MODELS` -> its kind (see ``_KIND_OF_PACKAGE``). Callers that
#: need the models of one kind ask :func:`models_of_kind` rather than list names.
MODEL_KINDS: dict[str, str] = {short: next(kind for prefix, kind in _KIND_OF_PACKAGE if name.startswith(prefix))
                               for short, name in DEFAULT_MODELS.items()}


def models_of_kind(*kinds: str) -> dict[str, str]:
    """``{short name: Modelica class}`` of the :data:`DEFAULT_MODELS` of the given kinds.

    Parameters
    ----------
    *kinds : str
        Kinds of :data:`MODEL_KINDS` (``"plant"``, ``"closed loop"``, ``"controller"``, ``"component"``).

    Returns
    -------
    dict[str, str]
        The models of those kinds, in the order of :data:`DEFAULT_MODELS`.

    Raises
    ------
    ModelicaBuildError
        No kind, or one that is not a kind (a typo would otherwise select nothing).
    """
    known = {kind for _, kind in _KIND_OF_PACKAGE}
    if not kinds or set(kinds) - known:
        raise ModelicaBuildError(f"unknown model kind(s) {sorted(set(kinds) - known) or '(none given)'}; "
                                 f"known: {', '.join(sorted(known))}")
    return {short: name for short, name in DEFAULT_MODELS.items() if MODEL_KINDS[short] in kinds}


#: FMU variants built for every model.
VARIANTS: tuple[str, ...] = ("ME3", "ME2", "CS3", "CS2")

#: The communication step the Co-Simulation FMUs suggest (``DefaultExperiment stepSize``) when the model's
#: ``experiment`` annotation gives no ``Interval``, s; their internal steps follow the error control.
COSIM_STEP: float = 1e-3

_RECORD_FORMAT = 1
_BUILD_MODULES = ("ode.py", "event_lowering.py", "modelica_source.py", "modelica_ast.py", "pipeline.py",
                  "fmu_writer.py", "fmu_defaults.py", "fmi_units.py", "fmu_package.py", "casadi_patches.py",
                  "dependencies.py", "cosim_wrap.py", "me2_wrap.py")

#: A build stage running longer than this (seconds) is announced, and a build that has run this long
#: reports the end of each stage with its seconds; shorter builds print only their one line.
STAGE_REPORT_AFTER = 10.0


#: A Modelica IDENT (Modelica 3.6 §2.3.1: NONDIGIT {DIGIT | NONDIGIT}, NONDIGIT = "_" | a-z | A-Z).
#: Quoted identifiers (Q-IDENT, ``'any text'``) are not taken as model names: the last component
#: names the FMUs and the build record, so it must be a plain file name.
_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def check_model_name(name: object) -> str:
    """``name`` if it is a Modelica class name -- identifiers joined by dots (``MyLib.Plants.Robot``).

    Called before any file is touched: the last component becomes the FMUs' and the build record's
    file names (``<Short>_ME3.fmu``, ``.build/<Short>.json``), so a name such as
    ``MyLib./abs/path/victim`` must never reach a path.

    Parameters
    ----------
    name : object
        The model name as given (``--model``, ``build_all(models=...)``).

    Returns
    -------
    str
        ``name``, unchanged.

    Raises
    ------
    ModelicaBuildError
        ``name`` is not a string of dot-separated Modelica identifiers (one line, naming it).
    """
    if not isinstance(name, str) or not all(_IDENT.fullmatch(part) for part in name.split(".")):
        raise ModelicaBuildError(f"model name {name!r} is not a Modelica class name (identifiers of letters, "
                                 f"digits and _ joined by dots, e.g. MyLib.Robot)")
    return name


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _code_version() -> str:
    """Hash of the build code and the versions of the tools it drives."""
    here = Path(__file__).resolve().parent
    h = hashlib.sha256()
    layer_files = sorted(f"c/{p.name}" for p in (here / "c").iterdir() if p.suffix in (".c", ".h"))
    front_end = sorted(f"frontend/{p.name}" for p in (here / "frontend").glob("*.py"))
    for name in (*_BUILD_MODULES, *front_end, *layer_files):   # the C layers (c/*.c, c/*.h) compiled into the FMUs
        path = here / name
        h.update(name.encode() + b"\0" + (path.read_bytes() if path.is_file() else b""))
    for dist in ("casadi", "pymoca", "fmpy"):
        try:
            h.update(f"{dist}={metadata.version(dist)}".encode())
        except metadata.PackageNotFoundError:
            h.update(f"{dist}=?".encode())
    h.update(sys.version.encode())
    return h.hexdigest()


def _listing(modelica_dir: Path, model_name: str) -> str:
    files = model_source_files(modelica_dir, model_name)
    return _sha256("\n".join(str(f.relative_to(modelica_dir)) for f in files).encode())


def _fmu_paths(out_dir: Path, short: str) -> dict[str, Path]:
    return {v: out_dir / f"{short}_{v}.fmu" for v in VARIANTS}


def _record_path(out_dir: Path, short: str) -> Path:
    return out_dir / ".build" / f"{short}.json"


def _is_up_to_date(record_path: Path, expected: dict, modelica_dir: Path,
                   fmus: dict[str, Path]) -> bool:
    try:
        record = json.loads(record_path.read_text())
    except (OSError, ValueError):
        return False
    if any(record.get(k) != v for k, v in expected.items()):
        return False
    if not all(p.is_file() for p in fmus.values()):
        return False
    for rel, digest in record.get("sources", {}).items():
        path = modelica_dir / rel
        if not path.is_file() or _sha256(path.read_bytes()) != digest:
            return False
    return bool(record.get("sources"))


def _write_json_atomic(path: Path, data: dict) -> None:
    atomic_write_text(path, json.dumps(data, indent=2, sort_keys=True))


def library_models(library: str | Path, names: list[str]) -> tuple[Path, dict[str, str]]:
    """The folder holding a user's library and ``{short name: Modelica name}`` of ``names``.

    ``library`` is a package folder (``MyLib/`` with ``package.mo``) or a single ``MyLib.mo``;
    each name must be a class of that package (``MyLib.Robot``); the FMUs are named after the
    last component (``Robot_ME3.fmu``), which must therefore differ between the models.
    """
    for name in names:          # before any file is looked at
        check_model_name(name)
    library = Path(library)
    if library.is_file() and library.suffix == ".mo":
        root, top = library.parent, library.stem
    elif library.is_dir() and (library / "package.mo").is_file():
        root, top = library.parent, library.name
    elif library.exists():
        raise ModelicaBuildError(f"{library}: not a Modelica package folder (no package.mo) nor a .mo file")
    else:
        raise ModelicaBuildError(f"library not found: {library}")
    models: dict[str, str] = {}
    for name in names:
        if name.split(".")[0] != top:
            raise ModelicaBuildError(f"{library}: model {name} is not in package {top} (write {top}.{name}?)")
        short = name.rsplit(".", 1)[-1]
        if short in models and models[short] != name:
            raise ModelicaBuildError(f"{library}: models {models[short]} and {name} would both build {short}_*.fmu")
        models[short] = name
    return root, models


class _StageReport:
    """Lines on what a long build of one model is doing (``say(line)``), quiet while it is short.

    A stage still running :data:`STAGE_REPORT_AFTER` seconds after it started is announced
    (``"Robot: gcc (ME3) ..."``, from a timer thread); once the build has run that long, the end
    of every stage is reported with its seconds (``"Robot: gcc (ME3) 12.3 s"``).
    """

    def __init__(self, short: str, say: Callable[[str], None] | None, after: float = STAGE_REPORT_AFTER):
        self._short, self._say, self._after = short, say, after
        self._lock = threading.Lock()
        self._t0 = time.perf_counter()
        self._stage: str | None = None
        self._started = 0.0
        self._timer: threading.Timer | None = None

    def __call__(self, stage: str) -> None:
        """Start ``stage`` (ending the one before)."""
        self.done()
        if self._say is None:
            return
        with self._lock:
            self._stage, self._started = stage, time.perf_counter()
            self._timer = threading.Timer(self._after, self._announce, args=(stage,))
            self._timer.daemon = True
            self._timer.start()

    def _announce(self, stage: str) -> None:
        with self._lock:
            if self._stage == stage:
                self._say(f"{self._short}: {stage} ...")

    def done(self) -> None:
        """End the current stage."""
        with self._lock:
            if self._timer is not None:
                self._timer.cancel()
            now = time.perf_counter()
            if self._stage is not None and self._say is not None and now - self._t0 >= self._after:
                self._say(f"{self._short}: {self._stage} {now - self._started:.1f} s")
            self._stage, self._timer = None, None


def build_model(modelica_dir: Path, model_name: str, fmus: dict[str, Path],
                *, step: float | None = None, stages: Callable[[str], None] | None = None,
                cache: ParseCache | None = None) -> list[Path]:
    """Build the FMUs ``{variant: path}`` of ``model_name``; return its Modelica sources.

    All FMUs are built in a staging directory next to the targets and moved into place
    only when every one succeeded (``step``: the CS FMUs' ``stepSize``, default the model's experiment
    ``Interval``, else :data:`COSIM_STEP`); the four FMUs share the objects gcc compiled for the model's
    CasADi code (:func:`~.fmu_writer.compile_shared_library`). ``stages(name)`` is called as each
    stage starts (the front end's, then each FMU); ``cache``: the build's parsed files
    (:class:`~.frontend.ParseCache`). Raises :class:`~.frontend.ModelicaBuildError` or
    :class:`~.fmu_writer.FMUBuildError`.
    """
    stage = stages or (lambda _name: None)
    ode = load_explicit_ode(modelica_dir, model_name, progress=stage, cache=cache)
    out_dir = next(iter(fmus.values())).parent
    out_dir.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=".staging-", dir=out_dir))
    objects = staging / ".objects"
    try:
        staged = {v: staging / p.name for v, p in fmus.items()}
        interval = None if ode.experiment is None else ode.experiment.interval
        cs_step = step if step is not None else (COSIM_STEP if interval is None else interval)
        n = len(ode.states)
        stage(f"ME3 FMU: CasADi code, gcc ({n} state{'s' if n != 1 else ''})")
        write_me_fmu(ode, staged["ME3"], object_cache=objects)
        if "ME2" in staged:
            stage("ME2 FMU: gcc")
            wrap_me2(staged["ME3"], staged["ME2"], object_cache=objects)
        for variant, version in (("CS3", 3), ("CS2", 2)):
            if variant in staged:
                stage(f"{variant} FMU: gcc")
                wrap_cosim(staged["ME3"], staged[variant], fmi_version=version, step=cs_step, object_cache=objects)
        for variant, path in staged.items():
            os.chmod(path, 0o644)  # the writers' temporary files are private (0600)
            os.replace(path, fmus[variant])
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return [Path(f) for f in ode.source_files]


def build_all(
    modelica_dir: Path,
    out_dir: Path,
    models: dict[str, str] | None = None,
    force: bool = False,
    progress: Callable[[str], None] | None = None,
    stages: Callable[[str], None] | None = None,
) -> dict[str, dict[str, Path]]:
    """Build (if needed) the FMUs of ``models`` (default :data:`DEFAULT_MODELS`).

    Returns ``{short name: {"ME3": path, "ME2": path, "CS3": path, "CS2": path}}``. A model is skipped
    when its sources, the build code and the options are unchanged and its FMUs exist;
    ``force`` rebuilds regardless. ``progress`` receives one line per model
    (``"building Kinematic ... 1.6 s"`` or ``"Kinematic up to date"``); ``stages`` the lines of a
    long build (:class:`_StageReport`: a stage running past :data:`STAGE_REPORT_AFTER` seconds, and
    then each stage's seconds).
    """
    modelica_dir, out_dir = Path(modelica_dir), Path(out_dir)
    models = DEFAULT_MODELS if models is None else models
    for short, model_name in models.items():     # both become file names: checked before any file is touched
        check_model_name(model_name)
        if not isinstance(short, str) or not _IDENT.fullmatch(short):
            raise ModelicaBuildError(f"short name {short!r} of {model_name} is not a Modelica identifier "
                                     f"(it names the FMUs: <short>_ME3.fmu)")
    say = progress or (lambda _msg: None)
    code = _code_version()
    result: dict[str, dict[str, Path]] = {}
    cache = ParseCache()  # the library's files, parsed once for all the models of this build
    for short, model_name in models.items():
        fmus = _fmu_paths(out_dir, short)
        record_path = _record_path(out_dir, short)
        expected = {
            "format": _RECORD_FORMAT,
            "model": model_name,
            "code": code,
            "options": {"variants": list(VARIANTS), "cosim_step": COSIM_STEP, "tolerance": DEFAULT_TOLERANCE},
            "listing": _listing(modelica_dir, model_name),
        }
        if not force and _is_up_to_date(record_path, expected, modelica_dir, fmus):
            say(f"{short} up to date")
            result[short] = fmus
            continue
        record_path.unlink(missing_ok=True)
        t0 = time.perf_counter()
        report = _StageReport(short, stages)
        try:
            sources = build_model(modelica_dir, model_name, fmus, stages=report, cache=cache)
        finally:
            report.done()
        seconds = time.perf_counter() - t0
        record = dict(expected)
        # the sources are files of the library folder (modelica_source.library_files refuses links out of it)
        record["sources"] = {str(Path(s).relative_to(modelica_dir)): _sha256(Path(s).read_bytes()) for s in sources}
        record["fmus"] = {v: p.name for v, p in fmus.items()}
        record["seconds"] = round(seconds, 3)
        _write_json_atomic(record_path, record)
        say(f"building {short} ... {seconds:.1f} s")
        result[short] = fmus
    return result
