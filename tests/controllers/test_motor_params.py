"""MotorParams holds the rigid body's parameters as a DynamicModel and adds only the drive train's.

The reference is the parameter list of ``WMR.Plants.MotorDriven`` (``MOTOR_PARAMETERS``): the
fourteen values construct, serialise and read back exactly as before the body became a field,
and the seven body values are stored once (in ``body``), not repeated as fields.
"""

from __future__ import annotations

import dataclasses
import math
import pickle

import pytest

from orchestrate.controllers.dynamic.dynamics import MODEL_PARAMETERS, DynamicModel
from orchestrate.controllers.dynamic.motor_model import (DRIVE_PARAMETERS, MOTOR_PARAMETERS, MotorAnalysisError,
                                                         MotorParams)

VALUES = dict(m=4.0, I=0.12, d=0.02, r=0.05, L=0.2, f_v=0.3, f_omega=0.02,
              R_a=1.2, L_a=1e-3, k=0.02, J_m=1e-5, J_w=2e-4, N=30.0, eta=0.85)


def test_the_body_is_a_dynamic_model_and_no_field_repeats_it():
    p = MotorParams(**VALUES)
    assert isinstance(p.body, DynamicModel)
    assert p.body == DynamicModel(**{n: VALUES[n] for n in MODEL_PARAMETERS})
    names = [f.name for f in dataclasses.fields(MotorParams)]
    assert names == ["body", *DRIVE_PARAMETERS]
    assert not set(names) & set(MODEL_PARAMETERS)


def test_construction_and_serialisation_are_unchanged_for_users():
    p = MotorParams(**VALUES)
    assert p.as_dict() == VALUES and list(p.as_dict()) == list(MOTOR_PARAMETERS)
    assert all(type(v) is float for v in p.as_dict().values())
    assert MotorParams(*VALUES.values()) == p                  # by position, in MOTOR_PARAMETERS order
    assert MotorParams(**p.as_dict()) == p                     # the round trip the study's JSON makes
    assert MotorParams.of_body(p.body, **{n: VALUES[n] for n in DRIVE_PARAMETERS}) == p
    assert pickle.loads(pickle.dumps(p)) == p and hash(pickle.loads(pickle.dumps(p))) == hash(p)
    assert (p.m, p.I, p.d, p.r, p.L, p.f_v, p.f_omega) == tuple(VALUES[n] for n in MODEL_PARAMETERS)
    # a derived quantity reads the body through the attributes: J = J_w + N^2 J_m, M_11 = m + 2 J / r^2
    J = VALUES["J_w"] + VALUES["N"] ** 2 * VALUES["J_m"]
    assert p.J == J and p.mass_matrix[0, 0] == VALUES["m"] + 2 * J / VALUES["r"] ** 2
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.m = 5.0


@pytest.mark.parametrize("bad, message", [
    ({"m": 0.0}, "motor parameter m must be > 0, got 0.0"),
    ({"L_a": -1.0}, "motor parameter L_a must be > 0, got -1.0"),
    ({"J_m": -1e-6}, "motor parameter J_m must be >= 0, got -1e-06"),
    ({"d": math.nan}, "motor parameter d must be finite"),
    ({"f_v": math.inf}, "motor parameter f_v must be finite"),
    ({"k": True}, "motor parameter k must be a real number"),
    ({"eta": "0.9"}, "motor parameter eta must be a real number"),
])
def test_bad_values_are_refused_with_the_motor_message(bad, message):
    with pytest.raises(MotorAnalysisError, match="^" + message.replace("(", r"\(").replace(".", r"\.")):
        MotorParams(**(VALUES | bad))


def test_a_missing_or_unknown_value_is_a_type_error():
    with pytest.raises(TypeError):
        MotorParams(**{n: v for n, v in VALUES.items() if n != "eta"})
    with pytest.raises(TypeError):
        MotorParams(**VALUES, J=1.0)
