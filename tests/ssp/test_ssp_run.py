"""``wmr-cosim run/simulate LOOP.ssp``: SSP systems of several FMUs in the project's master, against
references the project did not make -- fmpy's SSP runner on the same archive, a pythonfmu plant in
place of the project's, the master on one FMU -- and the split motor-driven plant against the one-FMU
plant as the communication step shrinks."""

from __future__ import annotations

import csv
import json
import zipfile

import numpy as np
import pytest
from fmpy.ssp.simulation import simulate_ssp
from fmpy.ssp.ssd import read_ssv

from conftest import FMU_DIR
from orchestrate.cli import main
from orchestrate.controllers.dixon.gains import DixonGains
from orchestrate.controllers.dixon.regulator import DixonRegulator
from orchestrate.cosim.master import simulate
from orchestrate.plant.adapter import open_plant
from orchestrate.ssp.run import run_ssp, simulate_system
from orchestrate.ssp.system import open_system
from pythonfmu_robots import pythonfmu_robots  # noqa: F401  (fixture)
from systems import build_pythonfmu, loop_ssp, one_plant_ssp, split_ssp

GAINS = {"k": 1.0, "alpha0": 2.0, "alpha1": 0.2, "delta_min": 1e-3, "phase0": 0.3}
SETPOINT = (0.5, -0.25, 0.2)
START = {"plant.x": -1.0, "plant.y": -1.0, "plant.theta": 0.0}
SIGNALS = ("v", "omega", "w", "z1", "z2", "zd1", "zd2", "delta_d", "V")


@pytest.fixture(scope="module")
def pyfmus(built_fmus, tmp_path_factory):
    """The stand-in controller and the SI kinematic robot, built by pythonfmu (FMI 2.0 Co-Simulation)."""
    d = tmp_path_factory.mktemp("ssp_pythonfmu")
    return {"controller": build_pythonfmu("StandInController.py", d), "robot": build_pythonfmu("SiRobot2.py", d)}


def _parameters() -> dict[str, float]:
    return START | {f"controller.{k}": v for k, v in GAINS.items()} | {
        "controller.x_d": SETPOINT[0], "controller.y_d": SETPOINT[1], "controller.theta_d": SETPOINT[2]}


def _columns(res, names):
    return res.data[:, [res.names.index(n) for n in names]]


@pytest.mark.parametrize("controller", ["DixonController_CS2", "DixonController_CS3", "stand-in"])
def test_a_plant_with_the_controller_fmu_gives_the_masters_record_on_one_plant(pyfmus, tmp_path, controller):
    """The SSP loop (Kinematic_CS2 + a controller FMU) against the master on the same plant FMU with the
    project's DixonRegulator. The project's controller FMU (FMI 2 and 3, sampled at the step: stepped
    before the plant) holds over each step the law it sampled at the step's start; the pythonfmu stand-in
    evaluates the same regulator at the pose it is handed. Both are the master's zero-order hold of the
    same law on the same FMU: equal to rounding (1e-12; the controller FMU's own test holds it to the C
    kernel at 1e-12). A connection swapped, the controller stepped after the plant (a one-step lag) or a
    stale pose differ by the law's change over one step (~1e-2)."""
    fmu = pyfmus["controller"] if controller == "stand-in" else FMU_DIR / f"{controller}.fmu"
    ssp = loop_ssp(tmp_path / "loop.ssp", FMU_DIR / "Kinematic_CS2.fmu", fmu,
                   parameters=_parameters() | ({"controller.sample_period": 0.01} if controller != "stand-in" else {}))
    res = run_ssp(ssp, out=tmp_path / "out", step=0.01, progress=False, plots=False)
    ref = simulate(open_plant(FMU_DIR / "Kinematic_CS2.fmu", interface_type="CS"),
                   DixonRegulator(DixonGains(**GAINS), setpoint=SETPOINT), stop_time=4.0, step=0.01,
                   initial_pose=(-1.0, -1.0, 0.0))
    assert res.names == ref.names == ("time", "x", "y", "theta") + SIGNALS
    assert res.status == "completed" and len(res.data) == len(ref.data) == 401
    np.testing.assert_allclose(res.data, ref.data, rtol=0, atol=1e-12)
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    meta = summary["meta"]
    assert meta["setpoint"] == list(SETPOINT) and meta["gains"]["k"] == GAINS["k"] and meta["initial"] == [-1, -1, 0]
    with open(tmp_path / "out" / "result.csv") as f:
        assert tuple(next(csv.reader(f))) == ref.names


