"""``simulate_isolated`` (orchestrate.cosim.isolated) against ``simulate`` run in this process, and the
naming of the FMI function behind a stack (orchestrate.plant.fmi_calls) against ctypes' own names.

The claim of the isolated run is that it changes nothing but where the simulation runs: the same
record, bit for bit (tolerance 0), the same status and meta, the same exceptions. The claim of
``fmi_function_in`` is that it names the FMI function a raw call of the adapter makes: the reference is
the name of the ctypes function object the call goes through (the symbol the FMU exports), recorded
by wrapping each raw call while a plant runs.
"""

from __future__ import annotations

import math
import sys
import threading

import numpy as np
import pytest

from c_fmus import build_standalone_c_fmu, c_fmus  # noqa: F401  (fixture)
from orchestrate.controllers.dixon.compiled import CompiledDixonRegulator
from orchestrate.controllers.dixon.gains import DixonGains
from orchestrate.controllers.dixon.regulator import DixonRegulator
from orchestrate.cosim.isolated import simulate_isolated
from orchestrate.cosim.master import SimulationConfigError, SimulationError, simulate
from orchestrate.cosim.open_loop import generic_plant
from orchestrate.native_build import python_include
from orchestrate.plant import fmi_calls
from orchestrate.plant.adapter import open_plant
from orchestrate.plant.fmi_calls import RAW_CALLS, fmi_function_in, parse_stack

GAINS = DixonGains(k=1.0, alpha0=3.0, alpha1=0.4)
START = (-1.0, -1.0, math.pi / 2)
SP = (0.0, 0.0, 0.0)


class _Sink:
    """A sink that keeps what it gets (start, chunks)."""

    chunk_rows = 128

    def __init__(self):
        self.started, self.chunks = None, []

    def start(self, names, meta, expected_rows):
        self.started = (tuple(names), expected_rows)

    def write(self, rows):
        self.chunks.append(np.array(rows))


def _pair(built_fmus, variant: str, compiled: bool, loop: str, solver: str = "rk4", **kw):
    ctrl = (lambda: CompiledDixonRegulator(GAINS, SP, sample_time=0.01)) if compiled else (lambda: DixonRegulator(GAINS, SP))
    args = dict(stop_time=3.0, step=0.01, initial_pose=START, solver=solver, loop=loop, **kw)
    a = simulate(open_plant(built_fmus["Kinematic"][variant]), ctrl(), **args)
    b = simulate_isolated(open_plant(built_fmus["Kinematic"][variant]), ctrl(), **args)
    return a, b


#: (variant, compiled law, loop, ME solver): CVode (the default) keeps its own state across the steps,
#: RK4 and the native loop are the fixed-step paths; CS plants ignore the solver.
CASES = [("ME3", False, "python", "rk4"), ("ME3", False, "python", "cvode"), ("ME2", True, "python", "cvode"),
         ("CS2", False, "python", "rk4"), ("CS3", True, "native", "rk4"), ("ME2", True, "native", "rk4")]


@pytest.mark.parametrize("variant, compiled, loop, solver", CASES)
def test_the_isolated_run_is_the_same_run(built_fmus, variant, compiled, loop, solver):
    if loop == "native" and python_include() is None:
        pytest.skip("no Python.h: the native loop cannot be built")
    a, b = _pair(built_fmus, variant, compiled, loop, solver)
    assert b.names == a.names and b.status == a.status == "completed"
    assert np.array_equal(a.data.view(np.uint64), b.data.view(np.uint64))
    assert b.meta == a.meta and b.meta["loop"] == loop


def test_the_isolated_run_streams_the_same_chunks(built_fmus):
    sink_a, sink_b = _Sink(), _Sink()
    args = dict(stop_time=3.0, step=0.01, initial_pose=START, solver="rk4", keep=False)
    a = simulate(open_plant(built_fmus["Kinematic"]["CS3"]), DixonRegulator(GAINS, SP), sink=sink_a, **args)
    b = simulate_isolated(open_plant(built_fmus["Kinematic"]["CS3"]), DixonRegulator(GAINS, SP), sink=sink_b, **args)
    assert sink_b.started == sink_a.started
    assert [len(c) for c in sink_b.chunks] == [len(c) for c in sink_a.chunks] == [128, 128, 45]
    assert np.array_equal(np.concatenate(sink_a.chunks), np.concatenate(sink_b.chunks))
    assert len(b) == 1 and np.array_equal(a.data, b.data)        # keep=False: the last row


