"""Pytest helpers for users who test their own FMUs and runs with pytest.

    from orchestrate.testing import assert_in_tube, assert_converges, assert_exponential

    def test_my_plant(scenario_run):
        res = scenario_run({"plant": "MyRobot_ME3.fmu", "stop_time": 30})
        assert_converges(res, position_tol=0.01, heading_tol=0.02)
        assert_exponential(res, "V", rate=2 * 1.0, rel_tol=1e-3)
        assert_in_tube(res, "reference/result.csv", signals=["x", "y"], rel_tol=1e-3)

Each helper raises :class:`CheckFailed` (an :class:`AssertionError`) with a message that names the signal, the time and
the amount (like pytest's own ``assert`` explanations) and hides its own frame from the
traceback. None passes vacuously: each fails when it could check fewer points than its stated
``min_points``, when time is not finite and strictly increasing, or when lengths differ; an argument
that is not a finite number in its range, or a setpoint no one gave, is :class:`BadCheckArgument`
(a ``ValueError``: the test is wrong, not the plant). The fixtures of :mod:`orchestrate.testing.plugin` (``open_fmu``, ``scenario_run``)
reach every test once the package is installed: the plugin is registered through the
``pytest11`` entry point.
"""

from __future__ import annotations

from orchestrate.testing.assertions import (as_signals, assert_converges, assert_exponential, assert_in_tube,
                                            BadCheckArgument, CheckFailed, NotASignalSource)

__all__ = ["assert_in_tube", "assert_converges", "assert_exponential", "as_signals", "CheckFailed",
           "NotASignalSource", "BadCheckArgument"]
