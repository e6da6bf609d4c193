"""Checks of an FMU's ``<ModelStructure>`` dependencies by perturbation (through orchestrate.plant.adapter).

A known that is not listed in an unknown's ``dependencies`` must leave the unknown
bit-identical when it is perturbed. Every check returns, per unknown, the knowns seen to
change it (so a test can also show that it has teeth). The knowns perturbed follow the
FMI rules of the FMU (see orchestrate.compiler.dependencies):

* Model Exchange, Outputs and derivatives: time, states, inputs at random points, and
  (FMI 3) parameters -- set as start values before a re-initialization, the point
  being loaded again with SetTime/SetContinuousStates.
* Co-Simulation, Outputs at a communication point: inputs and (FMI 3) tunable parameters
  set after some doSteps, the outputs read again without stepping (what an output's list
  means in Co-Simulation is its direct feedthrough; over a doStep every output that
  follows a state would change), and the time, by initializing two instances at two
  start times from the same start values (the outputs after initialization are those of
  the first communication point).
* InitialUnknowns (both): inputs, ``initial="exact"`` start values and the start time.
"""

from __future__ import annotations

import numpy as np

from orchestrate.plant.interface import PlantInterface, RoleMap
from orchestrate.plant.adapter import Plant, open_plant

__all__ = ["test_plant", "check_me_runtime", "check_cs_runtime", "check_initial", "listed_dependencies"]

DELTA = 0.37


def test_plant(fmu) -> Plant:
    """The FMU with every input and output as a role (named as the variable), FMU units."""
    from fmpy import read_model_description

    md = read_model_description(str(fmu), validate=False)
    roles = {c: tuple(RoleMap(v.name, v.name) for v in md.modelVariables if v.causality == c)
             for c in ("input", "output")}
    return open_plant(fmu, PlantInterface("test", roles["input"], roles["output"], "test"))


test_plant.__test__ = False  # not a pytest test


def listed_dependencies(unknowns) -> tuple[list[str], list[set[str]]]:
    """Names of fmpy ``Unknown`` s and the names in their ``dependencies`` (never absent here)."""
    for u in unknowns:
        assert u.dependencies is not None, f"{u.variable.name} has no dependencies attribute"
    return [u.variable.name for u in unknowns], [{v.name for v in u.dependencies} for u in unknowns]


def _changed(base: np.ndarray, values: np.ndarray) -> set[int]:
    return set(np.nonzero(values != base)[0])


def _record(seen: list[set[str]], known: str, base: np.ndarray, values: np.ndarray) -> None:
    for i in _changed(base, values):
        seen[i].add(known)


def _assert_within(names: list[str], listed: list[set[str]], seen: list[set[str]], what: str) -> dict[str, set[str]]:
    for name, deps, changed in zip(names, listed, seen):
        assert changed <= deps, (what, name, sorted(changed - deps))
    return dict(zip(names, seen))


def _names(plant: Plant, causality: str) -> list[str]:
    return [v.name for v in plant.model_description.modelVariables if v.causality == causality]


def _inputs(plant: Plant) -> list[str]:
    inputs = [m.name for m in plant.interface.inputs]  # role order = FMU input order here
    assert set(inputs) == set(_names(plant, "input"))
    return inputs


def check_me_runtime(plant: Plant, rng, *, parameters: bool, points: int = 5) -> dict[str, set[str]]:
    """Outputs and derivatives of a Model Exchange FMU (see the module docstring)."""
    md = plant.model_description
    names, listed = listed_dependencies([*md.outputs, *md.derivatives])
    inputs = _inputs(plant)
    seen: list[set[str]] = [set() for _ in names]
    at_points = [(rng.uniform(0.0, 20.0), rng.normal(0.0, 1.5, plant.nx), rng.normal(0.0, 2.0, len(inputs)))
                 for _ in range(points)]

    def at(t, x, u):
        plant.derivatives(t, x, u)
        return plant.get_values(names)

    try:
        plant.initialize()
        bases = []
        for t, x, u in at_points:
            bases.append(base := at(t, x, u))
            _record(seen, "time", base, at(t + DELTA, x, u))
            for j, state in enumerate(plant.state_names):
                _record(seen, state, base, at(t, x + DELTA * np.eye(plant.nx)[j], u))
            for j, name in enumerate(inputs):
                _record(seen, name, base, at(t, x, u + DELTA * np.eye(len(inputs))[j]))
        for name in _names(plant, "parameter") if parameters else ():
            plant.initialize({name: plant.start_value(name) * 1.3 + 0.11})
            for base, (t, x, u) in zip(bases, at_points):
                _record(seen, name, base, at(t, x, u))
    finally:
        plant.close()
    return _assert_within(names, listed, seen, "ME run time")


