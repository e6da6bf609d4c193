"""``wmr-cosim export-ssp``: the archive against the SSP 1.0 schemas fmpy ships (read with lxml here,
not through the exporter's own check), its content against the scenario written out by hand, its
parameter values as libcosim applies them, and the refusals (one line, exit code 2, nothing written)."""

from __future__ import annotations

import dataclasses
import math
import os
import zipfile
from pathlib import Path

import pytest
from lxml import etree

import fmpy.ssp
from engine_fmus import echo_plant, kinematic_cs2, ssp_fmus  # noqa: F401  (fixtures)
from orchestrate.cli import main
from orchestrate.scenario.scenario import default_scenario
from orchestrate.ssp import export as ex

SCHEMAS = Path(fmpy.ssp.__file__).resolve().parent / "schema"
NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}


@pytest.fixture(scope="module")
def archive(tmp_path_factory, ssp_fmus, kinematic_cs2) -> Path:
    out = tmp_path_factory.mktemp("export") / "loop.ssp"
    assert main(["export-ssp", "--controller", str(ssp_fmus["controller"]), "--out", str(out)]) == 0
    return out


def _xml(archive: Path, name: str):
    with zipfile.ZipFile(archive) as zf:
        return etree.fromstring(zf.read(name))


def _schema(name: str) -> etree.XMLSchema:
    return etree.XMLSchema(etree.parse(str(SCHEMAS / name)))


def test_archive_is_valid_ssp_1_0_by_fmpys_schemas(archive):
    """Reference: the SSP 1.0 XSDs in fmpy's package, applied by lxml; and fmpy's own reader (which
    validates the .ssd and each .ssv it is bound to)."""
    ssd = _xml(archive, "SystemStructure.ssd")
    assert _schema("SystemStructureDescription.xsd").validate(ssd), _schema("SystemStructureDescription.xsd").error_log
    ssv_schema = _schema("SystemStructureParameterValues.xsd")
    for name in ("resources/plant.ssv", "resources/controller.ssv"):
        assert ssv_schema.validate(_xml(archive, name)), name
    from fmpy.ssp.ssd import read_ssd
    assert {c.name for c in read_ssd(str(archive), validate=True).system.elements} == {"plant", "controller"}


