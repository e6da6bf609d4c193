"""``<ModelStructure>`` dependencies of every FMU variant (ME3, ME2, CS3, CS2), by the FMI rules.

CasADi's export listed only states and inputs (the closed loop's ``delta_d(t)`` depended on
"nothing", InitialUnknowns on no parameter). orchestrate.compiler.dependencies computes the
lists from the Jacobian sparsity of CasADi's serialized model; here they are checked

* by perturbation (tests/dependency_testing.py): a known left out never changes the unknown
  (ME2 in test_me2_wrap.py);
* against an independent structural reference, the Jacobian sparsity of the front end's
  ``ExplicitODE.rhs`` (not the FMU's oracle), restricted to each variant's knowns;
* on a synthetic model with direct feedthrough (none of the project's plants has any),
  where every list is known by hand.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from orchestrate.compiler.cosim_wrap import wrap_cosim
from orchestrate.compiler.fmu_writer import write_me_fmu
from orchestrate.compiler.me2_wrap import wrap_me2
from orchestrate.compiler.ode import ExplicitODE, Variable
from orchestrate.compiler.pipeline import DEFAULT_MODELS

from default_odes import default_odes
from dependency_testing import check_cs_runtime, check_initial, check_me_runtime, listed_dependencies, test_plant

MODELICA_DIR = Path(__file__).resolve().parents[2] / "modelica"
MODELS = list(DEFAULT_MODELS)
VARIANTS = ("ME3", "ME2", "CS3", "CS2")
#: Outputs constant between events (mode flags): a perturbation of a known need not move them.
PIECEWISE_CONSTANT = {"MotorDrivenFriction": ("stuck_R", "stuck_L"),
                      # sampled and held: the start values until the first sample, after the initialization
                      "DixonController": ("v", "omega", "w", "z1", "z2", "zd1", "zd2", "delta_d", "V")}


def _check_variant(fmu, variant: str, seed: int = 7) -> tuple[dict[str, set[str]], dict[str, set[str]]]:
    """Perturbation checks of one FMU: (run-time seen, initialization seen)."""
    rng = np.random.default_rng(seed)
    fmi3 = variant.endswith("3")  # parameters are run-time knowns in FMI 3 only
    plant = test_plant(fmu)
    # each perturbation re-initializes: reset the one instance (fmi2Reset/fmi3Reset, what a sweep's
    # worker does, tests/studies/test_sweep.py) rather than load the library anew each time (fmpy's
    # function loading was half of these checks' CPU). A reset that kept a perturbed value would show as
    # a known changing what it should not (a failure); the checks below that a listed known does move
    # its unknown (delta_d's time, w_R's r and L, every feedthrough list) fail if a start value is lost.
    plant.keep_instance = True
    runtime = (check_me_runtime if variant.startswith("ME") else check_cs_runtime)(plant, rng, parameters=fmi3)
    return runtime, check_initial(plant, rng, PIECEWISE_CONSTANT.get(Path(fmu).name.rsplit("_", 1)[0], ()))


@pytest.mark.parametrize("variant", ["ME3", "CS3", "CS2"])
@pytest.mark.parametrize("model", MODELS)
def test_dependencies_list_every_known_that_changes_an_unknown(built_fmus, model, variant):
    """ME3 through FMI 3 ME calls (time, states, inputs, parameters); CS3/CS2 at communication points
    (time, inputs and, FMI 3, parameters); InitialUnknowns (inputs, exact start values, start time)."""
    runtime, _ = _check_variant(built_fmus[model][variant], variant)
    md = read_model_description(str(built_fmus[model][variant]))
    listed = dict(zip(*listed_dependencies(md.outputs)))
    if model == "KinematicClosedLoop":  # delta_d = f(t): the time is listed (CasADi omitted it) and moves it
        assert "time" in listed["delta_d"] and "time" in runtime["delta_d"]
    if model == "RigidBody" and variant.endswith("3"):  # w_R = (v + L omega)/r: parameters are knowns
        assert {"r", "L"} <= runtime["w_R"] and {"r", "L"} <= listed["w_R"]
    if model == "RigidBody" and variant == "CS2":  # FMI 2: no parameters; the states are not knowns in CS
        assert listed["w_R"] == set()


def _raw_structure(fmu) -> ET.Element:
    with zipfile.ZipFile(fmu) as archive:
        return ET.fromstring(archive.read("modelDescription.xml")).find("ModelStructure")


def _deps(md, attr: str) -> dict[str, set[str]]:
    return dict(zip(*listed_dependencies(getattr(md, attr))))


def _rhs_sparsity(ode: ExplicitODE) -> dict[str, set[str]]:
    """``{unknown: knowns}`` from the Jacobian sparsity of ``ode.rhs`` (t, x, u, p) -> (xdot, y)."""
    f = ode.rhs
    known_names = [["time"], [v.name for v in ode.states], [v.name for v in ode.inputs],
                   [v.name for v in ode.parameters]]
    unknown_names = [[f"der({v.name})" for v in ode.states], [v.name for v in ode.outputs]]
    deps = {name: set() for names in unknown_names for name in names}
    for i, knowns in enumerate(known_names):
        for o, unknowns in enumerate(unknown_names):
            if not knowns or not unknowns:
                continue
            pattern = np.array(ca.DM(f.sparsity_jac(i, o), 1)) != 0
            for r, c in zip(*np.nonzero(pattern)):
                deps[unknowns[r]].add(knowns[c])
    if ode.events is not None:  # a discrete output is its update (fmu_writer): what it depends on at an event
        shown = [v for v in ode.events.observed if v.output]
        for i, knowns in enumerate(known_names):
            if not knowns or not shown:
                continue
            pattern = np.array(ca.DM(ode.events.update.sparsity_jac(i, 0), 1)) != 0
            for v in shown:
                deps.setdefault(v.name, set()).update(knowns[c] for c in np.nonzero(pattern[v.index])[0])
    return deps


@pytest.fixture(scope="module")
def odes(tmp_path_factory):
    """The front end's ExplicitODE of every default model (loaded once per run, tests/default_odes.py)."""
    return default_odes(tmp_path_factory)


