"""SSPs that cannot be run are refused with exit code 2 and one line naming the cause, before any FMU
is instantiated or any result file written, and nothing is extracted outside the reader's own folder."""

from __future__ import annotations

import zipfile

import pytest

from conftest import FMU_DIR
from orchestrate.cli import main
from orchestrate.ssp.read import SspError, member_path, read_ssp
from orchestrate.ssp.system import open_system, same_unit
from ssp_files import Comp, ssd_text, write_ssp
from systems import COMMANDS, LOOP_CONNECTIONS, POSE, controller_comp

KIN = FMU_DIR / "Kinematic_CS2.fmu"
#: A plant FMU stands in for the controller where the refusal comes before any controller is needed:
#: Kinematic_CS2 with its roles' names (x, y, theta out, v, omega in) is not a controller, so these
#: systems use a second kinematic plant whose pose feeds nothing.


def _plant(name="plant", connectors=None, **kw) -> Comp:
    return Comp(name, KIN, connectors if connectors is not None else POSE + COMMANDS, **kw)


def _refused(tmp_path, capsys, ssp, expected: str, command: str = "run") -> str:
    out = tmp_path / "out"
    argv = [command, str(ssp), "--out", str(out)] + (["--quiet"] if command == "run" else ["--no-plots"])
    rc = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and err[0].startswith("wmr-cosim: error: "), (rc, err)
    assert expected in err[0], err[0]
    assert not (out / "result.csv").exists()
    return err[0]


TWO = [("a", "x", "b", "v")]


@pytest.mark.parametrize("case, expected", [
    ("missing_fmu", "component 'b' references FMU 'resources/Kinematic_CS2.fmu', which is not in the archive"),
    ("source_outside", "component 'a' references FMU '../Kinematic_CS2.fmu', which is not in the archive"),
    ("source_absolute", "component 'a' references FMU '/etc/passwd', which is not in the archive"),
    ("unknown_connector", "ends at 'b.speed', an unknown variable: component 'b' declares no such connector"),
    ("unknown_variable",
     "connector 'b.speed' is an unknown variable: resources/Kinematic_CS2.fmu has no variable 'speed'"),
    ("unknown_element", "ends at element 'c', which the system does not have"),
    ("unknown_parameter", "parameter 'a.kk' is an unknown variable"),
    ("connector_unit", "connector 'a.x' has unit mm but the FMU declares m"),
    ("connection_units", "connection a.x -> b.v joins mismatched units m and m/s"),
    ("wrong_direction", "connection a.v -> b.v goes from a input to a input connector"),
    ("fed_twice", "input b.v is fed twice (a.v and c.v)"),
    ("transformation", "has a <LinearTransformation>: only direct connections"),
    ("not_xml", "malformed SystemStructure.ssd: "),
    ("entities", "malformed SystemStructure.ssd: it declares a DTD or entities"),
    ("wrong_root", "malformed SystemStructure.ssd: root element <fmiModelDescription>"),
    ("no_ssd", "not an SSP: no SystemStructure.ssd at the root of the archive"),
    ("escaping_entry", "unsafe or unusable SSP"),
    ("not_zip", "not an SSP (not a zip archive)"),
    ("bad_number", "malformed DefaultExperiment stopTime: 'soon' is not a finite number"),
    ("nested_system", "nested system 'inner' is not supported"),
])
def test_an_ssp_that_cannot_be_run_is_refused_in_one_line(tmp_path, capsys, case, expected, built_fmus):
    ssp = tmp_path / "bad.ssp"
    a, b = _plant("a"), _plant("b")
    if case == "missing_fmu":
        write_ssp(ssp, [Comp("a", KIN, a.connectors, entry="resources/A.fmu"), b], TWO, skip_fmus=("b",),
                  extra={"resources/A.fmu": KIN.read_bytes()})
    elif case == "source_outside":
        write_ssp(ssp, [Comp("a", KIN, a.connectors, entry="../Kinematic_CS2.fmu"), b], TWO)
    elif case == "source_absolute":
        write_ssp(ssp, [Comp("a", KIN, a.connectors, entry="/etc/passwd"), b], TWO)
    elif case == "unknown_connector":
        write_ssp(ssp, [a, b], [("a", "x", "b", "speed")])
    elif case == "unknown_variable":
        write_ssp(ssp, [a, _plant("b", POSE + COMMANDS + [("speed", "input", None)])], TWO)
    elif case == "unknown_element":
        write_ssp(ssp, [a, b], [("a", "x", "c", "v")])
    elif case == "unknown_parameter":
        write_ssp(ssp, [a, b], TWO, parameters={"a.kk": 1.0})
    elif case == "connector_unit":
        write_ssp(ssp, [_plant("a", [("x", "output", "mm")] + POSE[1:] + COMMANDS), b], TWO)
    elif case == "connection_units":
        write_ssp(ssp, [a, b], TWO)
    elif case == "wrong_direction":
        write_ssp(ssp, [a, b], [("a", "v", "b", "v")])
    elif case == "fed_twice":
        body = FMU_DIR / "DriveBody_CS2.fmu"
        write_ssp(ssp, [Comp("a", body, [("v", "output", None)]), Comp("c", body, [("v", "output", None)]),
                        _plant("b", [("v", "input", None)])], [("a", "v", "b", "v"), ("c", "v", "b", "v")])
    elif case == "transformation":
        text = ssd_text([a, b], TWO).replace('endConnector="v"/>', 'endConnector="v"><ssc:LinearTransformation '
                                             'factor="2"/></ssd:Connection>')
        write_ssp(ssp, [a, b], TWO, ssd=text)
    elif case == "not_xml":
        write_ssp(ssp, [a, b], TWO, ssd="<ssd:SystemStructureDescription")
    elif case == "entities":
        write_ssp(ssp, [a, b], TWO, ssd='<?xml version="1.0"?><!DOCTYPE r [<!ENTITY e "xxxxxxxx"><!ENTITY f '
                  '"&e;&e;&e;&e;&e;&e;&e;&e;">]><r>&f;</r>')
    elif case == "wrong_root":
        write_ssp(ssp, [a, b], TWO, ssd='<fmiModelDescription fmiVersion="2.0"/>')
    elif case == "no_ssd":
        with zipfile.ZipFile(ssp, "w") as zf:
            zf.writestr("resources/x.txt", "x")
    elif case == "escaping_entry":
        write_ssp(ssp, [a, b], TWO, extra={"../escaped.txt": b"out"})
    elif case == "not_zip":
        ssp.write_text("not a zip")
    elif case == "bad_number":
        write_ssp(ssp, [a, b], TWO, ssd=ssd_text([a, b], TWO, stop_time=1.0).replace('stopTime="1.0"',
                                                                                      'stopTime="soon"'))
    elif case == "nested_system":
        write_ssp(ssp, [a, b], TWO, ssd=ssd_text([a, b], TWO).replace("<ssd:Elements>",
                                                                      '<ssd:Elements><ssd:System name="inner"/>'))
    _refused(tmp_path, capsys, ssp, expected)
    assert not (tmp_path / "escaped.txt").exists() and not (tmp_path.parent / "escaped.txt").exists()


