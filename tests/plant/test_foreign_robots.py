"""Robot FMUs from other tools (pythonfmu3: FMI 3 CS with declared units; pythonfmu: FMI 2 CS
without units), with foreign names and units, swapped in through interface files -- right ones
and wrong ones -- and checked against the project's own Kinematic FMU under the same controller.

Both robots integrate the unicycle kinematics with RK4 on 1 ms sub-steps inside ``doStep``, as the
project's Co-Simulation FMU does, so the closed loops agree to the rounding of the unit
conversions (mm, deg): 1e-9 m, 1e-9 rad.
"""

from __future__ import annotations

import math
import zipfile

import numpy as np
import pytest

from orchestrate.cli import main
from orchestrate.controllers.dixon.gains import DixonGains
from orchestrate.controllers.dixon.regulator import DixonRegulator
from orchestrate.cosim.master import simulate
from orchestrate.cosim.open_loop import simulate_fmu
from orchestrate.plant.adapter import PlantError, open_plant
from orchestrate.plant.safety import FMUSafetyError, check_fmu_archive
from orchestrate.units import to_si_factor

from pythonfmu_robots import pythonfmu_robots  # noqa: F401  (fixture)

GAINS, GOAL, START = DixonGains(k=1.0, alpha0=3.0, alpha1=0.4), (0.5, -0.3, 0.2), (-1.0, 0.7, 2.5)

NAMES_ONLY = """
plant = "kinematic"
[inputs]
v = "cmd.lin"
omega = "cmd.ang"
[outputs]
x = "pose.x_mm"
y = "pose.y_mm"
theta = "pose.heading"
"""

WITH_UNITS = """
plant = "kinematic"
[inputs]
v = { name = "cmd.lin", unit = "m/s" }
omega = { name = "cmd.ang", unit = "deg/s" }
[outputs]
x = { name = "pose.x_mm", unit = "mm" }
y = { name = "pose.y_mm", unit = "mm" }
theta = { name = "pose.heading", unit = "deg" }
"""


def _closed_loop(plant, **kw):
    return simulate(plant, DixonRegulator(GAINS, GOAL), stop_time=10.0, step=0.01, **kw)


def _start_values():
    """The pythonfmu3 robot takes its start pose as parameters (mm, deg)."""
    return {"start.x_mm": START[0] * 1e3, "start.y_mm": START[1] * 1e3, "start.heading": math.degrees(START[2])}


@pytest.mark.parametrize("robot, text", [("fmi3", NAMES_ONLY), ("fmi3", WITH_UNITS), ("fmi2", WITH_UNITS)])
def test_foreign_robot_under_the_regulator_matches_the_project_plant(built_fmus, pythonfmu_robots, tmp_path,
                                                                     robot, text):
    """The pythonfmu3 robot with units left out of the file (taken from the FMU: mm, deg/s, deg),
    with them given, and the unit-less pythonfmu robot with them given (it has no start-pose
    parameters: both sides start at the origin), each against the project's CS FMU of its FMI version."""
    iface = tmp_path / "robot.toml"
    iface.write_text(text)
    plant = open_plant(pythonfmu_robots[robot], iface)
    assert [m.unit for m in plant.interface.outputs] == ["mm", "mm", "deg"]
    own = open_plant(built_fmus["Kinematic"]["CS3" if robot == "fmi3" else "CS2"])
    if robot == "fmi3":
        res, ref = _closed_loop(plant, start_values=_start_values()), _closed_loop(own, initial_pose=START)
    else:
        res, ref = _closed_loop(plant), _closed_loop(own)
    for c in ("x", "y", "theta", "v", "omega"):
        assert np.max(np.abs(res[c] - ref[c])) < 1e-9, c
    assert res.errors()["position_err"][-1] < 0.5 * res.errors()["position_err"][0]     # it is regulating


def test_co_simulation_outputs_are_converted_to_si(pythonfmu_robots, tmp_path):
    """Mutation of issue 13: Plant.outputs() on a Co-Simulation plant dropping the unit scale survived."""
    iface = tmp_path / "robot.toml"
    iface.write_text(NAMES_ONLY)
    plant = open_plant(pythonfmu_robots["fmi3"], iface)
    plant.initialize({"start.x_mm": 1500.0, "start.y_mm": -250.0, "start.heading": 90.0})
    np.testing.assert_allclose(plant.outputs(), [1.5, -0.25, math.pi / 2], rtol=1e-15)
    plant.do_step(0.0, 0.5, np.array([0.2, math.degrees(0.0)]))      # 0.2 m/s straight along +y
    np.testing.assert_allclose(plant.outputs(), [1.5, -0.25 + 0.1, math.pi / 2], rtol=0, atol=1e-12)
    plant.close()


def test_integer_and_boolean_outputs_of_a_pythonfmu_fmu(pythonfmu_robots):
    res = simulate_fmu(pythonfmu_robots["fmi2"], stop_time=1.0, output_interval=0.1,
                       input={"cmd.lin": ([0, 0.5, 0.5, 1], [0, 0, 1, 1])})
    assert res["steps"].tolist() == list(range(11))              # fmi2GetInteger: doStep calls so far
    assert res["moving"].tolist() == [0] * 6 + [1] * 5           # fmi2GetBoolean, 0/1
    np.testing.assert_allclose(res["pose.x_mm"][-1], 500.0, atol=1e-9)


