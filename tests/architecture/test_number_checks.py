"""One number validator: ``orchestrate.checks.is_number`` / ``check_number``, no hand-written copies.

A hand-written ``isinstance(x, (int, float))`` takes ``True`` for a number and refuses NumPy's
``float32``; ``isinstance(x, numbers.Real) and not isinstance(x, bool)`` is the rule written again.
The source is read with :mod:`ast`: an ``isinstance`` whose class is ``(int, float)``,
``(float, int)`` or ``numbers.Real`` outside ``orchestrate/checks.py`` is a copy.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from orchestrate.checks import is_number

ROOT = Path(__file__).resolve().parents[2]
#: plots.py is being changed by another helper this session (plots-defaults); its one copy
#: (a format decision for the gains line) is left to that merge.
LEFT = {"orchestrate/results/plots.py": 1}


def _is_copy(node: ast.AST) -> bool:
    if not (isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "isinstance"
            and len(node.args) == 2):
        return False
    cls = node.args[1]
    if isinstance(cls, ast.Attribute):
        return ast.unparse(cls) == "numbers.Real"
    if isinstance(cls, ast.Tuple):
        return sorted(ast.unparse(e) for e in cls.elts) == ["float", "int"]
    return False


def copies(path: Path) -> int:
    """How many hand-written number checks ``path`` holds."""
    return sum(_is_copy(n) for n in ast.walk(ast.parse(path.read_text())))


def test_no_hand_written_number_check_outside_checks():
    found = {p.relative_to(ROOT).as_posix(): n for p in sorted((ROOT / "orchestrate").rglob("*.py"))
             if p.name != "checks.py" or p.parent.name != "orchestrate"
             if (n := copies(p))}
    assert found == LEFT, "use orchestrate.checks.is_number / check_number"


@pytest.mark.parametrize("source, n", [
    ("ok = isinstance(x, (int, float))\n", 1),
    ("ok = isinstance(x, (float, int)) and x > 0\n", 1),
    ("import numbers\nok = isinstance(x, numbers.Real) and not isinstance(x, bool)\n", 1),
    ("ok = isinstance(x, (int, str)) or isinstance(x, float)\n", 0),
])
def test_the_scan_sees_a_copy(tmp_path, source, n):
    f = tmp_path / "m.py"
    f.write_text(source)
    assert copies(f) == n


@pytest.mark.parametrize("value, expected", [
    (1, True), (1.5, True), (float("nan"), True), (__import__("numpy").float32(2.0), True),
    (__import__("numpy").int64(3), True), (True, False), (__import__("numpy").bool_(True), False),
    ("1.0", False), (None, False), ([1.0], False), (1 + 0j, False),
])
def test_is_number_is_a_real_not_a_bool(value, expected):
    assert is_number(value) is expected


def _sweep_tasks(**kw):
    from orchestrate.studies.sweep import make_tasks

    return make_tasks(2, 1, **kw)


def _sensed(step):
    from orchestrate.controllers.dixon.regulator import DixonRegulator
    from orchestrate.controllers.sensors import SensedBlock, SensorConfig

    return SensedBlock(DixonRegulator(), SensorConfig(), step)


def _pi(**kw):
    from orchestrate.controllers.dynamic.current_loop import design_current_pi
    from orchestrate.controllers.dynamic.motor_model import MotorParams

    p = MotorParams(m=4.0, I=0.12, d=0.0, r=0.05, L=0.2, f_v=0.3, f_omega=0.02, R_a=1.2, L_a=1e-3, k=0.02,
                    J_m=1e-5, J_w=2e-4, N=30.0, eta=0.85)
    return design_current_pi(p, **kw)


@pytest.mark.parametrize("call, message", [
    # a bool was taken for a number by the hand-written isinstance(x, (int, float)); the messages are the old ones
    (lambda: _sweep_tasks(step=True), "step must be a positive number of seconds, got True"),
    (lambda: _sweep_tasks(step=float("nan")), "step must be a positive number of seconds, got nan"),
    (lambda: _sweep_tasks(step=0.05, stop_time=False), "stop time must be a number of seconds >= the step, got False"),
    (lambda: _sweep_tasks(step="0.05"), "step must be a positive number of seconds, got '0.05'"),
    (lambda: _sensed(True), "sensor step must be a positive number of seconds, got True"),
    (lambda: _sensed(float("inf")), "sensor step must be a positive number of seconds, got inf"),
    (lambda: _pi(bandwidth=True), "bandwidth must be a positive number, got True"),
])
def test_the_checks_now_on_is_number_refuse_bools_with_their_messages(call, message):
    from orchestrate.errors import WmrCosimError

    with pytest.raises(WmrCosimError) as err:
        call()
    assert str(err.value) == message


def test_a_numpy_float32_is_taken_where_a_float_is():
    import numpy as np

    assert len(_sweep_tasks(step=np.float32(0.05))) == 2
