"""The ``experiment`` annotation and the ``nominal`` attribute, from Modelica to the four FMUs (issue 24).

What is checked: the front end reads them (and refuses a malformed experiment or a nominal that is not a
positive finite literal, in one line naming the file, exit code 2 through the CLI); the writer refuses the
same in an ``ExplicitODE`` built by hand; the four FMUs (ME3, ME2, CS3, CS2) carry exactly the attributes
the model gives, validated by fmpy (``read_model_description(validate=True)``, ``validate_fmu``); the FMUs' own
``fmi{2,3}GetNominalsOfContinuousStates`` return the declared values in the order of the states the
model description lists. The numerical benefit (fmpy's CVode scaling its error by the nominal) is shown
on Robertson's kinetics in ``tests/cosim/test_stiff_models.py``.
"""

from __future__ import annotations

import ctypes
import math
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import casadi as ca
import fmpy
import numpy as np
import pytest
from fmpy.fmi2 import FMU2Model
from fmpy.fmi3 import FMU3Model
from fmpy.validation import validate_fmu

from orchestrate.compiler.fmu_defaults import checked_tolerance
from orchestrate.compiler.fmu_writer import DEFAULT_TOLERANCE, FMUBuildError, write_me_fmu
from orchestrate.compiler.frontend import ModelicaBuildError, load_explicit_ode
from orchestrate.compiler.ode import Experiment, ExplicitODE, Variable, nominal_problem
from orchestrate.compiler.pipeline import COSIM_STEP, build_model

from fmu_testing import assert_refused_in_one_line

#: A model with a partial experiment (no Interval, no Tolerance: the FMUs carry only what is given) and
#: nominal values on a state, an input, a computed output and a parameter; the second state has none.
PARTIAL = """model Partial "nominal values and a partial experiment"
  parameter Real k(nominal = 100) = 200 "rate";
  input Real u(nominal = 0.5) "drive";
  Real x(start = 1, fixed = true, nominal = 1e-3) "scaled state";
  Real w(start = 2, fixed = true) "state without a nominal";
  output Real y(nominal = 4) "output";
equation
  der(x) = -k * 1e-3 * x + u;
  der(w) = -w;
  y = x + w;
  annotation(experiment(StartTime = 1, StopTime = 3, __Vendor_Algorithm = "Dassl"));
end Partial;
"""


def _model(name: str, declaration: str = "  Real x(start = 1, fixed = true);\n", annotation: str = "") -> str:
    annotation_line = f"  annotation({annotation});\n" if annotation else ""
    return f"model {name}\n{declaration}equation\n  der(x) = -x;\n{annotation_line}end {name};\n"