def check_cs_runtime(plant: Plant, rng, *, parameters: bool, trials: int = 3) -> dict[str, set[str]]:
    """Outputs of a Co-Simulation FMU at communication points (see the module docstring)."""
    md = plant.model_description
    names, listed = listed_dependencies(md.outputs)
    inputs = _inputs(plant)
    params = _names(plant, "parameter") if parameters else []
    exact = [v.name for v in md.modelVariables if v.initial == "exact" or v.causality == "input"]
    seen: list[set[str]] = [set() for _ in names]
    try:
        for _ in range(trials):
            start = {name: plant.start_value(name) + rng.uniform(0.2, 0.6) for name in exact}
            t0 = rng.uniform(0.0, 5.0)
            # the time: the first communication point, at two start times
            plant.initialize(start, start_time=t0 + DELTA)
            shifted = plant.get_values(names)
            plant.initialize(start, start_time=t0)
            _record(seen, "time", plant.get_values(names), shifted)
            # inputs and parameters: after some steps, without stepping again
            t = t0
            for _ in range(3):
                plant.do_step(t, 0.05, rng.normal(0.0, 2.0, len(inputs)))
                t += 0.05
            u = rng.normal(0.0, 2.0, len(inputs))
            plant.set_inputs(u)
            base = plant.get_values(names)
            for j, name in enumerate(inputs):
                plant.set_inputs(u + DELTA * np.eye(len(inputs))[j])
                _record(seen, name, base, plant.get_values(names))
            plant.set_inputs(u)
            for name in params:
                value = plant.get_values([name])[0]
                plant.set_values([name], [value * 1.3 + 0.11])
                _record(seen, name, base, plant.get_values(names))
                plant.set_values([name], [value])
            assert np.array_equal(plant.get_values(names), base)  # everything restored
    finally:
        plant.close()
    return _assert_within(names, listed, seen, "CS communication point")


def check_initial(plant: Plant, rng, piecewise_constant: tuple[str, ...] = ()) -> dict[str, set[str]]:
    """InitialUnknowns: inputs, ``initial="exact"`` start values and the start time.

    ``piecewise_constant``: outputs that are constant between events (mode flags), exempt from the
    check that every initial unknown moves with some known.
    """
    md = plant.model_description
    names, listed = listed_dependencies(md.initialUnknowns)
    knowns = [v.name for v in md.modelVariables if v.initial == "exact" or v.causality == "input"]

    def initial_values(start_values, start_time=0.25):  # off t = 0, where products with t vanish
        plant.initialize(start_values, start_time=start_time)
        try:
            return plant.get_values(names)
        finally:
            plant.close()

    # from a point off the all-zero start (where products of states vanish)
    point = {name: plant.start_value(name) + rng.uniform(0.2, 0.6) for name in knowns}
    base = initial_values(point)
    seen: list[set[str]] = [set() for _ in names]
    _record(seen, "time", base, initial_values(point, start_time=0.9))
    for known in knowns:
        _record(seen, known, base, initial_values(point | {known: point[known] * 1.3 + 0.11}))
    result = _assert_within(names, listed, seen, "initialization")
    for name, changed in result.items():
        assert changed or name in piecewise_constant, name  # every initial unknown moves with something: the check has teeth
    return result
