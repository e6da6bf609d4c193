"""inspect_fmu on synthetic modelDescription files: kinds satisfied, name suggestions, TOML snippet."""

from __future__ import annotations

import math

import json
import tomllib
import zipfile
from pathlib import Path

import fmpy
import pytest

from orchestrate.cli.inspect import cli_inspect
from orchestrate.plant.inspect_fmu import format_report, inspect_fmu
from orchestrate.plant.interface import interface_from_dict


def _var2(name: str, vr: int, causality: str = "local", unit: str = "", variability: str = "", start: str = "") -> str:
    attrs = f' causality="{causality}"' + (f' variability="{variability}"' if variability else "")
    real = "<Real" + (f' unit="{unit}"' if unit else "") + (f' start="{start}"' if start else "") + "/>"
    return f'    <ScalarVariable name="{name}" valueReference="{vr}"{attrs}>{real}</ScalarVariable>'


def fmi2_fmu(path: Path, variables: list[tuple], binary: bool = False) -> Path:
    """An FMI 2.0 FMU (no binary unless asked) with the given (name, causality, unit, ...) variables."""
    body = "\n".join(_var2(v[0], i, *v[1:]) for i, v in enumerate(variables))
    xml = f'''<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Other.Robot" guid="{{1}}" variableNamingConvention="structured">
  <ModelExchange modelIdentifier="Other_Robot"/>
  <ModelVariables>
{body}
  </ModelVariables>
  <ModelStructure/>
</fmiModelDescription>
'''
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("modelDescription.xml", xml)
        if binary:
            zf.writestr(f"binaries/{fmpy.platform}/Other_Robot{fmpy.sharedLibraryExtension}", b"\x7fELF")
    return path


#: What an OpenModelica export of a unicycle with its own naming might declare.
OM_UNICYCLE = [
    ("chassis.x", "output", "m"), ("chassis.y", "output", "m"), ("body.phi", "output", "deg"),
    ("der(chassis.x)", "local", "m/s"), ("v_cmd", "input", "m/s", "", "0"), ("u[2]", "input", "rad/s", "", "0"),
    ("x", "parameter", "m", "fixed", "0.1"),  # a parameter called x must not be taken for the pose
    ("wheel.L", "parameter", "m", "fixed", "0.3"),
]


def test_suggests_chassis_x_for_role_x(tmp_path):
    rep = inspect_fmu(fmi2_fmu(tmp_path / "om.fmu", OM_UNICYCLE))
    kin = rep.kinds["kinematic"]
    assert not kin.satisfied and set(kin.missing) == {"v", "omega", "y", "theta"}
    assert "x" in kin.suggestions  # 'x' exists but is a parameter, so the role counts as unmatched
    assert kin.suggestions["x"][0].name == "chassis.x"
    assert kin.suggestions["y"][0].name == "chassis.y"
    theta = kin.suggestions["theta"][0]
    assert theta.name == "body.phi" and theta.unit == "deg"
    assert kin.suggestions["v"][0].name == "v_cmd"
    assert kin.suggestions["omega"][0].name == "u[2]"
    assert rep.best_kind == "kinematic"
    assert any("no binary for this machine" in w for w in rep.warnings)


def test_suggested_toml_is_a_valid_interface(tmp_path):
    fmu = fmi2_fmu(tmp_path / "om.fmu", OM_UNICYCLE)
    rep = inspect_fmu(fmu)
    iface = interface_from_dict(tomllib.loads(rep.toml))
    assert iface.kind == "kinematic"
    assert {m.role: (m.name, m.unit) for m in iface.inputs + iface.outputs} == {
        "v": ("v_cmd", None), "omega": ("u[2]", None), "x": ("chassis.x", None), "y": ("chassis.y", None),
        "theta": ("body.phi", "deg")}
    (tmp_path / "om.toml").write_text(rep.toml)  # beside the FMU: used by default, like Plant does
    again = inspect_fmu(fmu)
    assert again.kinds["kinematic"].satisfied and again.interface_source.endswith("om.toml")
    assert "usable as a kinematic plant" in format_report(again)


