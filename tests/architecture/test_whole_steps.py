"""One whole-number-of-steps check: ``orchestrate.checks.whole_steps`` / ``step_count``.

The rule (a span is ``n`` steps when ``|n h - span| <= 1e-9 span``) was written out in the master,
the sensors, the closed-loop scenario, robustness, the controller benchmark and the compiler
comparison, each with its own message; these tests hold the one copy to the cases each of them has
to decide, and an :mod:`ast` scan keeps new copies (``round(a / b)``) out of the package.
"""

from __future__ import annotations

import ast
import math
from pathlib import Path

import pytest

from orchestrate.checks import ArgumentValueError, WHOLE_STEPS_REL, step_count, whole_steps
from orchestrate.controllers.sensors import SensorError
from orchestrate.errors import WmrCosimError

ROOT = Path(__file__).resolve().parents[2]
#: Files allowed a hand-written round(span / step) (none: every grid counts its steps through checks).
LEFT: dict[str, int] = {}


@pytest.mark.parametrize("span, step, n", [
    (0.3, 0.1, 3),          # 0.3 / 0.1 = 2.9999999999999996: a whole number up to rounding
    (1.0, 1e-3, 1000),
    (20.0, 1e-3, 20000),
    (0.0, 0.01, 0),         # no delay: zero steps
    (0.01, 0.01, 1),
    (1e-3 * (1 + 0.5 * WHOLE_STEPS_REL), 1e-3, 1),     # within the bound
])
def test_whole_spans(span, step, n):
    assert step_count(span, step) == n
    assert whole_steps(span, step) == n
    assert type(whole_steps(span, step)) is int


@pytest.mark.parametrize("span, step", [
    (0.35, 0.1),            # 3.5 steps
    (1.005, 0.01),          # 100.49999999999999 steps
    (0.004, 0.01),          # less than one step, not zero
    (1e-15, 1e-3),          # a rounding residue is no zero span
    (1e-3 * (1 + 3 * WHOLE_STEPS_REL), 1e-3),          # just outside the bound
])
def test_spans_that_are_not_whole_are_refused_in_one_line(span, step):
    assert step_count(span, step) is None
    with pytest.raises(SensorError) as info:
        whole_steps(span, step, "sensor delay", error=SensorError)
    msg = str(info.value)
    assert msg == (f"sensor delay {span:g} s is not a whole number of communication steps h = {step:g} s "
                   f"(use a multiple of the step)")
    assert "\n" not in msg


@pytest.mark.parametrize("span, step, needle", [
    (math.nan, 0.1, "span must be finite, got nan"),
    (math.inf, 0.1, "span must be finite, got inf"),
    (-0.3, 0.1, "span must be >= 0, got -0.3"),
    (0.3, math.nan, "the step of the span must be finite, got nan"),
    (0.3, math.inf, "the step of the span must be finite, got inf"),
    (0.3, 0.0, "the step of the span must be > 0, got 0.0"),
    (0.3, -0.1, "the step of the span must be > 0, got -0.1"),
    (1.0, 5e-324, "span 1 s is more steps h = 4.94066e-324 s than can be counted"),   # 1/step overflows
    (1e300, 1e-300, "span 1e\\+300 s is more steps"),
])
def test_what_is_no_number_of_seconds_is_refused(span, step, needle):
    for check in (step_count, whole_steps):
        with pytest.raises(ArgumentValueError, match=needle):
            check(span, step)
        with pytest.raises(SensorError):        # the caller's own error family
            check(span, step, error=SensorError)
    assert issubclass(ArgumentValueError, WmrCosimError)


def test_the_callers_keep_their_messages():
    from orchestrate.controllers.sensors import SensorConfig

    with pytest.raises(SensorError, match=r"^sensor delay 0\.015 s is not a whole number of communication "
                                          r"steps h = 0\.01 s \(use a multiple of the step\)$"):
        SensorConfig(delay=0.015).sample_counts(0.01)
    assert SensorConfig(delay=0.3, controller_period=0.2).sample_counts(0.1) == (3, 2)


def _copies(path: Path) -> int:
    """``round(a / b)`` calls in ``path``: the start of a hand-written whole-steps rule."""
    return sum(isinstance(n, ast.Call) and isinstance(n.func, ast.Name) and n.func.id == "round" and bool(n.args)
               and isinstance(n.args[0], ast.BinOp) and isinstance(n.args[0].op, ast.Div)
               for n in ast.walk(ast.parse(path.read_text())))


def test_no_other_copy_of_the_rule(tmp_path):
    found = {p.relative_to(ROOT).as_posix(): n for p in sorted((ROOT / "orchestrate").rglob("*.py"))
             if p.relative_to(ROOT).as_posix() != "orchestrate/checks.py" if (n := _copies(p))}
    assert found == LEFT, "use orchestrate.checks.whole_steps / step_count"
    f = tmp_path / "m.py"
    f.write_text("n = int(round(stop / step))\nm = round(x, 3)\n")
    assert _copies(f) == 1


@pytest.mark.parametrize("period, message", [
    (1e-12, "sensor controller_period 1e-12 s is shorter than the communication step h = 0.01 s"),
    (0.004, "sensor controller_period 0.004 s is shorter than the communication step h = 0.01 s"),
    (0.015, "sensor controller_period 0.015 s is not a whole number of communication steps h = 0.01 s"),
])
def test_a_controller_period_that_is_no_whole_number_of_steps(period, message):
    from orchestrate.controllers.sensors import SensorConfig

    with pytest.raises(SensorError, match=f"^{message}"):
        SensorConfig(controller_period=period).sample_counts(0.01)
    assert SensorConfig(controller_period=0.01 * (1 - 1e-12)).sample_counts(0.01) == (0, 1)   # one step, rounded