#: model -> (source, regex of the one-line message; ``{f}`` is the file)
REFUSED = {
    "NominalZero": (_model("NominalZero", "  Real x(start = 1, fixed = true, nominal = 0);\n"),
                    r"^{f}:2: model NominalZero: 'x': the nominal value must be a positive finite number, not 0\.0$"),
    "NominalNegative": (_model("NominalNegative", "  Real x(start = 1, fixed = true, nominal = -2);\n"),
                        r"^{f}:2: model NominalNegative: 'x': the nominal value must be a positive finite number"),
    "NominalInf": (_model("NominalInf", "  Real x(start = 1, fixed = true, nominal = 1e999);\n"),
                   r"^{f}:2: model NominalInf: 'x': the nominal value must be a positive finite number, not inf"),
    "NominalName": (_model("NominalName", "  parameter Real s = 2;\n  Real x(start = 1, fixed = true, nominal = s);\n"),
                    r"^{f}:3: model NominalName: the nominal value of 'x' must be a literal number"),
    "IntervalZero": (_model("IntervalZero", annotation="experiment(StopTime = 1, Interval = 0)"),
                     r"^{f}: model IntervalZero: malformed experiment annotation: experiment Interval=0\.0 must be "
                     r"positive$"),
    "IntervalNegative": (_model("IntervalNegative", annotation="experiment(Interval = -0.1)"),
                         r"^{f}: model IntervalNegative: malformed experiment annotation: experiment Interval=-0\.1"),
    "StopBeforeStart": (_model("StopBeforeStart", annotation="experiment(StartTime = 2, StopTime = 1)"),
                        r"^{f}: model StopBeforeStart: malformed experiment annotation: experiment StopTime=1\.0 is "
                        r"before StartTime=2\.0$"),
    "StopBeforeZero": (_model("StopBeforeZero", annotation="experiment(StopTime = -1)"),
                       r"StopTime=-1\.0 is before StartTime=0\.0$"),
    "ToleranceZero": (_model("ToleranceZero", annotation="experiment(Tolerance = 0)"),
                      r"malformed experiment annotation: experiment Tolerance=0\.0 must be positive$"),
    "StopInf": (_model("StopInf", annotation="experiment(StopTime = 1e999)"),
                r"malformed experiment annotation: experiment StopTime=inf is not a finite number$"),
    "StopText": (_model("StopText", annotation='experiment(StopTime = "10")'),
                 r"malformed experiment annotation: StopTime must be a literal number$"),
    "UnknownArgument": (_model("UnknownArgument", annotation="experiment(StopTime = 1, Step = 0.1)"),
                        r"malformed experiment annotation: unknown argument 'Step'"),
}


@pytest.mark.parametrize("model", list(REFUSED))
def test_a_malformed_experiment_or_nominal_is_refused_in_one_line(tmp_path, model):
    assert_refused_in_one_line(tmp_path, model, *REFUSED[model], error=ModelicaBuildError)


@pytest.mark.parametrize("model", ["NominalZero", "IntervalZero"])
def test_the_cli_refuses_them_with_exit_2_and_writes_nothing(tmp_path, model):
    (tmp_path / "Lib").mkdir()
    (tmp_path / "Lib" / "package.mo").write_text("package Lib\nend Lib;\n")
    (tmp_path / "Lib" / f"{model}.mo").write_text("within Lib;\n" + REFUSED[model][0])
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "orchestrate.cli", "build", "--library", str(tmp_path / "Lib"),
                           "--model", f"Lib.{model}", "--out", str(out)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("wmr-cosim: error: ") and f"{model}.mo:" in lines[0], lines
    assert not list(out.glob("*.fmu"))


@pytest.mark.parametrize("value, ok", [(None, True), (1e-5, True), (3, True), (0.0, False), (-1.0, False),
                                       (math.nan, False), (math.inf, False), (True, False), ("1", False)])
def test_nominal_problem(value, ok):
    assert (nominal_problem(value) is None) == ok


@pytest.mark.parametrize("experiment, problem", [
    (Experiment(), None), (Experiment(0.0, 10.0, 0.1, 1e-6), None), (Experiment(stop_time=0.0), None),
    (Experiment(start_time=math.nan), "StartTime=nan is not a finite number"),
    (Experiment(interval=math.inf), "Interval=inf is not a finite number"),
    (Experiment(tolerance=True), "Tolerance=True is not a finite number"),
    (Experiment(interval=0.0), "Interval=0.0 must be positive"),
    (Experiment(tolerance=-1e-6), "Tolerance=-1e-06 must be positive"),
    (Experiment(start_time=5.0, stop_time=4.0), "StopTime=4.0 is before StartTime=5.0"),
])
def test_experiment_problems(experiment, problem):
    found = experiment.problems()
    assert (found == []) if problem is None else (problem in found[0]), found


def _decay(**state) -> ExplicitODE:
    t, x, u, p = ca.SX.sym("t"), ca.SX.sym("x", 1), ca.SX.sym("u", 0), ca.SX.sym("p", 0)
    return ExplicitODE(name="Test.Decay", description="", states=[Variable("x", start=1.0, **state)], inputs=[],
                       outputs=[Variable("x")], parameters=[], rhs=ca.Function("rhs", [t, x, u, p], [-x, x]))


