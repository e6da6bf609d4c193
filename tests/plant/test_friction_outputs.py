"""The friction plant's extra outputs in ``result.csv`` (issue 17): applied voltages, friction torques,
stuck flags, recorded as optional output roles, in SI, for the project's FMUs and through an interface file.

References and why they are independent of the master's recording:

* fmpy's own ``simulate_fmu`` of the same CS FMU, driven by the voltage commands the run recorded (a
  piecewise-constant table), its outputs read by fmpy's loop, not by the project's adapter;
* the amplifier's closed form ``min(max(V, -V_max), V_max)`` with ``V_max`` read from the FMU's
  modelDescription.xml, applied to the recorded command columns;
* the compiler's relation hysteresis (``orchestrate.compiler.frontend.HYSTERESIS``) for the speed a
  wheel keeps when it sticks after sliding (the model has no ``reinit``, see its documentation).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu

from orchestrate.cli import main
from orchestrate.compiler.frontend import HYSTERESIS
from orchestrate.compiler.pipeline import models_of_kind
from orchestrate.plant.adapter import open_plant
from orchestrate.plant.inspect_fmu import inspect_fmu
from orchestrate.plant.interface import (FRICTION_OUTPUTS, InterfaceError, check_interface, default_interface,
                                         interface_from_dict)
from orchestrate.units import ROLE_UNIT

from test_inspect_fmu import fmi2_fmu

STOP, STEP = 2.0, 1e-3
#: Unit each new column is in (SI; the flags dimensionless, no unit declared).
WANT_UNIT = {"V_R_applied": "V", "V_L_applied": "V", "tau_f_R": "N.m", "tau_f_L": "N.m", "stuck_R": None, "stuck_L": None}
#: A wheel that sticks after sliding keeps the speed at which the crossing of zero was located: within a
#: few hysteresis bands HYSTERESIS * (1 + |w|) of zero (3.7e-10 rad/s measured with HYSTERESIS = 1e-10).
STUCK_SPEED = 10 * HYSTERESIS


@pytest.fixture(scope="module")
def fmus(built_fmus):
    return built_fmus["MotorDrivenFriction"]


def _start(fmu, name: str) -> float:
    return float(next(v.start for v in read_model_description(str(fmu)).modelVariables if v.name == name))


def _run(fmu, controller: str, out, extra=()) -> np.ndarray:
    args = ["run", "--controller", controller, "--plant", str(fmu), "--stop-time", str(STOP), "--step", str(STEP),
            "--out", str(out), "--no-plots", "--quiet", *extra]
    assert main(args) == 0
    return np.genfromtxt(out / "result.csv", delimiter=",", names=True)


@pytest.fixture(scope="module")
def runs(fmus, tmp_path_factory):
    outs = {"ME3": (tmp_path_factory.mktemp("ME3"), "backstepping-voltage"),
            "CS3": (tmp_path_factory.mktemp("CS3"), "backstepping-current")}
    return {v: _run(fmus[v], c, out) for v, (out, c) in outs.items()} | {"out": {v: o for v, (o, _) in outs.items()}}


@pytest.mark.parametrize("variant", ["ME3", "CS3"])
def test_the_columns_are_recorded_in_si(fmus, runs, variant):
    plant = open_plant(fmus[variant])
    try:
        units = {m.role: m.unit for m in plant.interface.outputs}
    finally:
        plant.close()
    assert {r: units.get(r, "missing") for r in FRICTION_OUTPUTS} == WANT_UNIT
    assert all(ROLE_UNIT[r] == (u or "") for r, u in WANT_UNIT.items())
    # summary.json names the columns' units; its table writes a dimensionless column as "1" (like delta_d)
    units = json.loads((runs["out"][variant] / "summary.json").read_text())["units"]
    assert {r: units[r] for r in FRICTION_OUTPUTS} == {r: u or "1" for r, u in WANT_UNIT.items()}


@pytest.mark.parametrize("variant", ["ME3", "CS3"])
def test_the_amplifier_and_the_stuck_flags(fmus, runs, variant):
    r, v_max = runs[variant], _start(fmus[variant], "V_max")
    assert set(FRICTION_OUTPUTS) <= set(r.dtype.names)
    for s in "RL":
        applied, cmd = r[f"V_{s}_applied"], r[f"V_{s}"]
        assert np.abs(applied).max() <= v_max
        # row k holds the outputs at t_k, before the command of row k is set: the command of row k - 1 is applied
        assert np.array_equal(applied[1:], np.clip(cmd[:-1], -v_max, v_max))
        assert applied[0] == 0.0                      # the FMU's start value V_R = 0
        stuck = r[f"stuck_{s}"]
        assert set(np.unique(stuck)) <= {0.0, 1.0}
        assert 0 < stuck.sum() < len(stuck)           # both modes occur in the run
        assert np.abs(r[f"w_{s}"][stuck == 1]).max() <= STUCK_SPEED
        assert np.all(np.isfinite(r[f"tau_f_{s}"])) and np.abs(r[f"tau_f_{s}"]).max() > 0


def test_the_columns_equal_fmpys_run_of_the_same_fmu(fmus, runs):
    """CS3 by fmpy's Co-Simulation loop at the same communication step, with the recorded commands as
    a piecewise-constant input (a repeated time at each jump): the same doStep sequence, so the same
    values to rounding of the communication times (fmpy's t = n h against the master's own sum), which
    the FMU's error-controlled steps and the events located inside them carry on. Row 0
    is left out: fmpy sets the t = 0 input before it reads the first outputs, the master records the
    outputs before the controller's first command (the applied voltage there is the start value, 0)."""
    r = runs["CS3"]
    t = r["time"]
    rows = [(t[k], r["V_R"][k], r["V_L"][k]) for k in range(len(t) - 1)]
    table = np.array([row for k, (tk, vr, vl) in enumerate(rows) for row in ((tk, vr, vl), (t[k + 1], vr, vl))],
                     dtype=[("time", float), ("V_R", float), ("V_L", float)])
    ref = simulate_fmu(str(fmus["CS3"]), stop_time=STOP, output_interval=STEP, input=table,
                       output=list(FRICTION_OUTPUTS) + ["w_R", "w_L"])
    assert len(ref) == len(t) and np.allclose(ref["time"], t, rtol=0, atol=1e-12)
    for name in FRICTION_OUTPUTS + ("w_R", "w_L"):
        span = np.ptp(ref[name]) or 1.0
        # measured: flags and voltages identical, torques up to 2.8e-12, speeds 3e-14 of their range (the
        # rounding of t moves the steps and the events located to 1e-12 of a step; a wrong command or a
        # row off by one step would be 1e-3 or more)
        assert np.abs(r[name][1:] - ref[name][1:]).max() <= 1e-10 * span, name


