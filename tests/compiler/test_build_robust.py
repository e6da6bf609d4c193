"""The build on the constructs and inputs of issue 26: taken and simulated right, or refused in one line.

Taken: enumerations (as Integer ordinals), package constants in equations (``KeyError 'pi'`` of
issue 23), conditional components (removed when disabled), Modelica string escapes in
descriptions, deep and long expressions, long algebraic chains. Each built FMU is simulated with
fmpy (CVode, rtol 1e-10) and compared with rumoca 0.10.2 -- an independent Modelica compiler
that parses, flattens and integrates the same source itself -- and with the closed form or scipy
``solve_ivp`` (Radau, rtol 1e-10) of the same equations.

Refused: Integer/Boolean inputs, duplicate classes, ``.mo`` files that are FIFOs or links leaving
the library, brackets nested deeper than the front end takes, parameters that are not finite or
lie outside contradictory bounds, control characters XML cannot carry, a disabled component still
connected: each a :class:`~orchestrate.errors.WmrCosimError` of one line naming the file and the
line, and exit code 2 from ``wmr-cosim build``.
"""

from __future__ import annotations

import math
import os
import random
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from scipy.integrate import solve_ivp

from orchestrate.cli import main
from orchestrate.compiler.fmu_writer import write_me_fmu
from orchestrate.compiler.frontend import ModelicaBuildError, load_explicit_ode

from fmu_testing import assert_refused_in_one_line

RB = '''
package Rb "issue 26: constructs the build takes"
  constant Real k = 2.0 "a package constant";
  constant Real pi = 3.141592653589793;
  package Consts
    constant Real c = 0.5 * k "a constant defined by another package's constant";
  end Consts;
  type Mode = enumeration(slow "rate c", fast "rate k");
  model Enum "an enumeration parameter selects the rate"
    parameter Mode m = Mode.fast;
    Real x(start = 1, fixed = true) "state \\"x\\"\\tafter a tab";
    output Real y = x;
  equation
    der(x) = if m == Mode.fast then -k * x else -Consts.c * x;
  end Enum;
  model EnumSlow
    extends Enum(m = Mode.slow);
  end EnumSlow;
  model Const "package constants in an equation"
    Real x(start = 0.5, fixed = true);
    output Real y = x;
  equation
    der(x) = -Consts.c * x + sin(pi * time) + Rb.k;
  end Const;
  model Sub
    Real z(start = 1, fixed = true);
  equation
    der(z) = -z;
  end Sub;
  model Cond "a conditional component, disabled"
    parameter Boolean use = false;
    Sub s if use;
    Real x(start = 2, fixed = true);
    output Real y = x;
  equation
    der(x) = -x;
  end Cond;
  model CondOn "the same component enabled"
    extends Cond(use = true);
    output Real z = s.z;
  end CondOn;
end Rb;
'''

#: (model, output, closed form or None for scipy on ``RHS``)
TAKEN = {
    "Rb.Enum": ("y", lambda t: np.exp(-2.0 * t)),
    "Rb.EnumSlow": ("y", lambda t: np.exp(-1.0 * t)),
    "Rb.Cond": ("y", lambda t: 2.0 * np.exp(-t)),
    "Rb.CondOn": ("z", lambda t: np.exp(-t)),
    "Rb.Const": ("y", None),
}
STOP = 2.0


def _const_reference(t: np.ndarray) -> np.ndarray:
    """scipy Radau at rtol 1e-10 on Rb.Const's equation written out by hand: x' = -x + sin(pi t) + 2."""
    sol = solve_ivp(lambda s, x: [-0.5 * 2.0 * x[0] + math.sin(math.pi * s) + 2.0], (0.0, STOP), [0.5],
                    method="Radau", t_eval=t, rtol=1e-10, atol=1e-12)
    return sol.y[0]