@pytest.mark.parametrize("nominal", [0.0, -1.0, math.nan, math.inf, True])
def test_the_writer_refuses_a_bad_nominal(tmp_path, nominal):
    """An ExplicitODE built by hand (not through the front end) is checked again by the writer."""
    with pytest.raises(FMUBuildError, match=r"^Test\.Decay: 'x': the nominal value must be a"):
        write_me_fmu(_decay(nominal=nominal), tmp_path / "bad.fmu")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("experiment", [Experiment(interval=0.0), Experiment(start_time=1.0, stop_time=0.5),
                                        Experiment(tolerance=math.nan)])
def test_the_writer_refuses_a_malformed_experiment(tmp_path, experiment):
    ode = _decay()
    ode.experiment = experiment
    with pytest.raises(FMUBuildError, match=r"^Test\.Decay: malformed experiment: experiment "):
        write_me_fmu(ode, tmp_path / "bad.fmu")
    assert list(tmp_path.iterdir()) == []


#: Tolerances no FMU is built with: not positive, not finite, not a number (text, a bool).
BAD_TOLERANCES = [0.0, -1e-8, math.nan, math.inf, -math.inf, "1e-8", True, None]


@pytest.mark.parametrize("tolerance", BAD_TOLERANCES[:-1])
def test_the_writer_refuses_a_bad_tolerance(tmp_path, tolerance):
    """``write_me_fmu(tolerance=...)`` refuses what ``wrap_cosim`` refuses, with the same words (one check,
    :func:`~orchestrate.compiler.fmu_defaults.checked_tolerance`), before anything is written."""
    with pytest.raises(FMUBuildError, match=r"^Test\.Decay: the tolerance must be a positive number, not "
                                            + re.escape(repr(tolerance)) + "$"):
        write_me_fmu(_decay(), tmp_path / "bad.fmu", tolerance=tolerance)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("value, attribute, expected", [
    (1e-9, False, 1e-9), (1, False, 1.0), (np.float32(0.5), False, 0.5), ("1e-07", True, 1e-7), (" 2 ", True, 2.0)])
def test_checked_tolerance_accepts_a_positive_finite_number(value, attribute, expected):
    got = checked_tolerance(value, "M", attribute=attribute)
    assert type(got) is float and got == expected


@pytest.mark.parametrize("value", BAD_TOLERANCES)
def test_checked_tolerance_refuses_the_rest(value):
    with pytest.raises(FMUBuildError, match=r"^M: the tolerance must be a positive number, not "
                                            + re.escape(repr(value)) + "$"):
        checked_tolerance(value, "M")


@pytest.mark.parametrize("text", ["0", "-1e-8", "nan", "inf", "abc", "", "True"])
def test_checked_tolerance_refuses_bad_attribute_text(text):
    with pytest.raises(FMUBuildError, match=r"^M: DefaultExperiment tolerance must be a positive number, not "
                                            + re.escape(repr(text)) + "$"):
        checked_tolerance(text, "M", attribute=True)


# -- the four FMUs ---------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def partial_fmus(tmp_path_factory) -> dict[str, Path]:
    lib = tmp_path_factory.mktemp("partial")
    (lib / "Partial.mo").write_text(PARTIAL)
    out = tmp_path_factory.mktemp("partial_fmus")
    fmus = {v: out / f"Partial_{v}.fmu" for v in ("ME3", "ME2", "CS3", "CS2")}
    build_model(lib, "Partial", fmus)
    return fmus


def _root(path: Path) -> ET.Element:
    with zipfile.ZipFile(path) as archive:
        return ET.fromstring(archive.read("modelDescription.xml"))


