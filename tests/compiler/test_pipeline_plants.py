"""The plant FMUs built by orchestrate.compiler.pipeline: validation, ME FMU vs the independent
numpy plants of reference_plants.py, parameters, directional derivatives, CS variants and the
incremental build."""

from __future__ import annotations

import re
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy.fmi3 import fmi3Float64
from fmpy.validation import validate_fmu
from scipy.integrate import solve_ivp

from fmu_testing import cs_run, me_held_inputs, me_instance, me_jacobian, open_fmu
from orchestrate.compiler.frontend import ModelicaBuildError
from orchestrate.compiler.pipeline import DEFAULT_MODELS, MODEL_KINDS, VARIANTS, build_all, models_of_kind
from reference_plants import PLANTS

REPO = Path(__file__).resolve().parents[2]

def _velocities(t):
    return {"v": 0.5 + 0.3 * np.sin(2.0 * t), "omega": 0.1 + 0.4 * np.cos(1.3 * t)}


def _torques(t):
    return {"tau_R": 0.4 + 0.3 * np.sin(3.0 * t), "tau_L": 0.2 + 0.3 * np.cos(2.0 * t)}


def _voltages(t):
    return {"V_R": 6.0 + 3.0 * np.sin(2.0 * t), "V_L": 4.0 + 4.0 * np.cos(1.5 * t)}


#: Smooth, time-varying inputs per plant and the simulated horizon (s).
INPUTS = {"Kinematic": (_velocities, 4.0), "RigidBody": (_torques, 2.0),
          "MotorDriven": (_voltages, 1.0), "MotorDrivenFlat": (_voltages, 1.0)}
RTOL, ATOL = 1e-10, 1e-12      # solve_ivp tolerances for both the FMU and the reference
#: solve_ivp's method for both the FMU and the reference: the motor plants' currents settle within
#: milliseconds (L/R), which limits DOP853's explicit steps by stability, not accuracy (7400 right-hand
#: sides for 0.5 s at rtol 1e-10). LSODA (ODEPACK: Adams, switched to BDF where the problem is stiff,
#: its steps in compiled code) takes a quarter of the CPU of scipy's BDF in Python here (0.05 against
#: 0.19 s for 0.5 s of MotorDriven) and meets BDF's reference within 4e-9. The same method on both
#: sides, each an independent integration at RTOL/ATOL: measured, the FMU is within 1.9e-12 of the
#: reference under the time-varying inputs and 9.2e-10 in the parameter test, against a bound of 1e-6.
METHOD = {"Kinematic": "DOP853", "RigidBody": "DOP853", "MotorDriven": "LSODA", "MotorDrivenFlat": "LSODA"}


@pytest.fixture(scope="module")
def fmus(built_fmus, tmp_path_factory):
    """``{(short, variant): OpenedFMU}`` of the project's build (fmus/)."""
    root = tmp_path_factory.mktemp("plant_fmus")
    return {(short, v): open_fmu(path, root / f"{short}_{v}")
            for short, paths in built_fmus.items() for v, path in paths.items()}


def _arr(values):
    values = [float(v) for v in values]
    return (fmi3Float64 * len(values))(*values)


def _simulate_me(fmu, short, params=None, t_end=None, n_out=41):
    """Outputs of the ME FMU on a grid, its derivatives integrated by solve_ivp (``METHOD[short]``)."""
    _, _, _, defaults, states, inputs, outputs = PLANTS[short]
    u_of, horizon = INPUTS[short]
    t_end = horizon if t_end is None else t_end
    grid = np.linspace(0.0, t_end, n_out)
    u_vr = [fmu.vr[n] for n in inputs]
    with me_instance(fmu, start=params) as model:
        nx = len(states)
        x0 = (fmi3Float64 * nx)()
        model.getContinuousStates(x0, nx)

        def set_point(t, x):
            model.setTime(float(t))
            model.setFloat64(u_vr, [u_of(t)[n] for n in inputs])
            model.setContinuousStates(_arr(x), nx)

        def f(t, x):
            set_point(t, x)
            xdot = (fmi3Float64 * nx)()
            model.getContinuousStateDerivatives(xdot, nx)
            return np.array(xdot[:])

        sol = solve_ivp(f, (0.0, t_end), np.array(x0[:]), method=METHOD[short], t_eval=grid,
                        rtol=RTOL, atol=ATOL)
        assert sol.success, sol.message
        rows = []
        for t, x in zip(grid, sol.y.T):
            set_point(t, x)
            rows.append(model.getFloat64([fmu.vr[n] for n in outputs]))
    return np.array(rows)


