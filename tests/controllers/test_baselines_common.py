"""Shared pieces of the baseline controllers: goal frame, chained form, registry, block protocol, bad input."""

from __future__ import annotations

import inspect
import math

import numpy as np
import pytest

from orchestrate.controllers import to_zw, pose_error
from orchestrate.errors import ParameterTypeError, WmrCosimError
from orchestrate.controllers.baselines.common import (
    BASELINES,
    GainError,
    SetpointError,
    chained_coordinates,
    chained_inputs_to_velocities,
    goal_frame,
    make_baseline,
    pose_from_chained,
    wrap_angle,
)

RNG = np.random.default_rng(20240611)
POSES = np.c_[RNG.uniform(-3, 3, (40, 2)), RNG.uniform(-7, 7, 40)]
SETPOINTS = np.c_[RNG.uniform(-2, 2, (40, 2)), RNG.uniform(-4, 4, 40)]


def test_wrap_angle_range_and_identity():
    for a in np.r_[np.linspace(-20, 20, 401), math.pi, -math.pi, 3 * math.pi, 0.0]:
        w = wrap_angle(a)
        assert -math.pi < w <= math.pi
        assert math.isclose(math.cos(w), math.cos(a), abs_tol=1e-12) and math.isclose(math.sin(w), math.sin(a), abs_tol=1e-12)
    assert wrap_angle(-math.pi) == math.pi


def test_chained_coordinates_are_dixons_z_and_invert():
    """x1 = z1, x2 = z2 of (5)-(6) and w = 2 x3 - x1 x2 (independent implementation in transform.py)."""
    for pose, sp in zip(POSES, SETPOINTS):
        x1, x2, x3 = chained_coordinates(pose, tuple(sp))
        z1, z2, w = (float(v) for v in to_zw(pose_error(pose, sp), pose[2]))
        assert x1 == pytest.approx(z1, abs=1e-12) and x2 == pytest.approx(z2, abs=1e-12)
        assert 2 * x3 - x1 * x2 == pytest.approx(w, abs=1e-11)
        np.testing.assert_allclose(pose_from_chained(x1, x2, x3, tuple(sp)), pose, atol=1e-12)


def test_chained_form_dynamics_by_finite_differences():
    """x1' = omega, x2' = v - omega x3, x3' = x2 omega along the unicycle (1)-(3)."""
    h = 1e-6
    for pose, sp in zip(POSES[:10], SETPOINTS[:10]):
        v, om = RNG.uniform(-1, 1, 2)
        rate = np.array([v * math.cos(pose[2]), v * math.sin(pose[2]), om])
        fwd = np.array(chained_coordinates(pose + h * rate, tuple(sp)))
        bwd = np.array(chained_coordinates(pose - h * rate, tuple(sp)))
        d = (fwd - bwd) / (2 * h)
        x1, x2, x3 = chained_coordinates(pose, tuple(sp))
        u2 = v - om * x3
        np.testing.assert_allclose(d, [om, u2, x2 * om], atol=1e-7)
        assert chained_inputs_to_velocities(om, u2, x3) == pytest.approx((v, om))


def test_goal_frame_rotates_into_the_setpoint():
    X, Y, phi = goal_frame((1.0, 2.0, 1.0), (1.0, 1.0, 0.5 * math.pi))
    assert (X, Y, phi) == pytest.approx((1.0, 0.0, 1.0 - 0.5 * math.pi), abs=1e-15)