def test_simulate_refuses_as_run_does(tmp_path, capsys, built_fmus):
    ssp = write_ssp(tmp_path / "bad.ssp", [_plant("a"), _plant("b")], [("a", "x", "b", "speed")])
    _refused(tmp_path, capsys, ssp, "an unknown variable", command="simulate")


def test_a_missing_ssp_file_is_refused(tmp_path, capsys):
    _refused(tmp_path, capsys, tmp_path / "nope.ssp", "SSP not found")


def test_a_controller_input_left_open_is_refused(tmp_path, capsys, built_fmus):
    """A controller (inputs x, y, theta; outputs v, omega) whose theta no plant output feeds."""
    ctrl = controller_comp(KIN)     # the connectors only matter here: refused before any FMU call
    ctrl.connectors = [(n, "input", u) for n, _, u in POSE] + [(n, "output", u) for n, _, u in COMMANDS]
    ssp = tmp_path / "c.ssp"
    with zipfile.ZipFile(ssp, "w") as zf:
        zf.writestr("SystemStructure.ssd", ssd_text([_plant(), Comp("controller", KIN, ctrl.connectors,
                                                                    entry="resources/Kinematic_CS2.fmu")],
                                                    LOOP_CONNECTIONS[:2] + LOOP_CONNECTIONS[3:]))
        zf.write(KIN, "resources/Kinematic_CS2.fmu")
    # Kinematic_CS2 has x, y, theta as outputs: declaring them inputs of the controller is refused first
    _refused(tmp_path, capsys, ssp, "connector 'controller.x' is declared input but the FMU's variable is output")


