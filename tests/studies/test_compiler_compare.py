"""The project's FMUs against rumoca, an independent Modelica compiler (orchestrate.studies.compiler_compare).

rumoca (Rust, from PyPI) parses and integrates the library's source itself, so these tests check
the project's compiler and its event-aware open-loop path against something the project did not
make: every WMR model (the friction plant with its stick-slip events among them) agrees inside the
1e-6 tube, rumoca itself matches closed-form solutions (also with inputs held over each step), the
friction plant's distance agrees between rumoca, fmpy's CVode (ME3), fmpy's doStep (CS2) and the
project, a parameter off by 1e-4 or an input evaluated differently on one side fails, a user's
library (package folder or single file) is compared too -- also beside a folder that redefines
its classes -- and the CLI writes toolchain.json with the issue's schema and exits 0/1/2.
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import fmpy
import numpy as np
import pytest
import rumoca

from orchestrate.cli.compare_toolchain import _compiler_named, cli_compare_toolchain
from orchestrate.compiler.pipeline import DEFAULT_MODELS, models_of_kind
from orchestrate.controllers.dixon.gains import DixonGains
from orchestrate.errors import UsageError, WmrCosimError
from orchestrate.studies import compiler_compare as cc
from orchestrate.studies import toolchains
from orchestrate.studies.toolchains import BackendError, BackendUnavailable, InputSignal, wrapper_source
from orchestrate.studies.toolchains.rumoca_backend import grid_rows, RumocaBackend

USER_LIB = Path(__file__).parent / "data" / "UserLib"
FRICTION = "WMR.Plants.MotorDrivenFriction"
#: 6 s of the default 10 s keep every event of the friction cases (the right wheel sticks at 3.9 s
#: and breaks away at 5.7 s, the left one reverses through a stick at 4.65 s) at 3/5 of the cost
WMR_STOP_TIME = 6.0


@pytest.fixture(scope="module")
def wmr_report(built_fmus):
    """The default comparison (every WMR model, every case), once for the assertions below."""
    return cc.compare_with_compiler("rumoca", out_dir=None, plots=False, stop_time=WMR_STOP_TIME)


def _me_deviation(verdict) -> float:
    """The largest deviation of an ME3 comparison over the signal's range."""
    return max(s.max_abs_deviation * r.rel_tol / s.tube_width
               for k, r in verdict.comparisons.items() if k.endswith("ME3") for s in r.signals)


def test_all_wmr_models_agree_with_rumoca(wmr_report):
    assert list(wmr_report.models) == list(cc.WMR_CASES) and len(wmr_report.models) == 10
    assert wmr_report.passed, wmr_report.summary_line()
    for name, verdict in wmr_report.models.items():
        # measured: ME <= 3.3e-8 of the range (KinematicClosedLoop's parameter case), CS <= 9.8e-10
        # (the error-controlled doStep at the FMUs' tolerance 1e-9; the fixed 1 ms RK4 it replaced
        # was 9e-6 off on the armature currents, 3.6e-5 on the friction plant)
        assert _me_deviation(verdict) < 1e-7, (name, _me_deviation(verdict))
        assert verdict.max_rel_deviation < 1e-7, (name, verdict.max_rel_deviation)
        assert any(k.endswith("CS3") for k in verdict.comparisons), name
        outputs = {s.name for r in verdict.comparisons.values() for s in r.signals}
        assert len(outputs) >= 3, name
    # the time-varying and parameter cases ran, on CS too (both sides hold the inputs over a step)
    kin = wmr_report.models["WMR.Plants.Kinematic"].comparisons
    assert set(kin) == {"constant/ME3", "constant/CS3", "varying/ME3", "varying/CS3"}
    assert "parameters/CS3" not in wmr_report.models["WMR.Examples.KinematicClosedLoop"].comparisons


def test_the_default_set_has_every_built_model(wmr_report):
    """Every plant the build makes (DEFAULT_MODELS) is compared by default, the friction plant --
    the one model with events -- among them. (The controller FMU WMR.Control.DixonController is no
    plant driven by held inputs: tests/controllers/test_controller_fmu.py checks it against the C kernel.)"""
    compared = models_of_kind("plant", "closed loop", "component")
    assert len(compared) == len(DEFAULT_MODELS) - 1 and set(compared.values()) <= set(wmr_report.models)
    assert FRICTION in wmr_report.models and wmr_report.models[FRICTION].passed
    assert wmr_report.settings["inputs"].startswith("u(i*step) held")