def test_a_thread_running_in_the_parent_at_the_fork(built_fmus):
    """The store warms matplotlib up in a thread and the plots fork a child: a thread busy importing and
    drawing (holding the locks that take) while the simulation process is forked must not hang it."""
    from orchestrate.results.plots import warm_up

    stop = threading.Event()

    def busy():
        warm_up()
        while not stop.is_set():
            sys.getswitchinterval()
    t = threading.Thread(target=busy, daemon=True)
    t.start()
    try:
        a, b = _pair(built_fmus, "ME3", False, "python")
    finally:
        stop.set()
        t.join()
    assert np.array_equal(a.data, b.data)


def test_errors_of_the_child_are_raised_here(built_fmus):
    plant = open_plant(built_fmus["Kinematic"]["CS3"])
    with pytest.raises(SimulationConfigError, match="mode must be one of"):
        simulate_isolated(plant, DixonRegulator(GAINS, SP), stop_time=1.0, step=0.01, mode="bogus")
    with pytest.raises(SimulationConfigError, match="keep=False needs a sink"):
        simulate_isolated(plant, DixonRegulator(GAINS, SP), stop_time=1.0, step=0.01, keep=False)
    # a failure after rows: the same message and rows as in this process
    args = dict(stop_time=5.0, step=0.01, initial_pose=START)
    with pytest.raises(SimulationError) as here:
        simulate(open_plant(built_fmus["Kinematic"]["CS3"]), DixonRegulator(DixonGains(k=1e9), SP), **args)
    with pytest.raises(SimulationError) as there:
        simulate_isolated(open_plant(built_fmus["Kinematic"]["CS3"]), DixonRegulator(DixonGains(k=1e9), SP), **args)
    assert str(there.value) == str(here.value)
    assert there.value.result.status == here.value.result.status
    assert np.array_equal(there.value.result.data, here.value.result.data) and len(here.value.result) > 0


@pytest.mark.parametrize("loop", ["python", "native"])
def test_a_crash_after_several_chunks_keeps_every_row(tmp_path, loop):
    """The rows of the last, unfinished chunk come from the shared buffer (after 3 chunks were handed
    over through the pipe): all rows before the fault, bit for bit those of a run without it."""
    if loop == "native" and python_include() is None:
        pytest.skip("no Python.h: the native loop cannot be built")
    fmu = build_standalone_c_fmu("faulty", tmp_path, "faulty_cs")
    ctrl = (lambda: CompiledDixonRegulator(GAINS, SP, sample_time=0.01)) if loop == "native" else \
        (lambda: DixonRegulator(GAINS, SP))
    sink = _Sink()
    args = dict(stop_time=6.0, step=0.01, initial_pose=START, keep=False, sink=sink, loop=loop)
    ref = simulate(open_plant(fmu, _iface(tmp_path)), ctrl(), stop_time=6.0, step=0.01, initial_pose=START)
    with pytest.raises(SimulationError, match=r"faulty_cs.fmu crashed in fmi2DoStep \(SIGSEGV") as err:
        simulate_isolated(open_plant(fmu, _iface(tmp_path)), ctrl(),
                          start_values={"fault": 3, "where": 1, "t_fault": 4.5}, **args)
    rows = np.concatenate(sink.chunks)
    assert len(sink.chunks) == 4 and len(rows) == 451 and rows[-1, 0] == 4.5
    assert np.array_equal(rows, ref.data[:451])
    assert err.value.result.status.startswith("failed: faulty_cs.fmu crashed")


def _iface(folder):
    path = folder / "faulty.toml"
    path.write_text('plant = "kinematic"\n[inputs]\nv = "v"\nomega = "omega"\n'
                    '[outputs]\nx = "x"\ny = "y"\ntheta = "theta"\n')
    return path