def test_the_reader_on_its_own(tmp_path):
    """Sources that name something outside the archive, and the unit equality of connections."""
    assert member_path("resources/a.fmu") == "resources/a.fmu" and member_path("./resources/a.fmu") == "resources/a.fmu"
    for bad in ("", "/a.fmu", "../a.fmu", "resources/../../a.fmu", "C:/a.fmu", "file:///a.fmu", "res\\a.fmu"):
        assert member_path(bad) is None, bad
    assert same_unit("m", "m") and same_unit(None, "") and same_unit("N.m", "N.m")
    assert not same_unit("m", "mm") and not same_unit("m", None) and not same_unit("rad", "deg")
    ssp = write_ssp(tmp_path / "ok.ssp", [_plant("a"), _plant("b")], [], stop_time=2.0,
                    parameters={"a.x": -1.0, "b.y": 0.5})
    ssd = read_ssp(ssp)
    assert [c.name for c in ssd.components] == ["a", "b"] and ssd.stop_time == 2.0
    assert dict(ssd.components[0].parameters) == {"x": -1.0} and dict(ssd.components[1].parameters) == {"y": 0.5}
    with pytest.raises(SspError, match="binds parameter 'c.x', which names no component"):
        read_ssp(write_ssp(tmp_path / "p.ssp", [_plant("a")], [], parameters={"c.x": 1.0}))
    for value in (float("nan"), float("inf")):
        with pytest.raises(SspError, match=r"parameter 'a.x'\): '(nan|inf)' is not a finite number"):
            read_ssp(write_ssp(tmp_path / "n.ssp", [_plant("a")], [], parameters={"a.x": value}))
    with pytest.raises(SspError, match="the system has no components"):
        read_ssp(write_ssp(tmp_path / "e.ssp", [], []))
    with pytest.raises(SspError, match="two components are called 'a'"):
        read_ssp(write_ssp(tmp_path / "d.ssp", [_plant("a"), _plant("a")], []))
    system = open_system(ssp)
    try:
        assert system.controller is None and system.plant.input_roles == ()
        assert system.plant.output_roles == ()          # two plants, each with x: no unique role, nothing connected
    finally:
        system.close()
    assert not system.folder.exists()


def test_run_flags_that_do_not_apply_to_an_ssp_are_refused(tmp_path, capsys, built_fmus):
    """The one-plant flags an SSP run has no use for are refused in one line, not ignored."""
    ssp = write_ssp(tmp_path / "ok.ssp", [_plant("a")], [])
    for flags, expected in ((["--solver", "rk4"], "--solver does not apply to an SSP run"),
                            (["--mode", "continuous"], "--mode does not apply"),
                            (["--plant", str(KIN)], "--plant does not apply"),
                            (["--noise", "0.01", "0.01"], "--noise does not apply"),
                            (["--record", "a.x"], "--record does not apply")):
        rc = main(["run", str(ssp), "--out", str(tmp_path / "out"), "--quiet", *flags])
        err = capsys.readouterr().err.strip().splitlines()
        assert rc == 2 and len(err) == 1 and expected in err[0], (flags, err)


def test_simulate_flags_that_do_not_apply_to_an_ssp_are_refused(tmp_path, capsys, built_fmus):
    """``simulate LOOP.ssp`` takes no input file, output list, solver or Model Exchange: refused in one
    line (they were ignored), before any output folder is made; ``--fmi-type CoSimulation`` is what it is."""
    ssp = write_ssp(tmp_path / "ok.ssp", [_plant("a")], [])
    table = tmp_path / "in.csv"
    table.write_text("time,a.v\n0,1\n1,1\n")
    for flags, expected in ((["--input-file", str(table)], "--input-file does not apply to an SSP"),
                            (["--output-variables", "a.x"], "--output-variables does not apply"),
                            (["--solver", "rk4"], "--solver does not apply"),
                            (["--fmi-type", "ModelExchange"], "--fmi-type does not apply")):
        rc = main(["simulate", str(ssp), "--out", str(tmp_path / "out"), "--no-plots", *flags])
        err = capsys.readouterr().err.strip().splitlines()
        assert rc == 2 and len(err) == 1 and expected in err[0], (flags, err)
        assert not (tmp_path / "out").exists()
    assert main(["simulate", str(ssp), "--out", str(tmp_path / "out"), "--no-plots", "--quiet", "--stop-time", "0.01",
                 "--fmi-type", "CoSimulation"]) == 0


def test_an_fmu_in_the_ssp_is_checked_before_it_is_read(tmp_path, capsys, built_fmus):
    """An FMU entry that is no FMU (or lacks a Co-Simulation interface) is refused naming the component."""
    fake = tmp_path / "Fake.fmu"
    with zipfile.ZipFile(fake, "w") as zf:
        zf.writestr("modelDescription.xml", '<?xml version="1.0"?><!DOCTYPE x [<!ENTITY e "e">]><x>&e;</x>')
    ssp = write_ssp(tmp_path / "f.ssp", [Comp("a", fake, [])], [])
    line = _refused(tmp_path, capsys, ssp, "component 'a': resources/Fake.fmu: ")
    assert "DTD" in line or "entit" in line, line
    me_only = write_ssp(tmp_path / "m.ssp", [Comp("a", FMU_DIR / "Kinematic_ME3.fmu", [])], [])
    _refused(tmp_path, capsys, me_only, "component 'a': resources/Kinematic_ME3.fmu: ")