def test_the_friction_cases_go_through_their_events(wmr_report):
    """The friction plant's comparison is not vacuous: in rumoca's run (the reference, not the
    project's) the wheels break away, stick again and reverse, and the project follows each."""
    verdict = wmr_report.models[FRICTION]
    for key in ("varying/ME3", "parameters/ME3"):
        sig = {s.name: s for s in verdict.comparisons[key].signals}
        ref = {n: sig[n].tube.ref_values for n in ("stuck_R", "stuck_L", "w_L")}
        assert ref["stuck_R"][0] == 1                                     # held at rest at the start...
        assert np.count_nonzero(np.diff(ref["stuck_R"])) >= 3            # ...breaks away, sticks, breaks away
        assert np.count_nonzero(np.diff(ref["stuck_L"])) >= 3            # breaks away, sticks on reversal
        assert ref["w_L"].min() < -1.0 < 1.0 < ref["w_L"].max()          # and turns both ways
        for name in ("stuck_R", "stuck_L"):                               # the project's flags: the same
            assert np.array_equal(sig[name].values, sig[name].tube.ref_values), (key, name)
        assert max(s.max_abs_deviation * 1e-6 / s.tube_width for s in sig.values()) < 1e-8, key


def _on_grid(time: np.ndarray, stop_time: float, step: float) -> np.ndarray:
    """Rows of an fmpy record at ``i * step`` (the last one at an event's instant)."""
    return grid_rows(np.asarray(time, dtype=float), stop_time, step)


@pytest.fixture(scope="module")
def friction_issue_runs(built_fmus):
    """The issue's run (1 V on each motor, 10 s): rumoca, the project's side of the comparison,
    fmpy's CVode on the ME3 FMU and fmpy on the CS2 FMU. fmpy is a second importer the project did
    not write: CVode (BDF with its own root finding on the event indicators) at rtol 1e-10."""
    case = cc.CheckCase("issue", {"V_R": InputSignal(1.0), "V_L": InputSignal(1.0)})
    me3, cs2 = (cc.PROJECT_FMU_DIR / f"MotorDrivenFriction_{v}.fmu" for v in ("ME3", "CS2"))
    _, outputs = cc._fmu_interface(me3)
    ref = RumocaBackend().simulate(cc.PROJECT_LIBRARY, FRICTION, outputs, inputs=case.inputs, parameters=None,
                                   stop_time=10.0, step=0.01, rtol=cc.REF_RTOL, atol=cc.REF_ATOL, hold=True)
    _, project = cc.run_fmu(me3, case, 10.0, 0.01)
    runs = {"rumoca": ref.signals, "project": project}
    for name, path, kind, extra in (("fmpy ME3", me3, "ModelExchange", {"solver": "CVode", "relative_tolerance": 1e-10}),
                                    ("fmpy CS2", cs2, "CoSimulation", {})):
        res = fmpy.simulate_fmu(str(path), fmi_type=kind, stop_time=10.0, output_interval=0.01,
                                start_values={"V_R": 1.0, "V_L": 1.0}, output=outputs, **extra)
        rows = _on_grid(res["time"], 10.0, 0.01)
        runs[name] = {k: np.asarray(res[k], dtype=float)[rows] for k in outputs}
    return runs


def test_the_friction_plant_travels_as_far_in_every_importer(friction_issue_runs):
    """The issue's symptom: the project's side never left x = 0 while rumoca and fmpy travelled
    0.877 m. Now all four agree. Tolerances: the ME tube (1e-6 of each signal's range) for the
    project's ME3 and fmpy's CVode run, both error-controlled (measured 8e-10 and 1.6e-9); the CS
    tube too for the CS2 FMU, its doStep error-controlled at the FMU's tolerance 1e-9 (its fixed 1 ms
    RK4 was 7e-6 off, on the armature currents, before)."""
    runs = friction_issue_runs
    ref = runs["rumoca"]
    assert ref["x"][-1] == pytest.approx(0.8767, abs=1e-4)         # the issue's 0.877 m, by rumoca
    assert ref["stuck_R"][0] == 1 and not ref["stuck_R"][1:].any()  # broke away within the first step
    for name, tol in (("project", 1e-6), ("fmpy ME3", 1e-6), ("fmpy CS2", 1e-6)):
        assert runs[name]["x"][-1] == pytest.approx(ref["x"][-1], rel=tol), name
        for k, y in runs[name].items():
            scale = max(np.ptp(ref[k]), 1e-9 / tol)
            assert np.max(np.abs(y - ref[k])) <= tol * scale, (name, k)