def _simulate_reference(short, params=None, t_end=None, n_out=41):
    _, rhs, out, defaults, states, inputs, _ = PLANTS[short]
    p = dict(defaults, **(params or {}))
    u_of, horizon = INPUTS[short]
    t_end = horizon if t_end is None else t_end
    grid = np.linspace(0.0, t_end, n_out)

    def u(t):
        return np.array([u_of(t)[n] for n in inputs])

    sol = solve_ivp(lambda t, x: rhs(t, x, u(t), p), (0.0, t_end), np.zeros(len(states)),
                    method=METHOD[short], t_eval=grid, rtol=RTOL, atol=ATOL)
    assert sol.success, sol.message
    return np.array([out(t, x, u(t), p) for t, x in zip(grid, sol.y.T)])


def test_every_built_fmu_validates_without_problems(built_fmus):
    assert set(PLANTS) <= set(built_fmus)
    for short, paths in built_fmus.items():
        assert set(paths) == set(VARIANTS)
        for variant, path in paths.items():
            assert path.is_file()
            assert validate_fmu(str(path)) == [], (short, variant)


@pytest.mark.parametrize("short", list(PLANTS))
def test_me_fmu_matches_the_reference_plant_under_time_varying_inputs(fmus, short):
    fmu_y = _simulate_me(fmus[(short, "ME3")], short)
    ref_y = _simulate_reference(short)
    # Two independent integrations at rtol 1e-10 / atol 1e-12 over <= 4 s: their
    # difference is ~1e-9; the brief's bound is 1e-6.
    assert np.abs(fmu_y - ref_y).max() <= 1e-6
    assert np.abs(ref_y).max() > 0.1   # the inputs do move the plant


def _changed(name: str, value: float) -> float:
    return 0.05 if name == "d" else 1.25 * value   # d defaults to 0: move the COM 5 cm ahead


@pytest.mark.parametrize("short", ["RigidBody", "MotorDriven"])
def test_each_parameter_start_value_changes_the_result_as_the_reference_says(fmus, short):
    defaults = PLANTS[short][3]
    t_end = 0.5
    base_ref = _simulate_reference(short, t_end=t_end, n_out=11)
    for name, value in defaults.items():
        params = {name: _changed(name, value)}
        fmu_y = _simulate_me(fmus[(short, "ME3")], short, params=params, t_end=t_end, n_out=11)
        ref_y = _simulate_reference(short, params=params, t_end=t_end, n_out=11)
        effect = np.abs(ref_y - base_ref).max()
        assert effect > 1e-5, f"{name}: the reference barely depends on it ({effect:.2e})"
        assert np.abs(fmu_y - ref_y).max() <= 1e-6 * max(1.0, effect), name


@pytest.mark.parametrize("short", list(PLANTS))
def test_directional_derivatives_give_the_finite_difference_jacobian(fmus, short):
    _, _, _, _, states, inputs, outputs = PLANTS[short]
    fmu = fmus[(short, "ME3")]
    rng = np.random.default_rng(11)
    x = rng.uniform(-1.0, 1.0, len(states))
    u = {n: float(rng.uniform(-3.0, 3.0)) for n in inputs}
    unknowns = [f"der({s})" for s in states] + outputs
    knowns = states + inputs
    jac = me_jacobian(fmu, 0.3, x, u, unknowns=unknowns, knowns=knowns)
    fd = me_jacobian(fmu, 0.3, x, u, unknowns=unknowns, knowns=knowns, fd_step=1e-6)
    # central differences: truncation ~h^2 |f'''| and round-off ~eps |f| / h ~ 1e-10 |f|;
    # compare each row relative to its largest entry (der(i) rows are ~1e3 larger).
    scale = np.maximum(np.abs(fd).max(axis=1, keepdims=True), 1e-8)
    assert (np.abs(jac - fd) / scale).max() <= 1e-5
    assert np.abs(jac).max() > 0.1


#: The CS test's communication points: 10 ms steps over 0.5 s.
CS_GRID = np.linspace(0.0, 0.5, 51)


@pytest.fixture(scope="module")
def held_reference(fmus):
    """``held_reference(short)``: the CS test's reference for the plant ``short``, integrated on first use
    and read-only; it does not depend on the CS variant, so its CS3 and CS2 FMUs are held to one run."""
    cache: dict[str, np.ndarray] = {}

    def get(short: str) -> np.ndarray:
        if short not in cache:
            cache[short] = me_held_inputs(fmus[(short, "ME3")], CS_GRID, INPUTS[short][0], outputs=PLANTS[short][6])
            cache[short].setflags(write=False)
        return cache[short]

    return get