def test_a_motor_driven_run_has_none_of_the_columns(built_fmus, tmp_path):
    r = _run(built_fmus["MotorDriven"]["ME3"], "backstepping-voltage", tmp_path / "md", ["--stop-time", "0.05"])
    assert not set(FRICTION_OUTPUTS) & set(r.dtype.names)
    plants = set(models_of_kind("plant")) - {"MotorDrivenFriction"}
    assert plants >= {"Kinematic", "RigidBody", "MotorDriven", "MotorDrivenFlat"}   # not vacuous
    for plant in plants:
        for path in built_fmus[plant].values():
            md = read_model_description(str(path))
            names = {v.name for v in md.modelVariables}
            inputs = {v.name for v in md.modelVariables if v.causality == "input"}
            assert not set(FRICTION_OUTPUTS) & set(default_interface(names, inputs).output_roles), path


def test_an_interface_file_maps_a_role_to_another_name(fmus, tmp_path):
    """stuck_L mapped to the FMU's stuck_R: the column stuck_L is then the right wheel's flag."""
    iface = tmp_path / "swap.toml"
    iface.write_text('plant = "motor_driven"\n[outputs]\nstuck_L = "stuck_R"\ntau_f_R = { name = "tau_f_R", unit = "N.m" }\n')
    r = _run(fmus["CS3"], "backstepping-current", tmp_path / "out", ["--interface", str(iface), "--stop-time", "0.5"])
    assert "stuck_L" in r.dtype.names and "stuck_R" not in r.dtype.names and "tau_f_R" in r.dtype.names
    ref = simulate_fmu(str(fmus["CS3"]), stop_time=0.5, output_interval=STEP, output=["stuck_R"],
                       input=np.array([(0.0, 0.0, 0.0)], dtype=[("time", float), ("V_R", float), ("V_L", float)]))
    assert ref["stuck_R"][0] == r["stuck_L"][0] == 1.0     # both wheels at rest at the start
    assert 0 < r["stuck_L"].sum() < len(r)                   # and the right wheel breaks away