def test_rumoca_holds_inputs_exactly():
    """The wrapper's hold against the closed form of the unicycle under inputs held over each step:
    on [t_i, t_i + h] theta grows by w_i h, x by v_i/w_i (sin theta_(i+1) - sin theta_i), y by
    -v_i/w_i (cos theta_(i+1) - cos theta_i). Measured 2e-14 (rumoca stops at each sample's time
    event); the hold against the continuous input would be off by 1e-3. The grid row is the one
    after the event: v = v(t_i), not v(t_(i-1))."""
    v, w = InputSignal(0.3, 0.1, 1.0), InputSignal(0.2, 0.3, 0.5)
    h, n = 0.01, 500
    run = RumocaBackend().simulate(cc.PROJECT_LIBRARY, "WMR.Plants.Kinematic", ["x", "y", "theta", "v"],
                                   inputs={"v": v, "omega": w}, parameters=None, stop_time=n * h, step=h,
                                   rtol=cc.REF_RTOL, atol=cc.REF_ATOL, hold=True)
    g = np.arange(n + 1) * h
    vi, wi = v(g[:-1]), w(g[:-1])
    th = np.r_[0.0, np.cumsum(wi * h)]
    x = np.r_[0.0, np.cumsum(vi / wi * (np.sin(th[1:]) - np.sin(th[:-1])))]
    y = np.r_[0.0, np.cumsum(-vi / wi * (np.cos(th[1:]) - np.cos(th[:-1])))]
    assert np.array_equal(run.time, g)
    assert np.max(np.abs(run.signals["v"] - v(g))) < 1e-15           # the value sampled at t_i, after the event
    for name, exact in (("x", x), ("y", y), ("theta", th)):
        assert np.max(np.abs(run.signals[name] - exact)) < 1e-11, name


def test_grid_rows_takes_the_row_after_each_event():
    t = np.array([0.0, 0.003, 0.003 + 1e-18, 0.01, 0.01 + 2e-18, 0.02])
    assert grid_rows(t, 0.02, 0.01).tolist() == [0, 4, 5]
    assert grid_rows(np.array([0.0]), 0.0, 0.01).tolist() == [0]
    assert grid_rows(np.array([0.0, 0.01, 0.015]), 0.015, 0.01).tolist() == [0, 1, 2]      # the stop time too
    for bad, why in ((np.array([0.0, 0.01]), "no row at t = 0.02"), (np.array([0.0, 0.02, 0.01]), "decreases"),
                     (np.array([]), "not a finite"), (np.array([0.0, np.nan, 0.02]), "not a finite"),
                     (np.array([0.0, 0.011, 0.02]), "no row at t = 0.01"), (np.zeros((2, 2)), "not a finite")):
        with pytest.raises(BackendError, match=why):
            grid_rows(bad, 0.02, 0.01)


def test_a_held_input_that_crosses_a_relation_is_an_event(built_fmus):
    """The amplifier's limit ``if V_L > V_max`` depends on the input only: with the input held, it
    changes sign at an output point, when the new input is written, not between two. rumoca (its
    time event re-evaluates every relation) clips V_L to 12 V until it falls below, at 0.53 s; the
    project's ME3 must see the indicator change with the input (orchestrate.plant.events.input_event),
    or it keeps the branch of before the jump (V_L_applied = 12 V long after)."""
    case = cc.CheckCase("limit", {"V_R": InputSignal(1.0), "V_L": InputSignal(12.5, -1.0, 1.0)})
    rep = cc.compare_with_compiler("rumoca", models=[FRICTION], cases={FRICTION: [case]}, stop_time=1.0, plots=False)
    assert rep.models[FRICTION].comparisons["limit/ME3"].passed


def test_rumoca_itself_matches_the_closed_form_unicycle():
    """x = v/w sin(w t), y = v/w (1 - cos(w t)), theta = w t for constant v, w: rumoca is a reference."""
    v, w = 0.3, 0.2
    run = RumocaBackend().simulate(cc.PROJECT_LIBRARY, "WMR.Plants.Kinematic", ["x", "y", "theta"],
                                   inputs={"v": InputSignal(v), "omega": InputSignal(w)}, parameters=None,
                                   stop_time=10.0, step=0.01, rtol=cc.REF_RTOL, atol=cc.REF_ATOL)
    t = run.time
    assert np.allclose(t, np.arange(1001) * 0.01, rtol=0, atol=1e-12)
    assert np.max(np.abs(run.signals["x"] - v / w * np.sin(w * t))) < 1e-9
    assert np.max(np.abs(run.signals["y"] - v / w * (1 - np.cos(w * t)))) < 1e-9
    assert np.max(np.abs(run.signals["theta"] - w * t)) < 1e-9


