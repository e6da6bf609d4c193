"""``Plant.set_interface``: a plant read once takes another interface before it is initialized
(``run --record`` appends recorded variables to the roles this way instead of opening the FMU again).

References, none of them the rebinding code: the Kinematic FMU's own kinematics (5) -- ``der(x) = v
cos(theta)``, ``der(theta) = omega`` -- at a state and input chosen here; the hand-written C FMU
``discrete_io`` (tests/plant/fmus_c, not made by the project's compiler), whose Integer output
``doubled`` is ``2 n_in`` by its C source.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from c_fmus import c_fmus  # noqa: F401  (fixture)

from orchestrate.cosim.open_loop import generic_plant
from orchestrate.plant.adapter import Plant, PlantError, open_plant
from orchestrate.plant.interface import PlantInterface, RoleMap
from orchestrate.plant.record import recording_interface


def test_recorded_outputs_follow_the_kinematics_after_set_interface(built_fmus):
    plant = open_plant(built_fmus["Kinematic"]["ME3"])
    try:
        plain = plant.interface
        plant.set_interface(recording_interface(plant, ["der(x)", "der(theta)"]))
        assert plant.output_roles == ("x", "y", "theta", "der(x)", "der(theta)")
        plant.initialize({})
        x = np.array([0.3, -0.2, 0.7])                   # x, y, theta of the FMU's state order
        assert plant.state_names == ("x", "y", "theta")
        u = np.array([0.4, -1.1])                        # v [m/s], omega [rad/s]
        y = plant.outputs_at(0.0, x, u)
        # (5): exact up to the FMU's libm cos against Python's (a few ulp of |v| < 1)
        np.testing.assert_allclose(y, [0.3, -0.2, 0.7, 0.4 * math.cos(0.7), -1.1], rtol=0, atol=1e-15)
        with pytest.raises(PlantError, match="while the FMU is initialized"):
            plant.set_interface(plain)                   # a live instance keeps its interface
        plant.close()
        plant.set_interface(plain)                       # back to the roles alone: states again
        assert plant.output_roles == ("x", "y", "theta")
        plant.initialize({})
        np.testing.assert_array_equal(plant.outputs_at(0.0, x, u), x)
    finally:
        plant.release()


def test_a_typed_output_binds_and_unbinds_the_typed_path(c_fmus):
    plant = generic_plant(c_fmus["discrete_io"], ["y"])
    try:
        assert "outputs" not in vars(plant)              # Float64 outputs only: the class's fast path
        plant.set_interface(PlantInterface("generic", plant.interface.inputs,
                                           plant.interface.outputs + (RoleMap("doubled", "doubled"),)))
        assert "outputs" in vars(plant)                  # the typed path, bound in the fast path's place
        plant.initialize({})
        n_in = plant.input_roles.index("n_in")
        u = np.zeros(len(plant.input_roles))
        u[plant.input_roles.index("k")] = 1.0
        u[n_in] = 3.0
        plant.set_inputs(u)
        plant.handle_event(0.0, plant.states())          # a discrete input is taken at an event
        assert plant.outputs()[1] == 6.0                 # doubled = 2 n_in (the C source)
        plant.close()
        plant.set_interface(PlantInterface("generic", plant.interface.inputs, plant.interface.outputs[:1]))
        assert "outputs" not in vars(plant) and plant.output_roles == ("y",)
    finally:
        plant.release()


def test_set_interface_refuses_a_role_the_fmu_lacks(built_fmus):
    plant = Plant(built_fmus["Kinematic"]["ME3"])
    try:
        with pytest.raises(PlantError):
            plant.set_interface(PlantInterface("kinematic", plant.interface.inputs,
                                               plant.interface.outputs + (RoleMap("nope", "nope"),)))
    finally:
        plant.release()


def _counting(monkeypatch, counts: dict) -> None:
    """Count the FMU's reads (fmpy's read_model_description, in the adapter), extractions (the adapter's
    temporary folders, kept in ``counts["dirs"]``) and instantiations (fmpy's ``instantiate``)."""
    import tempfile

    from fmpy.fmi2 import FMU2Model, FMU2Slave
    from fmpy.fmi3 import FMU3Model, FMU3Slave

    import orchestrate.plant.adapter as adapter

    def counted(key, fn):
        def call(*args, **kwargs):
            counts[key] = counts.get(key, 0) + 1
            out = fn(*args, **kwargs)
            if key == "extract":
                counts.setdefault("dirs", []).append(out)
            return out
        return call
    monkeypatch.setattr(adapter, "read_model_description", counted("read", adapter.read_model_description))
    monkeypatch.setattr(tempfile, "mkdtemp", counted("extract", tempfile.mkdtemp))
    for cls in (FMU2Model, FMU2Slave, FMU3Model, FMU3Slave):
        monkeypatch.setattr(cls, "instantiate", counted("instantiate", cls.instantiate))


@pytest.mark.parametrize("variant", ["ME3", "CS2"])
def test_generic_plant_reads_extracts_and_instantiates_the_fmu_once(built_fmus, monkeypatch, variant):
    from orchestrate.cosim.open_loop import simulate_fmu

    path = built_fmus["Kinematic"][variant]
    counts: dict = {}
    _counting(monkeypatch, counts)
    plant = generic_plant(path)
    try:
        assert (counts["read"], counts["extract"]) == (1, 1)
        iface = plant.interface
        assert plant.input_roles == ("v", "omega") and plant.output_roles == ("x", "y", "theta")
    finally:
        plant.release()
    counts.clear()
    res = simulate_fmu(path, stop_time=0.5, output_interval=0.1,
                       input={"v": ([0.0, 0.5], [0.4, 0.4]), "omega": ([0.0, 0.5], [-1.1, -1.1])})
    assert (counts["read"], counts["extract"], counts["instantiate"]) == (1, 1, 1)
    # The same outputs as a plant opened with that interface from the start (the former second open),
    # at a state and input chosen here; and against the kinematics (5), der(x) = v cos(theta).
    plant, same = generic_plant(path), Plant(path, iface)
    try:
        for p in (plant, same):
            p.initialize({})
        u = np.array([0.4, -1.1])
        if variant == "ME3":
            x = np.array([0.3, -0.2, 0.7])
            np.testing.assert_array_equal(plant.derivatives(0.0, x, u), same.derivatives(0.0, x, u))
            np.testing.assert_allclose(plant.derivatives(0.0, x, u)[0], 0.4 * math.cos(0.7), rtol=0, atol=1e-15)
            np.testing.assert_array_equal(plant.outputs_at(0.0, x, u), same.outputs_at(0.0, x, u))
        else:
            for p in (plant, same):
                p.do_step(0.0, 0.01, u)
            np.testing.assert_array_equal(plant.outputs(), same.outputs())
    finally:
        plant.release()
        same.release()
    assert np.all(np.isfinite(res["x"])) and res["time"][-1] == pytest.approx(0.5)


def test_generic_plant_refusing_an_output_leaves_no_extracted_folder(built_fmus, monkeypatch):
    import os

    counts: dict = {}
    _counting(monkeypatch, counts)
    with pytest.raises(PlantError, match="lacks variable 'nope'") as info:
        generic_plant(built_fmus["Kinematic"]["ME3"], ["x", "nope"])
    # Removed when refused, not when the plant is collected: the traceback (held by ``info``) keeps
    # generic_plant's frame, and with it the plant, alive here.
    assert info.tb is not None
    assert counts["extract"] == 1 and not os.path.exists(counts["dirs"][0])
