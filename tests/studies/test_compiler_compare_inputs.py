"""``compare_with_compiler``'s refusals of its model list: one line of CompilerCompareError before any build,
any back end or any run (so none of them needs rumoca). The messages are the ones the CLI prints. And the
project's side of a comparison (``run_fmu``) initializes its FMU with the inputs at ``t = 0``."""

from __future__ import annotations

import pytest

from orchestrate.studies.compiler_compare import CompilerCompareError, compare_with_compiler


def test_an_empty_model_list_is_refused():
    with pytest.raises(CompilerCompareError, match="the list of models is empty"):
        compare_with_compiler(models=[])


def test_another_library_needs_its_models_named(tmp_path):
    lib = tmp_path / "Lib.mo"
    lib.write_text("model M\n  Real x(start = 1);\nequation\n  der(x) = -x;\nend M;\n")
    with pytest.raises(CompilerCompareError, match="name the models of your library"):
        compare_with_compiler(library=lib)


def test_the_model_list_is_checked_before_the_back_end():
    with pytest.raises(CompilerCompareError, match="the list of models is empty"):
        compare_with_compiler(models=[], compiler="no-such-compiler")



#: A relation on the input (its mode is fixed when the FMU initializes, with the input's start value) and
#: a feed-through of it.
SWITCH = """model Switch "z switches on when u exceeds 0.6"
  input Real u(start = 0) "input";
  output Real y "feed-through";
  output Real z "relation on the input";
  output Real x(start = 0) "z, lagged";
equation
  y = 2*u;
  z = if u > 0.6 then 1 else 0;
  der(x) = z - x;
end Switch;
"""


@pytest.fixture(scope="module")
def switch_fmus(tmp_path_factory):
    from fmu_testing import write_modelica_package
    from orchestrate.compiler.cosim_wrap import wrap_cosim
    from orchestrate.compiler.fmu_writer import write_me_fmu
    from orchestrate.compiler.frontend import load_explicit_ode

    root = tmp_path_factory.mktemp("switch")
    lib = write_modelica_package(root, "Ic", {"Switch": SWITCH})
    objects = root / ".objects"
    me3 = write_me_fmu(load_explicit_ode(lib, "Ic.Switch"), root / "Switch_ME3.fmu", object_cache=objects)
    return {"ME3": me3, "CS3": wrap_cosim(me3, root / "Switch_CS3.fmu", fmi_version=3, object_cache=objects)}


@pytest.mark.parametrize("variant", ["ME3", "CS3"])
@pytest.mark.parametrize("offset, amplitude", [(0.5, 1.0), (0.7, -1.0)])
def test_the_fmu_starts_with_the_input_at_t0(switch_fmus, variant, offset, amplitude):
    """``run_fmu`` initializes the FMU with each input's value at ``t = 0`` as its start value, as the back
    end's wrapper starts its held input (``u_held(start = u(0))``): the outputs of the first row are those
    of ``u(0)``. The input here crosses 0.6 within the first step (``u(0)`` = 0.5 and ``u(h)`` = 0.75, or
    0.7 and 0.45), so a start taken at another instant (``u(h)``) initializes the relation's mode on the
    other side -- the CS FMU shows it until its first ``doStep`` (the ME run's event iteration at
    ``t = 0`` hides it). Reference: the closed form at ``t = 0``: ``y = 2 u(0)``, ``z = [u(0) > 0.6]``,
    ``x = 0``."""
    from orchestrate.studies.compiler_compare import CheckCase, run_fmu
    from orchestrate.studies.toolchains import InputSignal

    signal = InputSignal(offset, amplitude, 5.0)
    step = 0.05
    assert (signal(0.0) > 0.6) != (signal(step) > 0.6)       # the case crosses the relation in its first step
    t, out = run_fmu(switch_fmus[variant], CheckCase("varying", {"u": signal}), stop_time=4 * step, step=step)
    assert t[0] == 0.0
    assert (out["y"][0], out["z"][0], out["x"][0]) == (2 * signal(0.0), float(signal(0.0) > 0.6), 0.0)