class _Skewed(RumocaBackend):
    """rumoca with one parameter moved by a relative 1e-4 on its side only (a modelling slip)."""

    skew: dict = {}

    def simulate(self, library, model, outputs, *, parameters, **kw):
        return super().simulate(library, model, outputs, parameters=dict(parameters or {}) | self.skew, **kw)


@pytest.mark.parametrize("model,skew", [
    ("WMR.Plants.RigidBody", {"m": 9 * (1 + 1e-4)}),
    ("WMR.Plants.MotorDriven", {"k": 0.023 * (1 + 1e-4)}),
    ("WMR.Examples.KinematicClosedLoop", {"alpha1": DixonGains().alpha1 * (1 + 1e-4)}),
])
def test_a_parameter_off_by_1e_4_fails(built_fmus, monkeypatch, model, skew):
    monkeypatch.setattr(_Skewed, "skew", skew)
    monkeypatch.setitem(toolchains.BACKENDS, "skewed", _Skewed)
    cases = {model: [c for c in cc.WMR_CASES[model] if c.name in ("constant", "default")]}
    rep = cc.compare_with_compiler("skewed", models=[model], cases=cases, plots=False)
    assert not rep.passed
    assert not rep.models[model].comparisons[next(iter(rep.models[model].comparisons))].passed


def test_an_input_seen_differently_fails(built_fmus, monkeypatch):
    """The wrapper's equation and the FMU's u(t) come from one InputSignal; break one side."""
    model = "WMR.Plants.Kinematic"
    monkeypatch.setattr(InputSignal, "modelica", lambda s: repr(s.offset) if s.constant else
                        f"{s.offset!r} + {s.amplitude!r}*sin({s.frequency * (1 + 1e-3)!r}*time)")
    rep = cc.compare_with_compiler("rumoca", models=[model], plots=False)
    assert rep.models[model].comparisons["constant/ME3"].passed
    assert not rep.models[model].comparisons["varying/ME3"].passed


def test_wrapper_source_binds_inputs_and_parameters():
    inputs = {"tau_R": InputSignal(0.5, 0.2, 1.0), "tau_L": InputSignal(0.3)}
    src = wrapper_source("WMR.Plants.RigidBody", inputs, {"m": 12.0})
    assert src.splitlines() == ["model WmrCosimCheck", "  WMR.Plants.RigidBody m(m=12.0);", "equation",
                                "  m.tau_R = 0.5 + 0.2*sin(1.0*time);", "  m.tau_L = 0.3;",
                                "end WmrCosimCheck;"]
    held = wrapper_source("WMR.Plants.RigidBody", inputs, None, hold=0.01)
    assert held.splitlines() == ["model WmrCosimCheck", "  WMR.Plants.RigidBody m;",
                                 "  Real u_held_1(start=0.5, fixed=true);", "equation", "  der(u_held_1) = 0;",
                                 "  when sample(0.01, 0.01) then", "    reinit(u_held_1, 0.5 + 0.2*sin(1.0*time));",
                                 "  end when;", "  m.tau_R = u_held_1;", "  m.tau_L = 0.3;", "end WmrCosimCheck;"]
    assert "when" not in wrapper_source("WMR.Plants.RigidBody", {"tau_R": InputSignal(0.5)}, None, hold=0.01)
    # Modelica has no "a + -b": a negative factor goes in parentheses
    assert InputSignal(-1.0, -2.0, -0.5).modelica() == "-1.0 + (-2.0)*sin((-0.5)*time)"
    assert InputSignal(0.5, 0.2, 1.0)(math.pi / 2) == pytest.approx(0.7, abs=1e-15)
    with pytest.raises(BackendError, match="not a Modelica name"):
        wrapper_source("WMR.Plants.RigidBody; end", {}, None)
    for bad in (0.0, -0.01, math.nan, math.inf):
        with pytest.raises(BackendError, match="hold period"):
            wrapper_source("WMR.Plants.RigidBody", inputs, None, hold=bad)