def test_archive_holds_the_scenario_written_out_by_hand(archive, kinematic_cs2, ssp_fmus):
    """The default scenario's numbers (its TOML: initial (-1, -1, pi/2), setpoint 0, k 1, alpha0 3,
    alpha1 0.4, h 0.01 s, 30 s, phase0 aligned = atan2(z2, z1) at the start, z1 = pi/2, z2 = -1) and
    the five connections, each with the unit the project's plant declares."""
    ssd = _xml(archive, "SystemStructure.ssd")
    conns = {(c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
             for c in ssd.iterfind(".//ssd:Connection", NS)}
    assert conns == {("plant", "x", "controller", "x"), ("plant", "y", "controller", "y"),
                     ("plant", "theta", "controller", "theta"), ("controller", "v", "plant", "v"),
                     ("controller", "omega", "plant", "omega")}
    units = {}
    for comp in ssd.iterfind(".//ssd:Component", NS):
        for c in comp.iterfind("ssd:Connectors/ssd:Connector", NS):
            units[comp.get("name"), c.get("name")] = (c.get("kind"), c.find("ssc:Real", NS).get("unit"))
    for role, unit in {"x": "m", "y": "m", "theta": "rad"}.items():
        assert units["plant", role] == ("output", unit) and units["controller", role] == ("input", unit)
    for role, unit in {"v": "m/s", "omega": "rad/s"}.items():
        assert units["plant", role] == ("input", unit) and units["controller", role] == ("output", unit)
    base = {u.get("name"): dict(u.find("ssc:BaseUnit", NS).attrib) for u in ssd.iterfind("ssd:Units/ssc:Unit", NS)}
    assert base == {"m": {"m": "1"}, "rad": {"rad": "1"}, "m/s": {"m": "1", "s": "-1"},
                    "rad/s": {"rad": "1", "s": "-1"}}
    sources = {c.get("name"): c.get("source") for c in ssd.iterfind(".//ssd:Component", NS)}
    assert sources == {"plant": "resources/Kinematic_CS2.fmu", "controller": "resources/DixonController.fmu"}
    with zipfile.ZipFile(archive) as zf:        # the FMUs themselves, byte for byte
        assert zf.read(sources["plant"]) == kinematic_cs2.read_bytes()
        assert zf.read(sources["controller"]) == ssp_fmus["controller"].read_bytes()
    exp = ssd.find("ssd:DefaultExperiment", NS)
    assert float(exp.get("startTime")) == 0.0 and float(exp.get("stopTime")) == 30.0
    step = exp.find(".//{http://opensimulationplatform.com/SSP/OSPAnnotations}FixedStepAlgorithm")
    assert float(step.get("baseStepSize")) == 0.01

    def values(name):
        return {p.get("name"): float(p.find("ssv:Real", NS).get("value"))
                for p in _xml(archive, name).iterfind(".//ssv:Parameter", NS)}
    assert values("resources/plant.ssv") == {"x": -1.0, "y": -1.0, "theta": math.pi / 2}
    ctrl = values("resources/controller.ssv")
    assert ctrl == pytest.approx({"x_d": 0.0, "y_d": 0.0, "theta_d": 0.0, "k": 1.0, "alpha0": 3.0, "alpha1": 0.4,
                                  "delta_min": 1e-3, "phase0": math.atan2(-1.0, math.pi / 2),
                                  "sample_period": 0.01}, rel=1e-15, abs=0)


def test_libcosim_applies_the_controllers_values(archive):
    """libcosim logs and skips an .ssv value it cannot apply; here every controller parameter must
    arrive: read back from its own observer after one step."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    exe = CosimExecution.from_ssp_file(str(archive))
    idx = {s.name.decode(): s.index for s in exe.slave_infos()}
    refs = {v.name.decode(): v.reference for v in exe.slave_variables(idx["controller"])}
    obs = CosimObserver.create_last_value()
    exe.add_observer(obs)
    assert exe.step()
    got = dict(zip(ex.CONTROLLER_PARAMETERS,
                   obs.last_real_values(idx["controller"], [refs[n] for n in ex.CONTROLLER_PARAMETERS])))
    assert got["k"] == 1.0 and got["alpha0"] == 3.0 and got["sample_period"] == 0.01
    assert got["phase0"] == math.atan2(-1.0, math.pi / 2)


def test_a_foreign_plant_without_units_gets_the_roles_si_units(tmp_path, ssp_fmus):
    """pythonfmu declares no units: the connectors take the SI unit of the role each variable serves."""
    loop = ex.loop_of_scenario(None, plant=ssp_fmus["plant"], controller=ssp_fmus["controller"])
    plant = loop.components[0]
    assert {c.name: c.unit for c in plant.connectors} == {"v": "m/s", "omega": "rad/s", "x": "m", "y": "m",
                                                          "theta": "rad"}
    out = ex.write_ssp(loop, tmp_path / "foreign.ssp")
    assert _schema("SystemStructureDescription.xsd").validate(_xml(out, "SystemStructure.ssd"))


# -- refusals: one line, exit code 2, nothing written ------------------------------------------------------------

def _refused(capsys, argv, *words):
    assert main(["export-ssp", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith("wmr-cosim: error:"), err
    for w in words:
        assert w in err, err


def test_refusals_name_the_cause(tmp_path, capsys, ssp_fmus, kinematic_cs2, built_fmus):
    c = ["--controller", str(ssp_fmus["controller"])]
    out = tmp_path / "a.ssp"
    _refused(capsys, [*c, "--out", str(tmp_path / "a.zip")], ".ssp")
    _refused(capsys, [*c, "--out", str(tmp_path / "none" / "a.ssp")], "does not exist")
    _refused(capsys, ["--controller", str(tmp_path / "missing.fmu"), "--out", str(out)], "controller FMU not found")
    _refused(capsys, [*c, "--plant", str(built_fmus["MotorDriven"]["CS2"]), "--out", str(out)], "motor_driven")
    _refused(capsys, [*c, "--plant", str(built_fmus["Kinematic"]["ME2"]), "--out", str(out)], "Co-Simulation")
    # a controller without the controller's interface: the connection to controller.x has no input
    _refused(capsys, ["--controller", str(ssp_fmus["plant"]), "--out", str(out)], "'x' is output")
    garbage = tmp_path / "garbage.fmu"
    garbage.write_bytes(b"not a zip")
    _refused(capsys, [*c, "--plant", str(garbage), "--out", str(out)], "cannot read the plant FMU")
    # checked before fmpy reads it (orchestrate.plant.safety): a modelDescription.xml declaring entities
    entities = tmp_path / "entities.fmu"
    with zipfile.ZipFile(entities, "w") as zf:
        zf.writestr("modelDescription.xml", '<?xml version="1.0"?><!DOCTYPE x [<!ENTITY e "e">]>'
                    '<fmiModelDescription fmiVersion="2.0" modelName="&e;"/>')
    _refused(capsys, [*c, "--plant", str(entities), "--out", str(out)], "cannot read the plant FMU", "DTD")
    assert sorted(os.listdir(tmp_path)) == ["entities.fmu", "garbage.fmu"]


def test_mismatched_units_are_refused(tmp_path, capsys, ssp_fmus, kinematic_cs2):
    """The project's plant with x declared in mm (its modelDescription edited): the controller's x is m."""
    mm = tmp_path / "Kinematic_mm.fmu"
    with zipfile.ZipFile(kinematic_cs2) as src, zipfile.ZipFile(mm, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                i = text.index('name="x"')
                j = text.index('unit="m"', i)
                data = (text[:j] + 'unit="mm"' + text[j + len('unit="m"'):]).encode()
            dst.writestr(item, data)
    _refused(capsys, ["--controller", str(ssp_fmus["controller"]), "--plant", str(mm), "--out",
                      str(tmp_path / "a.ssp")], "mismatched units", "plant.x is [mm]", "controller.x is [m]")
    assert not (tmp_path / "a.ssp").exists()


@pytest.mark.parametrize("kind", ["file", "link", "dangling link"])
def test_nothing_at_the_name_is_replaced(tmp_path, capsys, ssp_fmus, kind):
    """A file, a link or a dangling link at the output name stays as it was."""
    out = tmp_path / "loop.ssp"
    target = tmp_path / "precious.txt"
    target.write_text("keep me")
    if kind == "file":
        out.write_text("keep me too")
    else:
        os.symlink(target if kind == "link" else tmp_path / "nowhere", out)
    _refused(capsys, ["--controller", str(ssp_fmus["controller"]), "--out", str(out)], "exists: not replaced")
    assert target.read_text() == "keep me"
    if kind == "file":
        assert out.read_text() == "keep me too"
    else:
        assert out.is_symlink()
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted({"loop.ssp", "precious.txt"})


def test_the_schema_check_stops_an_invalid_document(tmp_path, ssp_fmus, monkeypatch):
    """A connector kind the schema does not know ('sideways') makes the .ssd invalid: refused in one
    line naming the schema, and no archive (nor a temporary file) is left."""
    loop = ex.loop_of_scenario(None, controller=ssp_fmus["controller"])
    plant = loop.components[0]
    bad = dataclasses.replace(plant, connectors=(dataclasses.replace(plant.connectors[0], kind="sideways"),)
                              + plant.connectors[1:])
    loop = dataclasses.replace(loop, components=(bad,) + loop.components[1:])
    with pytest.raises(ex.SspExportError, match="SystemStructureDescription.xsd") as info:
        ex.write_ssp(loop, tmp_path / "bad.ssp")
    assert "\n" not in str(info.value)
    assert list(tmp_path.iterdir()) == []


def test_a_failed_write_leaves_nothing(tmp_path, ssp_fmus, monkeypatch):
    """The archive is written under a temporary name: a failure while writing leaves no file at all."""
    loop = ex.loop_of_scenario(None, controller=ssp_fmus["controller"])

    def boom(self, *a, **k):
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(zipfile.ZipFile, "write", boom)
    with pytest.raises(OSError):
        ex.write_ssp(loop, tmp_path / "loop.ssp")
    assert list(tmp_path.iterdir()) == []


def test_scenario_values_that_cannot_be_exported(tmp_path, ssp_fmus):
    sc = default_scenario()
    with pytest.raises(ex.SspExportError, match="no variable 'nope'"):
        ex.loop_of_scenario(dataclasses.replace(sc, start_values={"nope": 1.0}), controller=ssp_fmus["controller"])
    with pytest.raises(ex.SspExportError, match="sensors"):
        ex.loop_of_scenario(dataclasses.replace(sc, sensors={"noise": [0.01, 0.01]}),
                            controller=ssp_fmus["controller"])
    with pytest.raises(Exception, match="dixon"):
        ex.loop_of_scenario(dataclasses.replace(sc, controller={"type": "aicardi"}), controller=ssp_fmus["controller"])


def test_read_default_experiment_refuses_what_is_not_an_archive_of_this_module(tmp_path):
    bad = tmp_path / "x.ssp"
    bad.write_bytes(b"PK not really")
    with pytest.raises(ex.SspExportError, match="cannot read"):
        ex.read_default_experiment(bad)
    empty = tmp_path / "e.ssp"
    with zipfile.ZipFile(empty, "w") as zf:
        zf.writestr("SystemStructure.ssd", '<ssd:SystemStructureDescription xmlns:ssd="%s" version="1.0" '
                                           'name="n"/>' % NS["ssd"])
    with pytest.raises(ex.SspExportError, match="no default experiment"):
        ex.read_default_experiment(empty)
    # the reader's parse (defusedxml): an SSD declaring entities is refused, not expanded
    dtd = tmp_path / "d.ssp"
    with zipfile.ZipFile(dtd, "w") as zf:
        zf.writestr("SystemStructure.ssd", '<?xml version="1.0"?><!DOCTYPE x [<!ENTITY e "1">]>'
                                           '<ssd:SystemStructureDescription xmlns:ssd="%s" version="1.0" name="&e;"/>'
                    % NS["ssd"])
    with pytest.raises(ex.SspExportError, match="cannot read .*DTD or entities"):
        ex.read_default_experiment(dtd)


def test_command_line_usage_errors_are_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for argv in (["export-ssp"], ["compare", "--engines", "--out", ""], ["compare", "--engines", "--out", "  "]):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and err.startswith("wmr-cosim") and "error:" in err, (argv, err)
    assert not any(tmp_path.iterdir())


def test_the_projects_controller_fmu_by_default(tmp_path, kinematic_cs2):
    """Without --controller the archive holds fmus/DixonController_CS2.fmu, its units as the FMU declares
    them (k in 1/s, sample_period in s), every unit defined in the .ssd, and valid by fmpy's schemas."""
    out = tmp_path / "loop.ssp"
    assert main(["export-ssp", "--out", str(out)]) == 0
    ssd = _xml(out, "SystemStructure.ssd")
    assert _schema("SystemStructureDescription.xsd").validate(ssd)
    comp = {c.get("name"): c for c in ssd.iterfind(".//ssd:Component", NS)}
    assert comp["controller"].get("source") == "resources/DixonController_CS2.fmu"
    units = {p.get("name"): p.find("ssv:Real", NS).get("unit")
             for p in _xml(out, "resources/controller.ssv").iterfind(".//ssv:Parameter", NS)}
    assert units["k"] == "1/s" and units["alpha1"] == "1/s" and units["sample_period"] == "s"
    assert units["x_d"] == "m" and units["theta_d"] == "rad"
    defined = {u.get("name") for u in ssd.iterfind("ssd:Units/ssc:Unit", NS)}
    used = {r.get("unit") for r in ssd.iter("{%s}Real" % NS["ssc"]) if r.get("unit")} | {u for u in units.values() if u}
    assert used <= defined, used - defined


def test_compare_engines_never_replaces_a_file_it_did_not_write(tmp_path, capsys, ssp_fmus):
    """A planted engines.json (or loop.ssp) in the report folder is no file of an earlier set: refused in
    one line before any engine runs, the file kept, nothing else written."""
    for name in ("engines.json", "loop.ssp"):
        out = tmp_path / name.replace(".", "_")
        out.mkdir()
        (out / name).write_text("mine")
        assert main(["compare", "--engines", "--controller", str(ssp_fmus["controller"]), "--out", str(out)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len([line for line in err if line.startswith("wmr-cosim")]) == 1 and name in err[-1], err
        assert (out / name).read_text() == "mine"
        assert sorted(p.name for p in out.iterdir()) == [name]


def test_a_plant_that_also_outputs_v_omega_is_fed_at_its_inputs(echo_plant, ssp_fmus):
    """EchoKinematic2 takes the commands at u_v, u_omega (its interface file) and outputs a v, omega of
    its own: the controller's commands go to the inputs; the role's output is not connected."""
    fmu, iface = echo_plant
    sc = dataclasses.replace(default_scenario(), plant=str(fmu), interface=str(iface))
    loop = ex.loop_of_scenario(sc, controller=ssp_fmus["controller"])
    ends = {(c.start_element, c.start_connector, c.end_element, c.end_connector) for c in loop.connections}
    assert ("controller", "v", "plant", "u_v") in ends and ("controller", "omega", "plant", "u_omega") in ends
    assert {(c.name, c.kind) for c in loop.components[0].connectors} == {
        ("u_v", "input"), ("u_omega", "input"), ("x", "output"), ("y", "output"), ("theta", "output")}