def test_the_front_end_reads_the_experiment_and_the_nominals(tmp_path):
    (tmp_path / "Partial.mo").write_text(PARTIAL)
    ode = load_explicit_ode(tmp_path, "Partial")
    assert ode.experiment == Experiment(start_time=1.0, stop_time=3.0)     # the vendor argument skipped
    nominal = {v.name: v.nominal for v in (*ode.states, *ode.inputs, *ode.outputs, *ode.parameters)}
    assert nominal == {"x": 1e-3, "w": None, "u": 0.5, "y": 4.0, "k": 100.0}
    (tmp_path / "Plain.mo").write_text(_model("Plain"))
    assert load_explicit_ode(tmp_path, "Plain").experiment is None


@pytest.mark.parametrize("kind", ["ME3", "ME2", "CS3", "CS2"])
def test_each_fmu_carries_only_what_the_model_gives(partial_fmus, kind):
    """``startTime``/``stopTime`` as annotated, no ``stepSize`` in the ME FMUs (no Interval; the CS FMUs
    suggest :data:`COSIM_STEP`), the default tolerance (no Tolerance), and a ``nominal`` exactly on the
    Real variables that declare one; fmpy validates each FMU (schema, structure) without a problem."""
    path = partial_fmus[kind]
    assert validate_fmu(str(path)) == []
    md = fmpy.read_model_description(str(path), validate=True)
    ex = md.defaultExperiment
    assert (float(ex.startTime), float(ex.stopTime), float(ex.tolerance)) == (1.0, 3.0, DEFAULT_TOLERANCE)
    assert ex.stepSize is None if kind.startswith("ME") else float(ex.stepSize) == COSIM_STEP
    expected = {"x": 1e-3, "u": 0.5, "y": 4.0, "k": 100.0}
    declared = {v.name: float(v.nominal) for v in md.modelVariables if v.nominal is not None}
    assert declared == expected
    attributes = set(_root(path).find("DefaultExperiment").attrib)
    assert attributes == ({"startTime", "stopTime", "tolerance"} | ({"stepSize"} if kind.startswith("CS") else set()))


def _nominals_from_the_fmu(path: Path, kind: str, n: int) -> tuple[list[float], int]:
    """What the FMU's ``GetNominalsOfContinuousStates`` returns after initialization, and the status of a
    call with one state too few (must be an error: FMI says the count is the number of states)."""
    md = fmpy.read_model_description(str(path))
    unzipped = fmpy.extract(str(path))
    try:
        if kind == "ME2":
            fmu = FMU2Model(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.modelExchange.modelIdentifier)
            fmu.instantiate()
            fmu.setupExperiment()
            get = fmu.fmi2GetNominalsOfContinuousStates
        else:
            fmu = FMU3Model(guid=md.instantiationToken, unzipDirectory=unzipped,
                            modelIdentifier=md.modelExchange.modelIdentifier)
            fmu.instantiate()
            get = fmu.fmi3GetNominalsOfContinuousStates
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        values = (ctypes.c_double * n)()
        get(fmu.component, values, n)
        try:
            status = get(fmu.component, values, n - 1)
        except fmpy.fmi1.FMICallException as exc:
            status = exc.status
        fmu.terminate()
        fmu.freeInstance()
        return list(values), status
    finally:
        shutil.rmtree(unzipped, ignore_errors=True)


@pytest.mark.parametrize("kind", ["ME3", "ME2"])
def test_the_c_getter_returns_the_declared_nominals_in_the_state_order(partial_fmus, kind):
    """The states in the order the model description lists them (FMI 3: ``ContinuousStateDerivative``,
    FMI 2: ``Derivatives``): x (nominal 1e-3) and w (none: 1); CasADi's own getter returned 1 for both."""
    md = fmpy.read_model_description(str(partial_fmus[kind]))
    order = [d.variable.derivative.name for d in md.derivatives]
    values, short_status = _nominals_from_the_fmu(partial_fmus[kind], kind, len(order))
    assert dict(zip(order, values)) == {"x": 1e-3, "w": 1.0}
    assert short_status != 0