def test_run_loop_ssp_on_the_command_line_writes_a_runs_folder(built_fmus, tmp_path, capsys):
    """``wmr-cosim run LOOP.ssp`` (FMI 3 plant and controller FMU): exit 0, result.csv with one plant's
    columns, summary and plots."""
    ssp = loop_ssp(tmp_path / "loop.ssp", FMU_DIR / "Kinematic_CS3.fmu", FMU_DIR / "DixonController_CS3.fmu",
                   parameters=_parameters() | {"controller.sample_period": 0.02}, stop_time=2.0)
    out = tmp_path / "run"
    assert main(["run", str(ssp), "--out", str(out), "--step", "0.02", "--quiet"]) == 0
    rows = list(csv.reader(open(out / "result.csv")))
    assert tuple(rows[0]) == ("time", "x", "y", "theta") + SIGNALS and len(rows) == 1 + 101
    assert float(rows[1][1]) == -1.0 and float(rows[-1][0]) == 2.0
    assert {"summary.json", "path.png", "overview.png"} <= {p.name for p in out.iterdir()}
    assert json.loads((out / "summary.json").read_text())["status"] == "completed"


def test_a_pythonfmu_plant_in_place_of_the_projects(pyfmus, tmp_path):
    """The same loop with a kinematic robot written with pythonfmu (RK4 on 1 ms sub-steps inside its
    doStep; no units declared, the SSP's connectors give them) in place of Kinematic_CS2 (DOPRI5 at rtol
    1e-9): two integrators of the same ODE under the same held commands. RK4's error at 1 ms on this
    smooth loop is ~1e-12 per step, DOPRI5's ~1e-9 relative, so 1e-7 separates them from any coupling
    mistake (a one-step lag moves the pose by ~1e-2)."""
    ours = run_ssp(loop_ssp(tmp_path / "a.ssp", FMU_DIR / "Kinematic_CS2.fmu", pyfmus["controller"],
                            parameters=_parameters()), out=tmp_path / "a", step=0.01, progress=False, plots=False)
    foreign = run_ssp(loop_ssp(tmp_path / "b.ssp", pyfmus["robot"], pyfmus["controller"], parameters=_parameters()),
                      out=tmp_path / "b", step=0.01, progress=False, plots=False)
    assert foreign.names == ours.names
    np.testing.assert_allclose(foreign.data, ours.data, rtol=0, atol=1e-7)
    assert np.ptp(ours.data[:, 1]) > 0.5          # the robot did move


def _fmpy_split(ssp, tmp_path, stop: float, h: float):
    with zipfile.ZipFile(ssp) as zf:
        zf.extract("resources/parameters.ssv", tmp_path)
    return simulate_ssp(str(ssp), stop_time=stop, step_size=h,
                        parameter_set=read_ssv(str(tmp_path / "resources" / "parameters.ssv")))


def test_the_split_plant_equals_fmpys_ssp_runner_on_the_same_archive(built_fmus, tmp_path):
    """fmpy's ``simulate_ssp`` (an independent master, FMI 2 CS) on the same .ssp: it also steps every
    component from the connection values of the step's start (Jacobi), records each row at the step's
    start time with the values at its end, and starts every connection at 0 -- which here is every
    coupling output's value at t = 0 (currents, torques and speeds start at rest). So its row k is our
    row k + 1, the same FMU calls in the same order: equal to rounding (1e-12 relative)."""
    ssp = split_ssp(tmp_path / "split.ssp", FMU_DIR)
    h, stop = 2e-3, 0.4
    ref = _fmpy_split(ssp, tmp_path, stop, h)
    ours = simulate_system(ssp, stop_time=stop, output_interval=h)
    n = len(ref)
    assert n == 200 and len(ours.data) == n + 1
    np.testing.assert_allclose(ours.data[1:, 0], ref["time"] + h, rtol=0, atol=1e-12)
    for name, col in (("x", "body.x"), ("theta", "body.theta"), ("v", "body.v"), ("omega", "body.omega"),
                      ("i_R", "motor.i_R"), ("i_L", "motor.i_L"), ("w_R", "body.w_R")):
        a, b = ours.data[1:, ours.names.index(name)], ref[col]
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-15, err_msg=name)
    assert np.max(np.abs(ours.data[:, ours.names.index("v")])) > 0.1