# -- wrong interface files: exit 2, one line naming role, variable and problem --------------------

WRONG = {
    "measurement mapped to an input": ("x = \"pose.x_mm\"", "x = \"cmd.lin\"",
                                       "output role 'x' -> variable 'cmd.lin': it is an input variable, neither an output nor a state"),
    "command mapped to an output": ("v = \"cmd.lin\"", "v = \"pose.x_mm\"",
                                    "input role 'v' -> variable 'pose.x_mm': it is an output variable, not an input"),
    "unit of another dimension": ("theta = \"pose.heading\"", "theta = { name = \"pose.heading\", unit = \"m\" }",
                                  "output role 'theta' -> variable 'pose.heading': the file says unit 'm' but the FMU declares 'deg'"),
    "unit contradicting the FMU": ("theta = \"pose.heading\"", "theta = { name = \"pose.heading\", unit = \"rad\" }",
                                   "the file says unit 'rad' but the FMU declares 'deg'"),
    "unknown role": ("[outputs]", "[outputs]\nspeed = \"pose.x_mm\"", "[outputs] has unknown role(s) speed"),
    "unknown input role": ("[inputs]", "[inputs]\nthrottle = \"cmd.lin\"", "[inputs] has unknown role(s) throttle"),
}


@pytest.mark.parametrize("case", list(WRONG))
def test_wrong_interface_file_exits_2_naming_role_variable_and_problem(pythonfmu_robots, tmp_path, capsys, case):
    old, new, expected = WRONG[case]
    iface = tmp_path / "robot.toml"
    assert old in NAMES_ONLY
    iface.write_text(NAMES_ONLY.replace(old, new, 1))
    rc = main(["run", "--plant", str(pythonfmu_robots["fmi3"]), "--interface", str(iface), "--out",
               str(tmp_path / "out"), "--quiet", "--stop-time", "0.1"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and expected in err[0], err
    assert not (tmp_path / "out" / "result.csv").exists()


def test_a_unit_of_the_wrong_dimension_in_a_unit_less_fmu(pythonfmu_robots, tmp_path):
    iface = tmp_path / "robot.toml"
    iface.write_text(WITH_UNITS.replace('unit = "deg" }', 'unit = "mm" }'))
    with pytest.raises(PlantError, match="output role 'theta' -> variable 'pose.heading': unit 'mm' does not "
                                         "convert to rad, the unit of 'theta'"):
        open_plant(pythonfmu_robots["fmi2"], iface)


def test_rpm_is_one_revolution_per_minute():
    """Mutation of issue 13: the rpm factor 2 pi / 60 replaced by 2 pi survived. 60 rpm is one turn
    (2 pi rad) per second; 1 rpm = 0.10471975511965977 rad/s (NIST SP 811, B.8)."""
    assert 60 * to_si_factor("rpm") == pytest.approx(2 * math.pi, rel=1e-15)
    assert to_si_factor("rpm") == pytest.approx(0.10471975511965977, rel=1e-15)


def test_binaries_message_names_only_platforms_holding_a_binary(pythonfmu_robots, tmp_path):
    """A win64-only FMU (the Linux binary removed, its empty folder kept)."""
    src = pythonfmu_robots["fmi2"]
    win = tmp_path / "WinOnly.fmu"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(win, "w") as zout:
        for info in zin.infolist():
            if info.filename.startswith("binaries/linux64/"):
                continue
            zout.writestr(info, zin.read(info.filename))
        zout.writestr("binaries/linux64/", b"")
        zout.writestr("binaries/darwin64/", b"")
    with pytest.raises(FMUSafetyError) as err:
        check_fmu_archive(win)
    assert "has binaries for: win64)" in str(err.value) and "linux64" not in str(err.value).split("(")[-1]


# -- inspect --write-interface ----------------------------------------------------------------------

def test_inspect_writes_an_interface_with_all_five_roles_from_units_and_names(pythonfmu_robots, tmp_path, capsys):
    """Issue 13: on the pythonfmu3 robot (cmd.lin [m/s], cmd.ang [deg/s], pose.x_mm, pose.y_mm [mm],
    pose.heading [deg]) the suggestions give all five roles; the file written runs as is and
    reproduces the hand-written interface's mapping."""
    out = tmp_path / "suggested.toml"
    rc = main(["inspect", str(pythonfmu_robots["fmi3"]), "--write-interface", str(out)])
    text = capsys.readouterr().out
    assert rc == 1 and out.is_file()          # 1: not usable as is (names differ) -- but the file is
    assert "ambiguous: one of 2 variables in m units" in text     # pose.y_mm as a candidate for x
    plant = open_plant(pythonfmu_robots["fmi3"], out)
    assert plant.interface.kind == "kinematic"
    assert [(m.role, m.name) for m in plant.interface.inputs] == [("v", "cmd.lin"), ("omega", "cmd.ang")]
    assert [(m.role, m.name, m.unit) for m in plant.interface.outputs] == [
        ("x", "pose.x_mm", "mm"), ("y", "pose.y_mm", "mm"), ("theta", "pose.heading", "deg")]
    assert [m.unit for m in plant.interface.inputs] == ["m/s", "deg/s"]


# -- what the adapter does not support is refused with one line naming it ---------------------------

def _with_variables(src, dst, xml: str):
    """A copy of ``src`` whose modelDescription.xml declares the extra variables ``xml``."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for info in zin.infolist():
            data = zin.read(info.filename)
            if info.filename == "modelDescription.xml":
                data = data.replace(b"</ModelVariables>", xml.encode() + b"</ModelVariables>")
            zout.writestr(info, data)
    return dst


@pytest.mark.parametrize("xml, message", [
    ('<Clock name="tick" valueReference="90" causality="input" intervalVariability="constant" '
     'intervalDecimal="0.1"/>', "FMI 3 clocks are not supported (clock variable 'tick')"),
    ('<Float64 name="gain" valueReference="93" causality="parameter" variability="tunable" start="2"/>'
     '<Float64 name="arr" valueReference="92" causality="output"><Dimension valueReference="93"/></Float64>',
     "array 'arr' takes a size from 'gain', which is parameter tunable, not a structural parameter or a constant"),
])
def test_clocks_and_arrays_sized_by_a_tunable_parameter_are_refused_in_one_line(pythonfmu_robots, tmp_path, capsys,
                                                                               xml, message):
    """Issue 22 lifted the refusal of String inputs and of arrays (tests/plant/test_fmi3_names.py);
    what stays refused: clocks, and an array whose size could change during the run."""
    fmu = _with_variables(pythonfmu_robots["fmi3"], tmp_path / "Odd.fmu", xml)
    rc = main(["simulate", str(fmu), "--out", str(tmp_path / "out"), "--no-plots"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and message in err[0], err


def test_a_string_input_that_nothing_drives_keeps_its_start_value(pythonfmu_robots, tmp_path, capsys):
    """Issue 22 (the Reference FMUs' Feedthrough): the run leaves the String input alone -- the
    pythonfmu3 robot does not even have value reference 91, so any FMI call on it would fail."""
    fmu = _with_variables(pythonfmu_robots["fmi3"], tmp_path / "Odd.fmu",
                          '<String name="label" valueReference="91" causality="input"><Start value="a"/></String>')
    assert main(["simulate", str(fmu), "--out", str(tmp_path / "out"), "--no-plots"]) == 0
    with open(tmp_path / "out" / "result.csv") as f:
        assert "label" not in f.readline()


def test_an_fmi2_co_simulation_fmu_that_terminates_itself(pythonfmu_robots):
    """fmi2DoStep returns fmi2Discard and fmi2GetBooleanStatus(fmi2Terminated) is true: the run ends
    at the last successful time (fmi2LastSuccessfulTime), with the rows before it, not as a failure."""
    res = simulate_fmu(pythonfmu_robots["stopper2"], stop_time=1.0, output_interval=0.1)
    assert res.status == "terminated by the FMU at t = 0.4 s"
    np.testing.assert_allclose(res.time, [0.0, 0.1, 0.2, 0.3, 0.4], atol=1e-12)
    np.testing.assert_allclose(res["t"], res.time, atol=1e-12)


def test_fmi3_integer_unsigned_and_boolean_variables_of_a_pythonfmu3_fmu(pythonfmu_robots):
    """Int32 input (rounded from the table's floats: 1.6 -> 2, not truncated to 1), UInt64, Int64 and
    Boolean outputs, each through its own fmi3Get/Set function; the gear doubles the speed after 1 s:
    x = 0.5 + 2 * 0.5 m at 2 s."""
    res = simulate_fmu(pythonfmu_robots["fmi3"], stop_time=2.0, output_interval=0.1,
                       input={"cmd.lin": ([0, 2], [0.5, 0.5]), "gear": ([0, 1, 1, 2], [1, 1, 1.6, 1.6])})
    np.testing.assert_allclose(res["pose.x_mm"][[10, 20]], [500.0, 1500.0], atol=1e-9)
    assert res["steps"].tolist() == list(range(21))
    assert res["elapsed_ms"].tolist() == [100 * k for k in range(21)]
    assert res["moving"].tolist() == [0] + [1] * 20
    assert res.meta["variable_types"]["gear"] == "Int32"


def test_an_initial_pose_on_calculated_outputs_is_refused_in_one_line(pythonfmu_robots, tmp_path, capsys):
    """The robot's pose outputs are calculated (its start pose is a parameter): `run` cannot set
    them as start values and says so, instead of the FMU's fatal error inside initialization."""
    iface = tmp_path / "robot.toml"
    iface.write_text(NAMES_ONLY)
    rc = main(["run", "--plant", str(pythonfmu_robots["fmi3"]), "--interface", str(iface), "--out",
               str(tmp_path / "out"), "--quiet", "--stop-time", "0.1"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1
    assert "the initial pose cannot be set: variable 'pose.x_mm' (role x) is calculated by the FMU" in err[0]