def test_parameter_with_a_role_name_is_a_problem_for_inputs(tmp_path):
    """An input role mapped to a variable that is not an input cannot be set by the master."""
    fmu = fmi2_fmu(tmp_path / "p.fmu", [("x", "output"), ("y", "output"), ("theta", "output"),
                                        ("v", "local"), ("omega", "input")])
    kin = inspect_fmu(fmu).kinds["kinematic"]
    assert not kin.satisfied
    assert kin.problems == ["input role 'v' maps to 'v' whose causality is local, not input"]


def test_project_names_satisfy_their_kinds(tmp_path):
    rigid = [(n, "input", "N.m") for n in ("tau_R", "tau_L")] + \
            [(n, "output") for n in ("x", "y", "theta", "v", "omega", "w_R", "w_L")]
    rep = inspect_fmu(fmi2_fmu(tmp_path / "rb.fmu", rigid, binary=True))
    assert rep.satisfied_kinds == ("rigid_body",) and rep.warnings == []
    iface = interface_from_dict(tomllib.loads(rep.toml))
    assert [m.role for m in iface.outputs] == ["x", "y", "theta", "v", "omega", "w_R", "w_L"]
    assert cli_inspect([str(tmp_path / "rb.fmu")]) == 0


def test_synonyms_for_a_rigid_body_from_another_tool(tmp_path):
    other = [("drive.torqueRight", "input", "N.m"), ("drive.torqueLeft", "input", "N.m"),
             ("robot.xc", "output", "m"), ("robot.yc", "output", "m"), ("robot.heading", "output", "rad"),
             ("robot.speed", "output", "m/s"), ("robot.yawRate", "output", "rad/s")]
    rep = inspect_fmu(fmi2_fmu(tmp_path / "dy.fmu", other))
    rb = rep.kinds["rigid_body"]
    best = {r: s[0].name for r, s in rb.suggestions.items()}
    assert best == {"tau_R": "drive.torqueRight", "tau_L": "drive.torqueLeft", "x": "robot.xc", "y": "robot.yc",
                    "theta": "robot.heading", "v": "robot.speed", "omega": "robot.yawRate"}
    assert rep.best_kind == "rigid_body"
    assert interface_from_dict(tomllib.loads(rep.toml)).kind == "rigid_body"


def test_wrong_dimension_unit_is_not_suggested(tmp_path):
    """A variable named like the role but in the wrong unit (theta in m) is not offered."""
    fmu = fmi2_fmu(tmp_path / "u.fmu", [("a.theta", "output", "m"), ("b.yaw", "output", "rad")])
    sugg = inspect_fmu(fmu).kinds["kinematic"].suggestions["theta"]
    assert [s.name for s in sugg] == ["b.yaw"]


def test_fmi3_model_description(tmp_path):
    xml = '''<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="M" instantiationToken="{1}">
  <CoSimulation modelIdentifier="M"/>
  <ModelVariables>
    <Float64 name="cmd.v" valueReference="1" causality="input" start="0" unit="m/s"/>
    <Float64 name="cmd.w" valueReference="2" causality="input" start="0" unit="deg/s"/>
    <Float64 name="pose.x" valueReference="3" causality="output" unit="mm"/>
    <Float64 name="pose.y" valueReference="4" causality="output" unit="mm"/>
    <Float64 name="pose.psi" valueReference="5" causality="output" unit="rad"/>
  </ModelVariables>
</fmiModelDescription>
'''
    p = tmp_path / "m.fmu"
    with zipfile.ZipFile(p, "w") as zf:
        zf.writestr("modelDescription.xml", xml)
    rep = inspect_fmu(p)
    iface = interface_from_dict(tomllib.loads(rep.toml))
    units = {m.role: (m.name, m.unit) for m in iface.inputs + iface.outputs}
    assert units == {"v": ("cmd.v", None), "omega": ("cmd.w", "deg/s"), "x": ("pose.x", "mm"),
                     "y": ("pose.y", "mm"), "theta": ("pose.psi", None)}
    assert rep.fmi_version == "3.0" and rep.interfaces == {"CS": "M"}


