"""The project's FMUs against rumoca, an independent Modelica compiler (orchestrate.studies.compiler_compare).

rumoca (Rust, from PyPI) parses and integrates the library's source itself, so these tests check
the project's compiler against something the project did not make: all six WMR models agree
inside the 1e-6 tube, rumoca itself matches a closed-form solution, a parameter off by 1e-4 or
an input evaluated differently on one side fails, a user's library (package folder or single
file) is compared too, and the CLI writes toolchain.json with the issue's schema and exits 0/1/2.
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from orchestrate.cli.compare_toolchain import _compiler_named, cli_compare_toolchain
from orchestrate.errors import UsageError, WmrCosimError
from orchestrate.studies import compiler_compare as cc
from orchestrate.studies import toolchains
from orchestrate.studies.toolchains import BackendError, BackendUnavailable, InputSignal, wrapper_source
from orchestrate.studies.toolchains.rumoca_backend import RumocaBackend

USER_LIB = Path(__file__).parent / "data" / "UserLib"


@pytest.fixture(scope="module")
def wmr_report(built_fmus):
    return cc.compare_with_compiler("rumoca", out_dir=None, plots=False)


def test_all_six_wmr_models_agree_with_rumoca(wmr_report):
    assert list(wmr_report.models) == list(cc.WMR_CASES) and len(wmr_report.models) == 6
    assert wmr_report.passed, wmr_report.summary_line()
    for name, verdict in wmr_report.models.items():
        # measured (module docstring): ME <= 4e-8 of the range, CS <= 9e-6 (1 ms RK4, armature currents)
        me = max(s.max_abs_deviation * r.rel_tol / s.tube_width
                 for k, r in verdict.comparisons.items() if k.endswith("ME3") for s in r.signals)
        assert me < 1e-7, (name, me)
        assert verdict.max_rel_deviation < 2e-5, name
        assert any(k.endswith("CS3") for k in verdict.comparisons), name
        outputs = {s.name for r in verdict.comparisons.values() for s in r.signals}
        assert len(outputs) >= 3, name
    # the time-varying and parameter cases ran, and CS was skipped where doStep holds an input
    kin = wmr_report.models["WMR.Plants.Kinematic"].comparisons
    assert set(kin) == {"constant/ME3", "constant/CS3", "varying/ME3"}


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
    ("WMR.Examples.KinematicClosedLoop", {"alpha1": 0.125 * (1 + 1e-4)}),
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
    src = wrapper_source("WMR.Plants.RigidBody", {"tau_R": InputSignal(0.5, 0.2, 1.0), "tau_L": InputSignal(0.3)},
                         {"m": 12.0})
    assert src.splitlines() == ["model WmrCosimCheck", "  WMR.Plants.RigidBody m(m=12.0);", "equation",
                                "  m.tau_R = 0.5 + 0.2*sin(1.0*time);", "  m.tau_L = 0.3;",
                                "end WmrCosimCheck;"]
    assert InputSignal(0.5, 0.2, 1.0)(math.pi / 2) == pytest.approx(0.7, abs=1e-15)
    with pytest.raises(BackendError, match="not a Modelica name"):
        wrapper_source("WMR.Plants.RigidBody; end", {}, None)


@pytest.mark.parametrize("as_file", [False, True])
def test_a_users_library_is_compared(tmp_path, as_file):
    lib = USER_LIB
    if as_file:                                  # the same package as one UserLib.mo file
        lib = tmp_path / "lib" / "UserLib.mo"
        lib.parent.mkdir()
        shutil.copy(USER_LIB / "package.mo", lib)
    models = ["UserLib.Tank", "UserLib.Oscillator", "UserLib.Released", "UserLib.Settled"]
    rep = cc.compare_with_compiler("rumoca", library=lib, models=models, out_dir=tmp_path / "out", plots=False)
    assert rep.passed, rep.summary_line()
    assert set(rep.models["UserLib.Oscillator"].signal_table()) == {"s", "v", "a"}
    assert (tmp_path / "out" / "fmus" / "Tank_ME3.fmu").is_file()
    # measured <= 2e-10; the initial equations (h = h0; der(s) = der(v) = 0) give rumoca's start
    assert max(rep.models[m].max_rel_deviation for m in models) < 1e-8


def test_bad_input_is_named():
    with pytest.raises(cc.CompilerCompareError, match="name the models"):
        cc.compare_with_compiler("rumoca", library=USER_LIB)
    with pytest.raises(WmrCosimError, match="library not found"):
        cc.compare_with_compiler("rumoca", library="/nonexistent/Lib", models=["Lib.M"])
    with pytest.raises(cc.CompilerCompareError, match="whole number of steps"):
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