@pytest.mark.parametrize("name", sorted(BASELINES))
def test_block_protocol_and_finite_commands_at_singular_poses(name):
    """Commands first in signal_names, no state, finite at the goal, on the axes and facing away."""
    ctrl = make_baseline(name, (0.5, -0.5, 0.3))
    assert ctrl.measured_roles == ("x", "y", "theta") and ctrl.command_names == ("v", "omega")
    assert ctrl.signal_names[:2] == ("v", "omega") and ctrl.n_states == 0
    assert ctrl.initial_state().shape == (0,) and ctrl.derivative(0.0, np.zeros(3), np.empty(0)).shape == (0,)
    assert ctrl.advance(0.0, 0.1, np.zeros(3), np.empty(0)).shape == (0,)
    assert not {"x", "y", "theta"} & set(ctrl.signal_names)  # no renaming to *_cmd by the master
    sp = np.array([0.5, -0.5, 0.3])
    c, s = math.cos(0.3), math.sin(0.3)
    singular = [sp, sp + [0, 0, math.pi], sp + [c, s, 0.0], sp + [-s, c, 0.0], sp + [s, -c, 1.0],
                sp + [1e-300, 0, 0], sp + [-c, -s, math.pi], sp + [2 * c, 2 * s, 0.3 + math.pi]]
    for pose in singular:
        row = ctrl.signals(1.3, np.asarray(pose, dtype=float), ctrl.initial_state())
        assert row.shape == (len(ctrl.signal_names),) and np.all(np.isfinite(row)), (pose, row)
    out = np.full(len(ctrl.signal_names), np.nan)
    assert ctrl.signals(0.0, sp + [0.1, 0.2, 0.3], np.empty(0), out) is out and np.all(np.isfinite(out))


@pytest.mark.parametrize("name", sorted(BASELINES))
def test_bad_gains_and_setpoints_raise_one_line_errors(name):
    gain = next(iter(make_baseline(name).gains.__dataclass_fields__))
    for bad in (0.0, -1.0, math.nan, math.inf, True, "1"):
        with pytest.raises(GainError, match=gain):
            make_baseline(name, **{gain: bad})
    with pytest.raises(GainError, match="unknown key"):
        make_baseline(name, not_a_gain=1.0)
    for sp in ((0.0, 0.0), (0.0, 0.0, math.nan), "abc", None):
        with pytest.raises(SetpointError):
            make_baseline(name, sp)
    with pytest.raises(GainError, match="unknown baseline"):
        make_baseline("nope")


#: What each baseline's constructor reported before its set-up moved into common.py (the messages,
#: written out here by hand from the pre-refactor per-class ``__init__`` bodies, are the reference).
_GAINS_TYPE_MESSAGE = {
    "aicardi": "gains must be an AicardiGains, got int",
    "canudas_sordalen": "gains must be a CanudasSordalenGains, got int",
    "mcloskey_murray": "gains must be a ChainedGains, got int",
    "teel": "gains must be a ChainedGains, got int",
    "samson": "gains must be a SamsonGains, got int",
}


@pytest.mark.parametrize("name", sorted(BASELINES))
def test_shared_construction_keeps_setpoint_checks_every_gain_and_refuses_foreign_gains(name):
    """The shared set-up: setpoint kept as given, every gain field checked, gains of the wrong type,
    ``goal_radius`` (where the law has one) defaulted and checked, ``repr`` and ``describe``."""
    ctrl = make_baseline(name, (0.5, -1.25, 2))
    assert ctrl.setpoint == (0.5, -1.25, 2.0) and all(type(v) is float for v in ctrl.setpoint)
    info = ctrl.describe()
    assert info["controller"] == type(ctrl).__name__ and info["setpoint"] == [0.5, -1.25, 2.0]
    assert info["gains"] == {k: float(v) for k, v in vars(ctrl.gains).items()}
    assert repr(ctrl) == f"{type(ctrl).__name__}({ctrl.gains!r}, setpoint=(0.5, -1.25, 2.0))"
    for field in ctrl.gains.__dataclass_fields__:  # every field, not only the first
        with pytest.raises(GainError, match=f"gain {field} must be > 0"):
            make_baseline(name, **{field: -1.0})
    with pytest.raises(ParameterTypeError) as err:
        type(ctrl)(3)
    assert str(err.value) == _GAINS_TYPE_MESSAGE[name] and isinstance(err.value, (WmrCosimError, TypeError))
    if "goal_radius" in inspect.signature(type(ctrl)).parameters:
        assert ctrl.goal_radius == 1e-9 and type(ctrl)(None, (0, 0, 0), 0.0).goal_radius == 0.0
        with pytest.raises(GainError, match="goal_radius"):
            type(ctrl)(None, (0, 0, 0), math.nan)
    else:
        assert not hasattr(ctrl, "goal_radius")
