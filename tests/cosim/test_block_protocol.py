"""The optional members of the block protocol (``orchestrate.controllers.block``), on a user's block.

The master may ask a block only through the protocol; these tests use a block the project did not
write (a wrapper around the Dixon regulator that is no class the master knows) and check that each
optional member does what the protocol says: ``sampled_only`` refuses the continuous mode,
``loop_note`` keeps the run off the native loop and is recorded, ``failure_note`` is appended to a
divergence's likely cause, ``kernel_parameters`` is what lets the native loop run a block.
"""

from __future__ import annotations

import numpy as np
import pytest

from orchestrate.controllers.dixon.compiled import CompiledDixonRegulator
from orchestrate.controllers.dixon.gains import DixonGains
from orchestrate.controllers.dixon.regulator import DixonRegulator
from orchestrate.cosim.master import SimulationConfigError, SimulationError, simulate
from orchestrate.cosim.native_loop import native_support
from orchestrate.native_build import python_include
from orchestrate.plant.adapter import open_plant
from wrapped_block import Wrapped

POSE0 = (-1.0, -1.0, 0.5)


def _run(fmu, block, **kw):
    return simulate(open_plant(fmu), block, stop_time=kw.pop("stop_time", 0.5), step=0.01, initial_pose=POSE0, **kw)


def test_sampled_only_refuses_the_continuous_mode(built_fmus):
    fmu = built_fmus["Kinematic"]["ME3"]
    with pytest.raises(SimulationConfigError, match="^Wrapped samples at the communication step"):
        _run(fmu, Wrapped(DixonRegulator(DixonGains()), sampled_only=True), mode="continuous")
    assert _run(fmu, Wrapped(DixonRegulator(DixonGains()), sampled_only=False), mode="continuous").status == "completed"


def test_loop_note_keeps_the_block_off_the_native_loop_and_is_recorded(built_fmus):
    fmu = built_fmus["Kinematic"]["CS2"]
    note = "this block keeps its own clock"
    block = Wrapped(CompiledDixonRegulator(DixonGains()), loop_note=note)
    block.kernel_parameters = block.inner.kernel_parameters      # it could run natively but for its note
    assert native_support(open_plant(fmu), block) == note
    res = _run(fmu, block)
    assert res.meta["loop"] == "python" and res.meta["loop_note"] == note
    with pytest.raises(SimulationConfigError, match=f"^loop 'native' is not available: {note}$"):
        _run(fmu, block, loop="native")


@pytest.mark.skipif(python_include() is None, reason="the native loop needs Python.h")
def test_kernel_parameters_let_the_native_loop_run_a_block_bit_for_bit(built_fmus):
    fmu = built_fmus["Kinematic"]["CS2"]
    plain = Wrapped(CompiledDixonRegulator(DixonGains()))
    assert "compiled Dixon regulator only" in native_support(open_plant(fmu), plain)
    native = Wrapped(CompiledDixonRegulator(DixonGains()))
    native.kernel_parameters = native.inner.kernel_parameters
    assert native_support(open_plant(fmu), native) is None
    a, b = _run(fmu, native, loop="native"), _run(fmu, plain)
    assert a.meta["loop"] == "native" and b.meta["loop"] == "python"
    np.testing.assert_array_equal(a.data, b.data)     # the C loop's record is the Python loop's, bit for bit


def test_failure_note_is_appended_to_the_likely_cause(built_fmus):
    fmu = built_fmus["Kinematic"]["CS2"]
    note = "also the user's block's own filter"
    with pytest.raises(SimulationError) as err:
        _run(fmu, Wrapped(DixonRegulator(DixonGains()), fail_at=0.25, failure_note=note))
    msg = str(err.value)
    assert msg.startswith("the closed loop diverged or stalled after t = 0.24 s (float division by zero)")
    assert msg.endswith("; " + note)
    assert len(err.value.result) == 25                 # the rows before the failure kept
    with pytest.raises(SimulationError) as plain:
        _run(fmu, Wrapped(DixonRegulator(DixonGains()), fail_at=0.25))
    assert note not in str(plain.value) and str(plain.value) == msg[:-len("; " + note)]