@pytest.mark.parametrize("model", MODELS)
def test_lists_are_the_model_sparsity_restricted_to_each_variants_knowns(built_fmus, odes, model):
    """Every list is the structural dependency of the front end's rhs (an independent reference),
    restricted to the knowns of the variant's FMI version and interface; no dependenciesKind."""
    ode, md = odes[model], {v: read_model_description(str(built_fmus[model][v])) for v in VARIANTS}
    reference = _rhs_sparsity(ode)
    states = {v.name for v in ode.states}
    inputs = {v.name for v in ode.inputs}
    parameters = {v.name for v in ode.parameters}
    exact = {v.name for v in md["ME3"].modelVariables if v.initial == "exact"}
    knowns = {  # Outputs (and derivatives) of each variant, InitialUnknowns of all of them
        "ME3": {"time"} | states | inputs | parameters,  # FMI 3.0.2, Table 24
        "ME2": {"time"} | states | inputs,               # FMI 2.0, 2.2.8
        "CS3": {"time"} | inputs | parameters,           # no states in Co-Simulation
        "CS2": {"time"} | inputs,
        "initial": {"time"} | inputs | exact,
    }
    for variant in VARIANTS:
        for element in _raw_structure(built_fmus[model][variant]).iter():
            assert element.get("dependenciesKind") is None, (variant, element.attrib)
        runtime = _deps(md[variant], "outputs") | _deps(md[variant], "derivatives")
        assert set(runtime) == {v.name for v in md[variant].modelVariables if v.causality == "output"} | (
            {f"der({s})" for s in states} if variant.startswith("ME") else set())
        for name, deps in runtime.items():
            assert deps == reference[name] & knowns[variant], (variant, name)
        for name, deps in _deps(md[variant], "initialUnknowns").items():
            assert deps == reference[name] & knowns["initial"], (variant, name)
    # the ME3 lists hold what CasADi listed (states and inputs), and more
    me3 = _deps(md["ME3"], "outputs")
    if model == "KinematicClosedLoop":
        assert me3["delta_d"] == {"time", "alpha0", "alpha1", "delta_min"}
    if model == "Kinematic":
        assert _deps(md["ME3"], "initialUnknowns") == {"der(x)": {"theta", "v"}, "der(y)": {"theta", "v"},
                                                       "der(theta)": {"omega"}}