COUPLED = ("x", "y", "theta", "v", "omega", "i_R", "i_L")


def coupling_errors(tmp_path, steps=(4e-3, 2e-3, 1e-3), stop: float = 1.0) -> dict[float, np.ndarray]:
    """Max |split - one FMU| per signal of :data:`COUPLED` over [0, stop] at each communication step
    (both on the same grid: the one-FMU plant's outputs do not depend on the step, its inputs are constant)."""
    split = split_ssp(tmp_path / "split.ssp", FMU_DIR, stop_time=stop)
    one = one_plant_ssp(tmp_path / "one.ssp", FMU_DIR / "MotorDriven_CS2.fmu", stop_time=stop)
    out = {}
    for h in steps:
        a, b = simulate_system(split, output_interval=h), simulate_system(one, output_interval=h)
        out[h] = np.max(np.abs(_columns(a, COUPLED) - _columns(b, COUPLED)), axis=0)
    return out


def test_the_split_plant_converges_to_the_one_fmu_plant_as_the_step_shrinks(built_fmus, tmp_path):
    """MotorStage + Gearbox + DriveBody (each coupling variable held over a step) against MotorDriven in
    one FMU at constant voltages: the hold is a first-order error, so halving the step halves the error
    of every signal (ratio 2 +- 0.3 -- above 1.7 excludes a coupling that does not converge or converges
    to something else, below 2.3 one that is secretly exact); at h = 1 ms the pose is within 1e-3 m/rad."""
    err = coupling_errors(tmp_path)
    e4, e2, e1 = err[4e-3], err[2e-3], err[1e-3]
    for r in (e4 / e2, e2 / e1):
        assert np.all((r > 1.7) & (r < 2.3)), dict(zip(COUPLED, r))
    assert np.all(e1[:3] < 1.2e-3) and np.all(e1[:3] > 1e-5), dict(zip(COUPLED, e1))


def test_a_voltage_law_on_the_split_plant_follows_the_one_fmu_plant(built_fmus, tmp_path):
    """``run SPLIT.ssp --controller backstepping-voltage``: the project's voltage law, made for the system
    plant (its model parameters read from the components, which must agree), regulates the split plant
    as it regulates MotorDriven; the two closed loops differ by the coupling error (the pose within
    5e-3 m at h = 1 ms, a hundredth of the 1.4 m the robot travels)."""
    ssp = split_ssp(tmp_path / "split.ssp", FMU_DIR, voltages=None, stop_time=3.0)
    assert main(["run", str(ssp), "--controller", "backstepping-voltage", "--step", "1e-3", "--initial", "-1", "-1",
                 "0", "--out", str(tmp_path / "split"), "--quiet", "--no-plots"]) == 0
    assert main(["run", "--plant", str(FMU_DIR / "MotorDriven_CS2.fmu"), "--controller", "backstepping-voltage",
                 "--step", "1e-3", "--stop-time", "3", "--initial", "-1", "-1", "0", "--out", str(tmp_path / "one"),
                 "--quiet", "--no-plots"]) == 0
    a = np.genfromtxt(tmp_path / "split" / "result.csv", delimiter=",", names=True)
    b = np.genfromtxt(tmp_path / "one" / "result.csv", delimiter=",", names=True)
    assert len(a) == len(b) == 3001
    for n in ("x", "y", "theta"):
        assert np.max(np.abs(a[n] - b[n])) < 5e-3, n
    assert np.hypot(a["x"][-1] - a["x"][0], a["y"][-1] - a["y"][0]) > 0.5