def test_cli_exit_codes_and_json(tmp_path, capsys):
    fmu = fmi2_fmu(tmp_path / "om.fmu", OM_UNICYCLE)
    assert cli_inspect([str(fmu)]) == 1  # no kind usable as is
    assert "suggested interface" in capsys.readouterr().out
    assert cli_inspect([str(fmu), "--json"]) == 1
    data = json.loads(capsys.readouterr().out)
    assert data["best_kind"] == "kinematic" and data["kinds"]["kinematic"]["suggestions"]["x"][0]["name"] == "chassis.x"
    (tmp_path / "text.fmu").write_text("hello")
    assert cli_inspect([str(tmp_path / "text.fmu")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("wmr-cosim: error:") and "not a zip archive" in err and err.count("\n") == 1


def test_cli_refuses_unsafe_archive(tmp_path, capsys):
    fmu = fmi2_fmu(tmp_path / "evil.fmu", OM_UNICYCLE)
    with zipfile.ZipFile(fmu, "a") as zf:
        zf.writestr("../../evil.sh", "rm -rf /")
    assert cli_inspect([str(fmu)]) == 2
    assert "'..' path component" in capsys.readouterr().err


def test_bad_interface_file_is_exit_2(tmp_path, capsys):
    fmu = fmi2_fmu(tmp_path / "om.fmu", OM_UNICYCLE)
    bad = tmp_path / "bad.toml"
    bad.write_text('plant = "tank"\n')
    assert cli_inspect([str(fmu), "--interface", str(bad)]) == 2
    assert "'plant' must be one of" in capsys.readouterr().err


@pytest.mark.parametrize("suffix", [".xml"])
def test_bare_model_description(tmp_path, suffix):
    fmu = fmi2_fmu(tmp_path / "om.fmu", OM_UNICYCLE)
    xml = tmp_path / f"modelDescription{suffix}"
    xml.write_bytes(zipfile.ZipFile(fmu).read("modelDescription.xml"))
    assert inspect_fmu(xml).kinds["kinematic"].suggestions["x"][0].name == "chassis.x"


def test_unit_mismatch_between_fmu_and_interface(tmp_path):
    """theta declared in deg: a unit left out of the interface is taken from the FMU's declaration
    (issue 13), so the default mapping and an interface without the unit are fine -- for inspect and
    for the adapter's check alike; a unit contradicting the declaration is flagged by both. The
    suggested TOML carries unit = "deg"."""
    from fmpy import read_model_description

    from orchestrate.plant.interface import InterfaceError, check_interface

    fmu = fmi2_fmu(tmp_path / "deg.fmu", [("v", "input", "m/s"), ("omega", "input", "rad/s"), ("x", "output", "m"),
                                          ("y", "output", "m"), ("theta", "output", "deg")])
    md = read_model_description(str(fmu), validate=False)
    rep = inspect_fmu(fmu)
    assert rep.kinds["kinematic"].satisfied
    iface = interface_from_dict(tomllib.loads(rep.toml))
    assert [(m.name, m.unit) for m in iface.outputs if m.role == "theta"] == [("theta", "deg")]
    toml = tmp_path / "no_unit.toml"
    toml.write_text('plant = "kinematic"\n[outputs]\ntheta = "theta"\n')
    assert inspect_fmu(fmu, toml).kinds["kinematic"].satisfied
    checked = check_interface(interface_from_dict(tomllib.loads(toml.read_text())), md)
    assert [(m.unit, m.scale) for m in checked.outputs if m.role == "theta"] == [("deg", math.pi / 180)]
    toml.write_text('plant = "kinematic"\n[outputs]\ntheta = { name = "theta", unit = "rad" }\n')
    kin = inspect_fmu(fmu, toml).kinds["kinematic"]
    assert not kin.satisfied and "'theta' is in deg but the interface says rad" in kin.problems[0]
    with pytest.raises(InterfaceError, match="the file says unit 'rad' but the FMU declares 'deg'"):
        check_interface(interface_from_dict(tomllib.loads(toml.read_text())), md)