# -- naming the FMI function --------------------------------------------------------------------------
def _record_raw_calls(plant, seen: list) -> None:
    """Wrap each raw call of an initialized plant: record ``(caller frame, ctypes function name)``."""
    def wrap(fn):
        def call(*args):
            f = sys._getframe(1)
            seen.append(((f.f_code.co_filename, f.f_lineno, f.f_code.co_name), fn.__name__))
            return fn(*args)
        return call
    for attr in RAW_CALLS:
        value = getattr(plant, attr, None)
        if isinstance(value, tuple):
            setattr(plant, attr, (wrap(value[0]), value[1]))
        elif value is not None:
            setattr(plant, attr, wrap(value))


def test_every_raw_call_of_the_adapter_is_named_as_ctypes_names_it(built_fmus, c_fmus):
    seen: list = []
    for path in (built_fmus["Kinematic"]["ME3"], built_fmus["Kinematic"]["ME2"], c_fmus["bouncing_ball"],
                 c_fmus["bouncing_ball3"]):
        plant = generic_plant(path)
        plant.initialize()
        _record_raw_calls(plant, seen)
        x, u = plant.states(), np.zeros(len(plant.input_roles))
        plant.set_inputs(u)
        plant.state_derivatives(0.0, x)
        plant.state_derivatives(0.1, x)
        plant.outputs()
        plant.event_indicators(0.1, x)
        plant.close()
    for variant in ("CS3", "CS2"):
        plant = open_plant(built_fmus["Kinematic"][variant])
        plant.initialize()
        _record_raw_calls(plant, seen)
        plant.outputs()
        plant.do_step(0.0, 0.01, np.zeros(2))
        plant.close()
    names = {name for _, name in seen}
    for frame, name in seen:
        assert fmi_function_in([frame], fmi3=name.startswith("fmi3")) == name, (frame, name)
    # every entry of the table was exercised, in both versions
    assert {n for pair in RAW_CALLS.values() for n in pair} <= names, sorted(names)


def test_fmpy_frames_and_other_frames():
    import fmpy

    fmpy_dir = fmpy.__file__.rsplit("/", 1)[0]
    adapter = fmi_calls._HERE / "adapter.py"
    frames = [(f"{fmpy_dir}/fmi1.py", 361, "_call"), (f"{fmpy_dir}/fmi2.py", 100, "fmi2EnterInitializationMode"),
              (f"{fmpy_dir}/fmi2.py", 200, "enterInitializationMode"), (str(adapter), 320, "initialize")]
    assert fmi_function_in(frames, fmi3=False) == "fmi2EnterInitializationMode"
    assert fmi_function_in(frames[2:], fmi3=False) is None          # an fmpy frame that is no FMI function
    assert fmi_function_in([(str(adapter), 1, "x")], fmi3=False) is None     # a line without a raw call
    assert fmi_function_in([("/elsewhere/master.py", 5, "simulate")] + frames, fmi3=False) is None
    assert fmi_function_in([("/elsewhere/hook.py", 5, "hook")] + frames, fmi3=False,
                           skip=["/elsewhere/hook.py"]) == "fmi2EnterInitializationMode"
    assert fmi_function_in([], fmi3=True) is None
    typed = fmi_calls._HERE / "typed_io.py"
    assert fmi_function_in([(str(typed), 1, "read")], fmi3=True) == "fmi3Get<type>"
    assert fmi_function_in([(str(typed), 1, "write")], fmi3=False) == "fmi2Set<type>"


def test_parse_stack_takes_the_last_dump():
    text = ("Stack (most recent call first):\n  File \"/a.py\", line 3 in old\n\n"
            "Fatal Python error: Segmentation fault\n\nCurrent thread 0x00007f (most recent call first):\n"
            "  File \"/b/adapter.py\", line 776 in do_step\n  File \"/b/master.py\", line 12 in <module>\n\n"
            "Extension modules: numpy.core._multiarray_umath (total: 1)\n")
    assert parse_stack(text) == [("/b/adapter.py", 776, "do_step"), ("/b/master.py", 12, "<module>")]
    assert parse_stack("") == [] and parse_stack("garbage\n\x00\n") == []