def test_simulate_ssp_on_the_command_line(built_fmus, tmp_path, capsys):
    """``wmr-cosim simulate SPLIT.ssp``: the system open loop, result.csv (time, the outputs) and outputs.png."""
    ssp = split_ssp(tmp_path / "split.ssp", FMU_DIR, stop_time=0.5)
    out = tmp_path / "sim"
    assert main(["simulate", str(ssp), "--output-interval", "1e-3", "--out", str(out)]) == 0
    rows = list(csv.reader(open(out / "result.csv")))
    assert rows[0] == ["time", "x", "y", "theta", "v", "omega", "i_R", "i_L", "w_R", "w_L"] and len(rows) == 502
    assert (out / "outputs.png").is_file()
    # the plot's units are the system's, in SI (the components' SSD units converted, as the values are)
    units = simulate_system(ssp, stop_time=0.01, output_interval=1e-3).meta["output_units"]
    assert {n: units.get(n) for n in ("x", "theta", "v", "omega", "i_R")} == {
        "x": "m", "theta": "rad", "v": "m/s", "omega": "rad/s", "i_R": "A"}


def test_the_system_plant_reads_parameters_every_component_agrees_on(built_fmus, tmp_path):
    """A model-based law reads ``N`` once: the components that declare it must agree; an SSP binding one
    value to one component only is refused in one line naming both values."""
    system = open_system(split_ssp(tmp_path / "s.ssp", FMU_DIR))
    try:
        assert system.plant.start_value("N") == 38.3 and system.plant.start_value("motor.V_R") == 6.0
    finally:
        system.close()
    from ssp_files import write_ssp
    from systems import SPLIT_CONNECTIONS, split_components
    ssp = write_ssp(tmp_path / "t.ssp", split_components(FMU_DIR), SPLIT_CONNECTIONS, parameters={"body.N": 40.0})
    system = open_system(ssp)
    try:
        with pytest.raises(Exception, match=r"parameter 'N' differs between the components motor \(38.3\), "
                                            r"gearbox \(38.3\), body \(40\)"):
            system.plant.start_value("N")
    finally:
        system.close()


def test_a_foreign_plant_in_mm_and_deg_is_run_in_si(pythonfmu_robots, tmp_path):
    """pythonfmu's ForeignRobot2 (inputs ``cmd.lin`` [m/s], ``cmd.ang`` [deg/s]; outputs ``pose.x_mm``,
    ``pose.y_mm`` [mm], ``pose.heading`` [deg]; no units declared, the SSP's connectors give them) behind
    the system's connectors ``v, omega, x, y, theta`` in those units, driven by the scenario's Dixon law:
    the master sees SI (the commands converted to deg/s, the pose to m and rad), so the record is the one
    of the project's Kinematic_CS2 under the same law within the two integrators' difference (1e-7, as
    above); a unit factor left out is off by 1000 or 57."""
    from orchestrate.scenario.registry import controller_params, make_controller
    from orchestrate.scenario.scenario import default_scenario
    from ssp_files import Comp, write_ssp
    units = {"x": "mm", "y": "mm", "theta": "deg", "v": "m/s", "omega": "deg/s"}
    names = {"x": "pose.x_mm", "y": "pose.y_mm", "theta": "pose.heading", "v": "cmd.lin", "omega": "cmd.ang"}
    plant = Comp("robot", pythonfmu_robots["fmi2"], [(names[r], "output" if r in ("x", "y", "theta") else "input",
                                                      units[r]) for r in names])
    conns = ([("robot", names[r], "", r) for r in ("x", "y", "theta")]
             + [("", r, "robot", names[r]) for r in ("v", "omega")])
    system = [(r, "output" if r in ("x", "y", "theta") else "input", units[r]) for r in names]
    ssp = write_ssp(tmp_path / "foreign.ssp", [plant], conns, system_connectors=system, stop_time=3.0)
    sc = default_scenario().with_overrides(setpoint=(1.0, 0.5, 0.3), k=1.0, alpha0=1.0)
    res = run_ssp(ssp, sc=sc, out=tmp_path / "out", step=0.01, progress=False, plots=False)
    ref = simulate(open_plant(FMU_DIR / "Kinematic_CS2.fmu", interface_type="CS"),
                   make_controller(controller_params(sc), sc.setpoint), stop_time=3.0, step=0.01)
    assert res.names == ref.names
    np.testing.assert_allclose(res.data, ref.data, rtol=0, atol=1e-7)
    assert np.ptp(res.data[:, 1]) > 0.3


