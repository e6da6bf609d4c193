"""Gain validation of the Dixon regulator: condition (29) and the k >= 2 alpha1 warning."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from orchestrate.controllers import DixonGains, GainError, GainWarning


@pytest.mark.parametrize(
    "kwargs, cause",
    [
        (dict(k=0.2, alpha1=0.2), "k must exceed alpha1"),
        (dict(k=0.1, alpha1=0.2), "k must exceed alpha1"),
        (dict(alpha0=0.0), "alpha0 must be > 0"),
        (dict(alpha0=-1.0), "alpha0 must be > 0"),
        (dict(alpha1=0.0), "alpha1 must be > 0"),
        (dict(alpha1=-0.1), "alpha1 must be > 0"),
        (dict(delta_min=-1e-3), "delta_min must be >= 0"),
        (dict(k=float("nan")), "gain k must be finite"),
        (dict(alpha0=float("inf")), "gain alpha0 must be finite"),
        (dict(phase0=float("-inf")), "gain phase0 must be finite"),
        (dict(k="1.0"), "gain k must be a real number"),
        (dict(delta_min=True), "gain delta_min must be a real number"),
        (dict(alpha1=None), "gain alpha1 must be a real number"),
    ],
)
def test_bad_gains_raise_one_line_gain_error(kwargs, cause):
    with pytest.raises(GainError) as info:
        DixonGains(**kwargs)
    message = str(info.value)
    assert cause in message
    assert "\n" not in message
    assert isinstance(info.value, ValueError)


def test_validate_rechecks_and_returns_self():
    g = DixonGains()
    assert g.validate() is g


def test_k_below_twice_alpha1_warns():
    with pytest.warns(GainWarning, match=r"oscillator frequency grows like e\^\(\(2α1−k\)t\)"):
        DixonGains(k=0.3, alpha1=0.2)


@pytest.mark.parametrize("kwargs", [dict(), dict(k=0.3, alpha1=0.15), dict(k=10.0, alpha1=5.0, delta_min=0.0),
                                    dict(k=np.float64(1.0), alpha1=np.float32(0.25))])
def test_admissible_gains_do_not_warn(kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        DixonGains(**kwargs)


def test_defaults_satisfy_29_without_warning():
    g = DixonGains()
    assert g.k >= 2 * g.alpha1 > 0 and g.alpha0 > 0 and g.delta_min > 0
    assert (g.k, g.alpha0, g.alpha1, g.delta_min, g.phase0) == (1.0, 3.0, 0.4, 1e-3, 0.0)


def test_gains_are_frozen():
    g = DixonGains()
    with pytest.raises(AttributeError):
        g.k = 5.0  # type: ignore[misc]