def test_a_role_mapped_to_the_wrong_dimension_is_refused(fmus):
    md = read_model_description(str(fmus["ME3"]))
    for outputs, msg in (({"V_R_applied": "tau_f_R"}, "does not convert to V"),
                         ({"tau_f_L": {"name": "tau_f_L", "unit": "V"}}, "the file says unit 'V'")):
        iface = interface_from_dict({"plant": "motor_driven", "outputs": outputs}, "t.toml")
        with pytest.raises(InterfaceError, match=msg):
            check_interface(iface, md)


def test_inspect_suggests_the_new_roles_by_name(tmp_path):
    """A foreign motor-driven FMU: its amplifier output, friction torque and lock flag are proposed
    for the new roles, the required roles keep their variables."""
    path = fmi2_fmu(tmp_path / "Other.fmu", [
        ("drive.voltage_right", "input", "V"), ("drive.voltage_left", "input", "V"),
        ("body.x", "output", "m"), ("body.y", "output", "m"), ("body.phi", "output", "rad"),
        ("body.v", "output", "m/s"), ("body.w", "output", "rad/s"),
        ("motor.current_right", "output", "A"), ("motor.current_left", "output", "A"),
        ("amp.V_R_sat", "output", "V"), ("amp.V_L_sat", "output", "V"),
        ("wheel.friction_torque_r", "output", "N.m"), ("brake.locked[1]", "output"),
    ])
    toml = inspect_fmu(path).toml
    for line in ('V_R = "drive.voltage_right"', 'i_L = "motor.current_left"', 'V_R_applied = "amp.V_R_sat"',
                 'V_L_applied = "amp.V_L_sat"', 'tau_f_R = "wheel.friction_torque_r"', 'stuck_R = "brake.locked[1]"'):
        assert any(l.startswith(line) for l in toml.splitlines()), (line, toml)


def test_the_motors_plot_shows_the_limit_the_applied_voltages_and_the_stuck_spans(fmus, runs):
    """The motors panel of the CS3 run: +-V_max (the run's meta, read from the FMU) as two horizontal
    lines, the applied voltages drawn as recorded, one shaded span set per wheel; without the
    friction columns (a MotorDriven-like record) none of them."""
    from matplotlib.collections import PolyCollection
    from matplotlib.figure import Figure

    from orchestrate.results.plots import draw_motors
    from orchestrate.results.result import SimulationResult

    r, out = runs["CS3"], runs["out"]["CS3"]
    meta = json.loads((out / "summary.json").read_text())["meta"]
    v_max = _start(fmus["CS3"], "V_max")
    assert meta["amplifier"] == {"V_max": v_max}
    names = r.dtype.names
    full = SimulationResult(names, np.column_stack([r[n] for n in names]), meta, "completed")
    keep = [n for n in names if n not in FRICTION_OUTPUTS]
    bare = SimulationResult(keep, np.column_stack([r[n] for n in keep]), meta, "completed")
    for res, with_friction in ((full, True), (bare, False)):
        ax = Figure().add_subplot()
        draw_motors(ax, res)
        lines = {l.get_label(): l for l in ax.get_lines()}
        limits = [l for l in ax.get_lines() if list(l.get_ydata()) in ([v_max, v_max], [-v_max, -v_max])]
        shaded = [c for c in ax.collections if isinstance(c, PolyCollection)]
        spans = [c.get_label() for c in shaded]
        if with_friction:
            assert np.array_equal(lines["V_R_applied [V]"].get_ydata(), r["V_R_applied"])
            assert len(limits) == 2 and spans == ["R wheel stuck", "L wheel stuck"]
            for c, s in zip(shaded, "RL"):    # the shading covers the rows of stuck == 1, and only those
                t, stuck = r["time"], r[f"stuck_{s}"]
                inside = np.zeros(len(t), bool)
                for path in c.get_paths():
                    x = path.vertices[:, 0]
                    inside |= (t >= x.min()) & (t <= x.max())
                assert np.array_equal(inside, stuck == 1), s
        else:
            assert "V_R_applied [V]" not in lines and not limits and not spans