@pytest.fixture(scope="module")
def rb(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("rb")
    (root / "Rb.mo").write_text(RB)
    return root


@pytest.fixture(scope="module")
def rb_fmus(rb, tmp_path_factory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("rbfmus")
    return {m: write_me_fmu(load_explicit_ode(rb, m), out / f"{m.split('.')[-1]}_ME3.fmu") for m in TAKEN}


@pytest.mark.parametrize("model", list(TAKEN))
def test_taken_constructs_simulate_as_rumoca_and_the_closed_form(rb, rb_fmus, model):
    """The ME3 FMU (fmpy CVode, rtol 1e-10) against the closed form / scipy to 1e-7 (both integrate at
    1e-10: the gap is the integrators' error, ~1e-9), and rumoca on the same source to 1e-6 (its
    default output interpolation on a 0.01 s grid is the larger error)."""
    from orchestrate.studies.toolchains.rumoca_backend import RumocaBackend

    signal, exact = TAKEN[model]
    res = simulate_fmu(str(rb_fmus[model]), stop_time=STOP, output_interval=0.01, relative_tolerance=1e-10,
                       output=[signal])
    t = res["time"]
    ref = exact(t) if exact is not None else _const_reference(t)
    assert len(t) > 100 and np.max(np.abs(res[signal] - ref)) < 1e-7
    run = RumocaBackend().simulate(rb / "Rb.mo", model, [signal], inputs={}, parameters=None, stop_time=STOP,
                                   step=0.01, rtol=1e-10, atol=1e-12)
    keep = np.concatenate([np.diff(run.time) > 0, [True]])
    rumoca = np.interp(t, run.time[keep], run.signals[signal][keep])
    assert np.max(np.abs(rumoca - res[signal])) < 1e-6


def test_a_disabled_component_is_not_in_the_fmu(rb_fmus):
    """``Sub s if use`` with use = false: no state, variable or derivative of ``s`` in the FMU; enabled, they are."""
    off = read_model_description(str(rb_fmus["Rb.Cond"]))
    on = read_model_description(str(rb_fmus["Rb.CondOn"]))
    assert not [v.name for v in off.modelVariables if "s.z" in v.name]
    assert len(off.derivatives) == 1
    assert "der(z)" in [v.name for v in on.modelVariables] and len(on.derivatives) == 2   # s.z, named after output z


def test_string_escapes_are_decoded_in_the_model_description(rb_fmus):
    """``"state \\"x\\"\\tafter a tab"`` is written as the characters it stands for (Modelica 3.5 2.4.6)."""
    md = read_model_description(str(rb_fmus["Rb.Enum"]))
    desc = {v.name: v.description for v in md.modelVariables}
    assert desc["x"] == 'state "x"\tafter a tab'


def test_enumeration_ordinals_and_relations(tmp_path):
    """Literals are their ordinals 1, 2, 3 (Modelica 3.5 4.8.5): relations between literals and
    variables of the type evaluate as on those integers."""
    (tmp_path / "En.mo").write_text(
        "package En\n  type Level = enumeration(low, mid, high);\n  model M\n    parameter Level l = Level.mid;\n"
        "    Real x(start = 1, fixed = true);\n  equation\n"
        "    der(x) = (if l > Level.low then 1 else 0) + (if l < Level.high then 10 else 0)"
        " + (if l == Level.mid then 100 else 0) + (if Level.high > Level.mid then 1000 else 0);\n"
        "  end M;\n  model H\n    extends M(l = Level.high);\n  end H;\nend En;\n")
    for model, expected in (("En.M", 1111.0), ("En.H", 1001.0)):
        ode = load_explicit_ode(tmp_path, model)
        p = [v.start for v in ode.parameters]
        held = [] if ode.events is None else [ode.events.iterate(0.0, [1.0], [], p, [v.start for v in ode.events.discrete])]
        xdot, _ = ode.rhs(0.0, [1.0], [], p, *held)
        assert float(xdot) == expected, model


def test_deep_and_long_expressions_build(tmp_path):
    """500 nested parentheses (a RecursionError before) and a 5000-term sum are taken and evaluate exactly."""
    (tmp_path / "Deep.mo").write_text(
        f"model Deep\n  Real x(start = 1, fixed = true);\n  Real w(start = 1, fixed = true);\nequation\n"
        f"  der(x) = -3 * {'(' * 500}x{')' * 500};\n  der(w) = {' + '.join(['w'] * 5000)};\nend Deep;\n")
    ode = load_explicit_ode(tmp_path, "Deep")
    xdot, _ = ode.rhs(0.0, [2.0, 0.5], [], [])
    assert np.array(xdot).ravel().tolist() == [-6.0, 2500.0]


@pytest.mark.parametrize("seed", [0, 1])
def test_a_long_algebraic_chain_in_any_order_is_solved(tmp_path, seed):
    """400 links a_i = a_(i-1) + i in shuffled order (the matching must find augmenting paths: an
    equation's first free unknown is often the wrong one); der(x) = a_400 - x."""
    n = 400
    eqs = ["  a1 = 2 * time;"] + [f"  a{i} = a{i - 1} + {i};" if i % 2 else f"  a{i - 1} + {i} = a{i};"
                                  for i in range(2, n + 1)]
    random.Random(seed).shuffle(eqs)
    decls = "".join(f"  Real a{i};\n" for i in range(1, n + 1))
    (tmp_path / "Chain.mo").write_text(f"model Chain\n  Real x(start = 0, fixed = true);\n{decls}equation\n"
                                       + "\n".join(eqs) + f"\n  der(x) = a{n} - x;\nend Chain;\n")
    ode = load_explicit_ode(tmp_path, "Chain")
    xdot, _ = ode.rhs(0.75, [0.25], [], [])
    assert float(xdot) == pytest.approx(2 * 0.75 + sum(range(2, n + 1)) - 0.25, rel=1e-14)


# --------------------------------------------------------------------------------------
# Refused in one line naming the file and line
# --------------------------------------------------------------------------------------

def _model(name: str, body: str, equations: str = "  der(x) = -x;\n", head: str = "") -> str:
    return f"model {name}{head}\n  Real x(start = 1, fixed = true);\n{body}equation\n{equations}end {name};\n"


#: model -> (source, regex the message matches; ``{f}`` is the file)
REFUSED = {
    "IntIn": (_model("IntIn", "  input Integer n;\n", "  der(x) = -n * x;\n"),
              r"^{f}:3: model IntIn: unsupported construct: input Integer 'n'"),
    "BoolIn": (_model("BoolIn", "  input Boolean b;\n", "  der(x) = if b then -x else x;\n"),
               r"^{f}:3: model BoolIn: unsupported construct: input Boolean 'b'"),
    "DivZero": (_model("DivZero", "  parameter Real a = 1 / 0;\n", "  der(x) = -a * x;\n"),
                r"^{f}:3: model DivZero: parameter 'a' = 1/0 is inf at the default parameter values"),
    "SqrtNeg": (_model("SqrtNeg", "  parameter Real b = -1;\n  parameter Real a = sqrt(b);\n", "  der(x) = -a * x;\n"),
                r"^{f}:4: model SqrtNeg: parameter 'a' = sqrt\(b\) is nan"),
    "MinMax": (_model("MinMax", "  parameter Real a(min = 1, max = -1) = 0;\n", "  der(x) = -a * x;\n"),
               r"^{f}:3: model MinMax: 'a' has min = 1 > max = -1 \(contradictory bounds\)"),
    "OutOfBounds": (_model("OutOfBounds", "  parameter Real a(min = 0, max = 1) = 2;\n", "  der(x) = -a * x;\n"),
                    r"^{f}:3: model OutOfBounds: parameter 'a' = 2 is outside its bounds \[0, 1\]"),
    "Bell": (_model("Bell", "", head=' "a bell \\a"'),
             r"^{f}:1: model Bell: the model's description holds the control character U\+0007"),
    "VarBell": (_model("VarBell", '  Real v = x "form \\f feed";\n'),
                r"^{f}:3: model VarBell: the description of 'v' holds the control character U\+000C"),
    "Deep": (_model("Deep", "", f"  der(x) = -{'(' * 1001}x{')' * 1001};\n"),
             r"^{f}:4:1013: brackets nested deeper than 1000 levels"),
    "Deep10k": (_model("Deep10k", "", f"  der(x) = -{'(' * 10_000}x{')' * 10_000};\n"),
                r"^{f}:4:1013: brackets nested deeper than 1000 levels"),
}


@pytest.mark.parametrize("model", list(REFUSED))
def test_refused_in_one_line_naming_file_and_line(tmp_path, model):
    assert_refused_in_one_line(tmp_path, model, *REFUSED[model])


def test_a_disabled_component_still_connected_is_refused(tmp_path):
    """The front end does not drop the equations that use a removed component: refused, naming it and its line."""
    (tmp_path / "Cc.mo").write_text(
        "package Cc\n  model Sub\n    Real z(start = 1, fixed = true);\n  equation\n    der(z) = -z;\n  end Sub;\n"
        "  model M\n    parameter Boolean use = false;\n    Sub s if use;\n    Real x(start = 1, fixed = true);\n"
        "  equation\n    der(x) = -x + s.z;\n  end M;\n"
        "  model N\n    Real t0 = time;\n    Sub s if t0 > 1;\n  equation\n  end N;\n"
        "  model P\n    Sub s if false;\n    Real x(start = 1, fixed = true);\n"
        "  equation\n    der(x) = if x > 0 then -x + s.z else -x;\n  end P;\nend Cc;\n")
    with pytest.raises(ModelicaBuildError, match=r"Cc\.mo: model Cc\.M: unsupported construct: the conditional "
                                                 r"component 's' \(line 9\) is disabled .* referenced in"):
        load_explicit_ode(tmp_path, "Cc.M")
    with pytest.raises(ModelicaBuildError, match=r"the condition 't0 > 1' of the conditional component 's' "
                                                 r"\(line 16\) is not a parameter expression"):
        load_explicit_ode(tmp_path, "Cc.N")
    with pytest.raises(ModelicaBuildError, match=r"component 's' \(line 20\) is disabled .* referenced in "
                                                 r"'der\(x\) = if x > 0 then -x \+ s\.z else -x'"):
        load_explicit_ode(tmp_path, "Cc.P")     # a reference inside an if-expression counts too


def _package(root: Path, name: str, models: dict[str, str]) -> Path:
    pkg = root / name
    pkg.mkdir()
    (pkg / "package.mo").write_text(f"package {name}\nend {name};\n")
    for model, text in models.items():
        (pkg / f"{model}.mo").write_text(f"within {name};\n{text}")
    return pkg


def test_a_class_defined_twice_is_refused_naming_both_places(tmp_path):
    pkg = _package(tmp_path, "Dup", {"M": _model("M", "")})
    (pkg / "package.mo").write_text("package Dup\n  constant Real c = 1;\n  model M\n    Real x;\n  equation\n"
                                    "    x = 1;\n  end M;\nend Dup;\n")
    with pytest.raises(ModelicaBuildError) as info:
        load_explicit_ode(tmp_path, "Dup.M")
    assert str(info.value) == (f"{pkg / 'M.mo'}:2: class Dup.M is defined again (loading model Dup.M); first "
                               f"defined at {pkg / 'package.mo'}:3; remove one")


#: The planted sources that a build reading them would never finish (a FIFO without a writer, /dev/zero):
#: built by ``wmr-cosim build`` in a process of its own, which the timeout ends. The others are built by
#: the CLI's entry function in this process (a separate interpreter costs 0.35 CPU-s and adds nothing:
#: the exit code and the error line are main's).
ENDLESS = ("fifo", "link-dev-zero")


def _cli_build(library: Path, model: str, out: Path, capsys, *, own_process: bool) -> tuple[int, str]:
    """``wmr-cosim build --library library --model model --out out``: ``(exit code, standard error)``."""
    argv = ["build", "--library", str(library), "--model", model, "--out", str(out)]
    if own_process:
        proc = subprocess.run([sys.executable, "-m", "orchestrate.cli", *argv], capture_output=True, text=True,
                              timeout=120)
        return proc.returncode, proc.stderr
    capsys.readouterr()
    code = main(argv)
    return code, capsys.readouterr().err


@pytest.mark.parametrize("kind", ["fifo", "link-outside", "link-dev-zero", "integer-input"])
def test_cli_refuses_planted_sources_with_exit_2(tmp_path, capsys, kind):
    """A FIFO ``.mo`` (reading it would block for ever), a link to a file outside the library or to
    ``/dev/zero`` (endless), an Integer input: exit 2 (within the timeout, for the endless ones), one
    line naming the file, nothing written to ``--out``."""
    pkg = _package(tmp_path, "Lib", {"Ok": _model("Ok", "")})
    target = pkg / "M.mo"
    if kind == "fifo":
        os.mkfifo(target)
        expected = f"{target} is not a regular file"
    elif kind == "link-outside":
        (tmp_path / "outside.mo").write_text("within Lib;\n" + _model("M", ""))
        target.symlink_to(tmp_path / "outside.mo")
        expected = f"{target}: a symbolic link to {tmp_path / 'outside.mo'}, outside the library {pkg}"
    elif kind == "link-dev-zero":
        target.symlink_to("/dev/zero")
        expected = f"{target}: a symbolic link to /dev/zero, outside the library"
    else:
        target.write_text("within Lib;\n" + _model("M", "  input Integer n;\n"))
        expected = f"{target}:4: model Lib.M: unsupported construct: input Integer 'n'"
    out = tmp_path / "out"
    code, stderr = _cli_build(pkg, "Lib.M" if kind == "integer-input" else "Lib.Ok", out, capsys,
                              own_process=kind in ENDLESS)
    assert code == 2, stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and expected in lines[0], stderr
    assert not out.exists() or not list(out.glob("*.fmu"))