@pytest.mark.parametrize("short", list(PLANTS))
@pytest.mark.parametrize("variant", ["CS3", "CS2"])
def test_cosim_fmus_agree_with_solve_ivp_on_the_me_fmu(fmus, held_reference, short, variant):
    # the reference: scipy's DOP853 (rtol 1e-12) on the ME FMU's derivatives, the inputs held over each
    # 10 ms communication step as the CS FMU holds them; the CS FMU at its default tolerance
    u_of, _ = INPUTS[short]
    outputs = PLANTS[short][6]
    grid = CS_GRID
    me = held_reference(short)
    cs = cs_run(fmus[(short, variant)], grid, u_of, outputs=outputs)
    # DEFAULT_TOLERANCE 1e-9 per step: measured <= 1.3e-10 of each output's range (the motor plants'
    # currents; 1.2e-13 with 1e-12 passed, the reference's floor); 1e-8 of the range is the project's bound
    scale = np.maximum(np.ptp(me, axis=0), 1e-12)
    assert (np.abs(cs - me) / scale).max() <= 1e-8
    assert np.abs(cs - cs[0]).max() > 1e-3


def _stamps(out: Path) -> dict[str, int]:
    return {p.name: p.stat().st_mtime_ns for p in sorted(out.glob("*.fmu"))}


def _copies_of_the_me_fmu(monkeypatch) -> list[str]:
    """Replace the pipeline's ME2 and CS wrappers by a copy of the staged ME3 FMU; return the log of
    the variants so written (``"ME2"``, ``"CS3"``, ``"CS2"``, one per call, in the order called).

    The incremental-build test checks ``build_all``'s bookkeeping (which model it rebuilds, its
    records, the staging and the atomic moves of all four files); the variants' content does not
    enter it. The wrappers' gcc runs (1.3 CPU-s of each of the six model builds here) are
    tested where their content is: test_cosim_wrap.py, test_me2_wrap.py, and every default model's real
    four FMUs from ``build_all`` (``built_fmus``, validated above). The front end and the ME3 writer
    stay real: the syntax error below is the front end's, the ME3 FMU the writer's."""
    from orchestrate.compiler import pipeline

    written: list[str] = []

    def copy(me3: Path, out_path: Path, *, fmi_version: int | None = None, **_kwargs) -> Path:
        written.append("ME2" if fmi_version is None else f"CS{fmi_version}")
        assert zipfile.is_zipfile(me3) and out_path.parent == me3.parent   # the staged ME3, in the staging folder
        shutil.copyfile(me3, out_path)
        return out_path

    monkeypatch.setattr(pipeline, "wrap_me2", copy)
    monkeypatch.setattr(pipeline, "wrap_cosim", copy)
    return written


#: The files of modelica/WMR that Kinematic and RigidBody are built from (their records' sources) and the
#: package.order beside them: the incremental-build test copies these only, as the front end parses every
#: file of the library it is given (0.2 CPU-s for these 18, 0.8 for all 50 of WMR, at each of the six builds).
INCREMENTAL_FILES = ("package.mo", "package.order", "Units.mo", "Plants/package.mo", "Plants/package.order",
                     "Plants/Kinematic.mo", "Plants/RigidBody.mo", "Plants/BaseClasses/package.mo",
                     "Plants/BaseClasses/package.order", "Plants/BaseClasses/BodyOutputs.mo",
                     "Plants/BaseClasses/BodyParameters.mo", "Components/package.mo", "Components/package.order",
                     "Components/DiffDriveBody.mo", "Components/TorqueSource.mo", "Interfaces/package.mo",
                     "Interfaces/package.order", "Interfaces/Flange.mo")