def _beside_a_redefinition(tmp_path: Path, as_file: bool) -> Path:
    """UserLib as ``L1/UserLib/`` (or ``L1/UserLib.mo``) next to an older copy that defines its
    Tank differently (``L1/Backup/UserLib/package.mo``, or ``L1/Other.mo``): a folder the user
    keeps beside the library and never names."""
    old = (USER_LIB / "package.mo").read_text().replace("q_out = c*h;", "q_out = 2*c*h;")
    assert old != (USER_LIB / "package.mo").read_text()
    top = tmp_path / "L1"
    if as_file:
        top.mkdir()
        lib = top / "UserLib.mo"
        shutil.copy(USER_LIB / "package.mo", lib)
        (top / "Other.mo").write_text(old)
    else:
        lib = top / "UserLib"
        shutil.copytree(USER_LIB, lib)
        (top / "Backup" / "UserLib").mkdir(parents=True)
        (top / "Backup" / "UserLib" / "package.mo").write_text(old)
    return lib


#: The models of UserLib compared per layout. Every model in the package folder; in the single file the
#: Tank only -- the class its sibling Other.mo redefines (test_a_redefinition_beside_the_library_stays_out):
#: the layout decides where the library is found (its root for the build, rumoca's root), the same for
#: each class of the one file, while the other three models' builds and comparisons (2 CPU-s each, gcc
#: for the most part) would repeat the package folder's code path with no new branch.
USER_MODELS = {False: ["UserLib.Tank", "UserLib.Oscillator", "UserLib.Released", "UserLib.Settled"],
               True: ["UserLib.Tank"]}


@pytest.fixture(scope="module", params=[False, True], ids=["package folder", "single file"])
def users_library(request, tmp_path_factory):
    """``(lib, out, report, models)``: UserLib as a package folder or a single file, each beside a
    redefinition of its classes, its :data:`USER_MODELS` compared with rumoca into ``out``. Built and
    compared once per layout for the two tests below (the redefinition test reuses the FMUs the
    comparison built into ``out/fmus``: the incremental build finds them up to date by the content
    hashes of the very sources it reads, so it compiles what it compiled here; its own check is
    rumoca's side, which reads the library again)."""
    tmp = tmp_path_factory.mktemp("userlib")
    lib = _beside_a_redefinition(tmp, request.param)
    models = USER_MODELS[request.param]
    rep = cc.compare_with_compiler("rumoca", library=lib, models=models, out_dir=tmp / "out", plots=False)
    return lib, tmp / "out", rep, models


def test_a_users_library_is_compared(users_library):
    """A package folder or a single file, each beside a redefinition of its classes."""
    lib, out, rep, models = users_library
    assert list(rep.models) == models and "UserLib.Tank" in models
    assert rep.passed, rep.summary_line()
    if "UserLib.Oscillator" in models:
        assert set(rep.models["UserLib.Oscillator"].signal_table()) == {"s", "v", "a"}
    assert (out / "fmus" / "Tank_ME3.fmu").is_file()
    # measured <= 1.4e-8 (CVode at rtol 1e-12 restarted at each of the 1000 held inputs; DOP853 gave
    # 2e-10); the initial equations (h = h0; der(s) = der(v) = 0) give rumoca's start (also with the
    # held input of the varying case, a state of the wrapper: see wrapper_source)
    assert max(rep.models[m].max_rel_deviation for m in models) < 1e-7


def test_a_redefinition_beside_the_library_stays_out(users_library, tmp_path, capsys):
    """``compare --toolchain rumoca --library L1/UserLib``: rumoca reads the named library only. The
    control: handed the folder above it, rumoca itself stops on the sibling's Tank."""
    lib, compared, _, _ = users_library
    with pytest.raises(rumoca.RumocaError, match="Duplicate class 'UserLib.Tank'"):
        rumoca.Session(roots=[str(lib.parent)]).loads(wrapper_source("UserLib.Tank", {"q_in": InputSignal(1.0)}),
                                                      model="WmrCosimCheck", filename="WmrCosimCheck.mo")
    out = tmp_path / "out"
    shutil.copytree(compared / "fmus", out / "fmus")      # the project's side, built from this very lib
    assert cli_compare_toolchain(["--toolchain", "rumoca", "--library", str(lib), "--model", "UserLib.Tank",
                                  "--stop-time", "1", "--no-plots", "--out", str(out)]) == 0, capsys.readouterr().err
    data = json.loads((out / "toolchain.json").read_text())
    assert data["passed"] is True and data["models"]["UserLib.Tank"]["max_rel_deviation"] < 1e-7   # as above