def test_the_command_lines_gains_and_setpoint_set_the_controller_fmus_parameters(built_fmus, tmp_path, capsys):
    """``run LOOP.ssp --k 2 --setpoint ...`` sets the controller FMU's ``k`` and ``x_d, y_d, theta_d`` over
    the SSP's values (the record then is the master's with those gains); ``--controller`` with a
    controller FMU in the system is refused in one line."""
    ssp = loop_ssp(tmp_path / "loop.ssp", FMU_DIR / "Kinematic_CS2.fmu", FMU_DIR / "DixonController_CS2.fmu",
                   parameters=_parameters() | {"controller.sample_period": 0.01}, stop_time=1.0)
    assert main(["run", str(ssp), "--k", "2", "--setpoint", "0.1", "0.2", "0.3", "--step", "0.01", "--out",
                 str(tmp_path / "o"), "--quiet", "--no-plots"]) == 0
    got = np.genfromtxt(tmp_path / "o" / "result.csv", delimiter=",", skip_header=1)
    ref = simulate(open_plant(FMU_DIR / "Kinematic_CS2.fmu", interface_type="CS"),
                   DixonRegulator(DixonGains(**(GAINS | {"k": 2.0})), setpoint=(0.1, 0.2, 0.3)), stop_time=1.0,
                   step=0.01, initial_pose=(-1.0, -1.0, 0.0))
    np.testing.assert_allclose(got, ref.data, rtol=0, atol=1e-12)
    meta = json.loads((tmp_path / "o" / "summary.json").read_text())["meta"]
    assert meta["gains"]["k"] == 2.0 and meta["setpoint"] == [0.1, 0.2, 0.3]
    rc = main(["run", str(ssp), "--controller", "samson", "--out", str(tmp_path / "p"), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "has a controller FMU (component 'controller')" in err[0], err


def test_the_controller_fmus_connector_units_are_converted_both_ways(pyfmus, tmp_path):
    """The stand-in loop on SiRobot2 twice: with the SI connectors, and with ``x, y`` declared in mm and
    ``v`` in mm/s on both ends of every connection (neither FMU declares a unit: the SSP's say). The raw
    numbers each FMU sees are the same (SI = raw * 1e-3 out of an FMU, raw = SI / 1e-3 into the next),
    so the loop is the same loop, while the record (SI) holds those columns 1000 times smaller. A
    conversion left out at the controller's inputs or outputs changes the loop, or leaves a column
    unscaled. Tolerance: the round trip x * 1e-3 / 1e-3 is within an ulp of x; the stable loop keeps that
    near rounding (1e-12 of the values, 1e-15 absolute)."""
    from ssp_files import Comp, write_ssp
    from systems import AUX, LOOP_CONNECTIONS, controller_comp
    params = _parameters()
    si = loop_ssp(tmp_path / "si.ssp", pyfmus["robot"], pyfmus["controller"], parameters=params, stop_time=2.0)
    units = {"x": "mm", "y": "mm", "theta": "rad", "v": "mm/s", "omega": "rad/s"}
    plant = Comp("plant", pyfmus["robot"], [(n, "output", units[n]) for n in ("x", "y", "theta")]
                 + [(n, "input", units[n]) for n in ("v", "omega")])
    ctrl = controller_comp(pyfmus["controller"], units)
    ctrl.connectors = ([(n, "input", units[n]) for n in ("x", "y", "theta")]
                       + [(n, "output", units[n]) for n in ("v", "omega")] + [(n, "output", None) for n in AUX])
    mm = write_ssp(tmp_path / "mm.ssp", [plant, ctrl], LOOP_CONNECTIONS, parameters=params, stop_time=2.0)
    ref = run_ssp(si, out=tmp_path / "a", step=0.01, progress=False, plots=False)
    res = run_ssp(mm, out=tmp_path / "b", step=0.01, progress=False, plots=False)
    assert res.names == ref.names and len(res.data) == len(ref.data) == 201
    factor = np.array([1.0] + [1e-3 if units.get(n, "") in ("mm", "mm/s") else 1.0 for n in ref.names[1:]])
    assert np.ptp(ref["x"]) > 0.1 and np.ptp(ref["v"]) > 0.1           # the loop moves
    np.testing.assert_allclose(res.data, ref.data * factor, rtol=1e-12, atol=1e-15)