# --------------------------------------------------------------------------------------
# A synthetic model with direct feedthrough, time and parameters
# --------------------------------------------------------------------------------------


def _feedthrough_ode() -> ExplicitODE:
    """q' = -a q + u1; outputs q (a state), y1 = q + b u1 (feedthrough), y2 = t u2 (time, feedthrough),
    y3 = a b (parameters only)."""
    t, x, u, p = ca.SX.sym("t"), ca.SX.sym("x", 1), ca.SX.sym("u", 2), ca.SX.sym("p", 2)
    q, a, b = x[0], p[0], p[1]
    return ExplicitODE(
        name="Test.Feedthrough", description="Direct feedthrough, time and parameters",
        states=[Variable("q", "m", "state", 0.5)],
        inputs=[Variable("u1", "m/s", "rate and feedthrough", 0.2), Variable("u2", "1", "feedthrough", -0.4)],
        outputs=[Variable("q", "m", "state"), Variable("y1", "", "q + b u1"), Variable("y2", "", "t u2"),
                 Variable("y3", "", "a b")],
        parameters=[Variable("a", "1/s", "decay rate", 0.7), Variable("b", "s", "feedthrough gain", 1.5)],
        rhs=ca.Function("rhs", [t, x, u, p], [-a * q + u[0], ca.vertcat(q, q + b * u[0], t * u[1], a * b)]),
        time_dependent=True)


@pytest.fixture(scope="module")
def feedthrough(tmp_path_factory):
    root = tmp_path_factory.mktemp("feedthrough")
    objects = root / ".objects"   # the gcc objects shared as wmr-cosim build shares them
    me = write_me_fmu(_feedthrough_ode(), root / "ft_ME3.fmu", object_cache=objects)
    return {"ME3": me, "ME2": wrap_me2(me, root / "ft_ME2.fmu", object_cache=objects),
            "CS3": wrap_cosim(me, root / "ft_CS3.fmu", fmi_version=3, object_cache=objects),
            "CS2": wrap_cosim(me, root / "ft_CS2.fmu", fmi_version=2, object_cache=objects)}


@pytest.mark.parametrize("variant", VARIANTS)
def test_feedthrough_model_lists(feedthrough, variant):
    fmu = feedthrough[variant]
    assert validate_fmu(str(fmu)) == []
    md = read_model_description(str(fmu))
    outputs = {
        "ME3": {"q": {"q"}, "y1": {"q", "u1", "b"}, "y2": {"time", "u2"}, "y3": {"a", "b"}},
        "ME2": {"q": {"q"}, "y1": {"q", "u1"}, "y2": {"time", "u2"}, "y3": set()},
        "CS3": {"q": set(), "y1": {"u1", "b"}, "y2": {"time", "u2"}, "y3": {"a", "b"}},
        "CS2": {"q": set(), "y1": {"u1"}, "y2": {"time", "u2"}, "y3": set()},
    }[variant]
    assert _deps(md, "outputs") == outputs
    initial = {"y1": {"q", "u1", "b"}, "y2": {"time", "u2"}, "y3": {"a", "b"}}
    if variant.startswith("ME"):
        assert _deps(md, "derivatives") == {"der(q)": {"q", "u1", "a"} if variant == "ME3" else {"q", "u1"}}
        initial["der(q)"] = {"q", "u1", "a"}
    assert _deps(md, "initialUnknowns") == initial
    runtime, at_init = _check_variant(fmu, variant)
    for name, deps in outputs.items():  # every listed known is seen to move the output
        assert runtime[name] == deps, (name, runtime[name])
    assert at_init == initial