def test_incremental_build_skips_unchanged_models_and_rebuilds_touched_ones(tmp_path, monkeypatch):
    src, out = tmp_path / "modelica", tmp_path / "fmus"
    for rel in INCREMENTAL_FILES:
        (src / "WMR" / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(REPO / "modelica" / "WMR" / rel, src / "WMR" / rel)
    models = {"Kinematic": "WMR.Plants.Kinematic", "RigidBody": "WMR.Plants.RigidBody"}
    wrapped = _copies_of_the_me_fmu(monkeypatch)
    messages: list[str] = []
    first = build_all(src, out, models=models, progress=messages.append)
    assert wrapped == ["ME2", "CS3", "CS2"] * 2             # every variant of both models, through the wrappers
    assert set(first) == set(models)
    assert all(re.fullmatch(r"building (Kinematic|RigidBody) \.\.\. \d+\.\d s", m) for m in messages)
    before = _stamps(out)
    assert len(before) == 2 * len(VARIANTS)

    messages.clear()
    assert build_all(src, out, models=models, progress=messages.append) == first
    assert messages == ["Kinematic up to date", "RigidBody up to date"]
    assert _stamps(out) == before

    # a changed source rebuilds only the models that depend on it
    kin = src / "WMR" / "Plants" / "Kinematic.mo"
    kin.write_text(kin.read_text() + "\n// edited\n")
    messages.clear()
    build_all(src, out, models=models, progress=messages.append)
    assert messages[0].startswith("building Kinematic") and messages[1] == "RigidBody up to date"
    after = _stamps(out)
    assert all(after[n] != before[n] for n in after if n.startswith("Kinematic"))
    assert all(after[n] == before[n] for n in after if n.startswith("RigidBody"))

    # force rebuilds regardless
    messages.clear()
    build_all(src, out, models={"Kinematic": models["Kinematic"]}, force=True,
              progress=messages.append)
    assert len(messages) == 1 and messages[0].startswith("building Kinematic")

    # a missing FMU rebuilds its model
    (out / "RigidBody_CS2.fmu").unlink()
    messages.clear()
    build_all(src, out, models=models, progress=messages.append)
    assert messages[1].startswith("building RigidBody") and (out / "RigidBody_CS2.fmu").is_file()

    # an error leaves the previous FMUs untouched and nothing half-written
    before = _stamps(out)
    kin.write_text(kin.read_text().replace("der(theta) = omega;", "der(theta) = omega +;"))
    with pytest.raises(ModelicaBuildError, match=r"Kinematic\.mo:\d+:\d+: syntax error"):
        build_all(src, out, models=models)
    assert _stamps(out) == before
    assert sorted(p.name for p in out.iterdir()) == sorted([*before, ".build"])

    # ... also when the failure comes after the ME FMU was written (staged, then discarded)
    kin.write_text(kin.read_text().replace("der(theta) = omega +;", "der(theta) = omega;"))
    from orchestrate.compiler import pipeline
    from orchestrate.compiler.fmu_writer import FMUBuildError

    def failing_wrap(*args, **kwargs):
        raise FMUBuildError("simulated failure")

    monkeypatch.setattr(pipeline, "wrap_cosim", failing_wrap)
    with pytest.raises(FMUBuildError, match="simulated failure"):
        build_all(src, out, models=models)
    assert _stamps(out) == before
    assert sorted(p.name for p in out.iterdir()) == sorted([*before, ".build"])
    monkeypatch.undo()
    _copies_of_the_me_fmu(monkeypatch)
    messages.clear()
    build_all(src, out, models=models, progress=messages.append)   # the failed model is rebuilt
    assert messages[0].startswith("building Kinematic") and messages[1] == "RigidBody up to date"


def test_the_kind_of_each_default_model_matches_its_fmus_causalities(built_fmus):
    """``MODEL_KINDS`` (derived from the Modelica package) against what the built FMUs expose: a plant
    takes commands and gives the pose, the controller takes the pose, the closed loop takes nothing, a
    component of the split plant gives no pose (so callers asking ``models_of_kind`` get the right set)."""
    from fmpy import read_model_description

    assert set(MODEL_KINDS) == set(DEFAULT_MODELS) == set(built_fmus)
    assert set(MODEL_KINDS.values()) == {"plant", "closed loop", "controller", "component"}
    pose = {"x", "y", "theta"}
    for short, kind in MODEL_KINDS.items():
        md = read_model_description(str(built_fmus[short]["ME3"]))
        inputs = {v.name for v in md.modelVariables if v.causality == "input"}
        outputs = {v.name for v in md.modelVariables if v.causality == "output"}
        expected = {"plant": bool(inputs) and pose <= outputs and not pose & inputs,
                    "controller": pose <= inputs and not pose & outputs,
                    "closed loop": not inputs and pose <= outputs,
                    "component": bool(inputs) and bool(outputs)}[kind]
        assert expected, (short, kind, sorted(inputs), sorted(outputs))
    assert list(models_of_kind("plant", "component")) == [s for s in DEFAULT_MODELS
                                                          if MODEL_KINDS[s] in ("plant", "component")]


@pytest.mark.parametrize("kinds", [(), ("plants",), ("plant", "")])
def test_models_of_kind_refuses_no_kind_or_an_unknown_one(kinds):
    with pytest.raises(ModelicaBuildError, match="unknown model kind"):
        models_of_kind(*kinds)