def test_bad_input_is_named():
    with pytest.raises(cc.CompilerCompareError, match="name the models"):
        cc.compare_with_compiler("rumoca", library=USER_LIB)
    with pytest.raises(WmrCosimError, match="library not found"):
        cc.compare_with_compiler("rumoca", library="/nonexistent/Lib", models=["Lib.M"])
    with pytest.raises(cc.CompilerCompareError, match=r"stop_time 1 s is not a whole number of communication steps h = 0.3 s"):
        cc.compare_with_compiler("rumoca", stop_time=1.0, step=0.3)
    with pytest.raises(BackendError, match="unknown compiler 'dymola'"):
        toolchains.backend("dymola")
    with pytest.raises(BackendUnavailable, match="modelica"):
        toolchains.backend("modelica")


def test_toolchain_argument_keeps_its_meaning(tmp_path):
    assert _compiler_named(["--toolchain"]) is None
    assert _compiler_named(["--toolchain", "my.toml"]) is None
    assert _compiler_named(["--toolchain", "--out", "d"]) is None
    assert _compiler_named(["--toolchain", "rumoca", "--out", "d"]) == "rumoca"
    assert _compiler_named(["--toolchain=rumoca"]) == "rumoca"
    with pytest.raises(UsageError, match="unknown compiler 'dymola'"):
        _compiler_named(["--toolchain", "dymola"])


def test_cli_writes_the_schema_and_exits_0_1_2(built_fmus, tmp_path, monkeypatch, capsys):
    out = tmp_path / "ok"
    code = cli_compare_toolchain(["--toolchain", "rumoca", "--model", "WMR.Plants.Kinematic", "--stop-time", "5",
                                  "--out", str(out)])
    assert code == 0
    data = json.loads((out / "toolchain.json").read_text())
    assert data["compiler"] == "rumoca" and data["compiler_version"] == "0.10.2" and data["passed"] is True
    m = data["models"]["WMR.Plants.Kinematic"]
    assert m["passed"] is True and set(m["signals"]) == {"x", "y", "theta"}
    assert m["max_rel_deviation"] == max(s["max_rel_deviation"] for s in m["signals"].values()) < 1e-6
    assert (out / "toolchain.md").is_file()
    assert (out / "WMR.Plants.Kinematic" / "varying_ME3" / "compare_x.png").is_file()

    monkeypatch.setattr(_Skewed, "skew", {"m": 9 * (1 + 1e-3)})
    monkeypatch.setitem(toolchains.BACKENDS, "skewed", _Skewed)
    bad = tmp_path / "bad"
    assert cli_compare_toolchain(["--toolchain", "skewed", "--model", "WMR.Plants.RigidBody", "--stop-time", "2",
                                  "--no-plots", "--out", str(bad)]) == 1
    assert json.loads((bad / "toolchain.json").read_text())["passed"] is False

    capsys.readouterr()
    assert cli_compare_toolchain(["--toolchain", "rumoca", "--library", str(USER_LIB)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--model" in err[0]


def test_a_model_that_cannot_be_compared_keeps_the_others(tmp_path, capsys):
    """Bad input in the second model: exit 2 with one line, the first model's verdict is on disk."""
    lib = tmp_path / "UserLib"
    lib.mkdir()
    text = (USER_LIB / "package.mo").read_text().replace(
        "end UserLib;", "  model Broken\n    Modelica.Blocks.Sources.Sine s;\n    output Real x;\n"
                        "  equation\n    der(x) = -x;\n  end Broken;\nend UserLib;")
    (lib / "package.mo").write_text(text)
    out = tmp_path / "out"
    assert cli_compare_toolchain(["--toolchain", "rumoca", "--library", str(lib), "--model", "UserLib.Tank",
                                  "--model", "UserLib.Broken", "--stop-time", "2", "--no-plots",
                                  "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("wmr-cosim: error: ") and "Modelica.Blocks.Sources.Sine" in err[-1]
    data = json.loads((out / "toolchain.json").read_text())
    assert data["passed"] is False and "model UserLib.Broken" in data["error"]
    assert list(data["models"]) == ["UserLib.Tank"] and data["models"]["UserLib.Tank"]["passed"] is True
