"""Interface files and FMU metadata that must be refused in one line (issue 26): two roles on one
variable, unknown keys of a role table, ``[parameters]`` names the project does not know or naming
variables the FMU lacks, a ``<BaseUnit factor="0">`` (a ZeroDivisionError in ``run`` before), a
default experiment with ``stepSize="0"`` (a ZeroDivisionError in ``simulate`` before), a start value
of the independent variable ``time`` (silently ignored before); ``inspect`` reports the same mappings
as problems instead of "OK". The FMUs are the project's Kinematic FMU with its modelDescription.xml
edited, so only the edited attribute differs from a plant that runs."""

from __future__ import annotations

import math
import re
import zipfile

import pytest

from orchestrate.cli import main
from orchestrate.cosim.master import SimulationConfigError
from orchestrate.cosim.open_loop import simulate_fmu
from orchestrate.plant.adapter import PlantError, open_plant
from orchestrate.plant.inspect_fmu import inspect_fmu
from orchestrate.plant.interface import InterfaceError, interface_from_dict


def edited_fmu(src, dst, edit):
    """A copy of the FMU ``src`` whose modelDescription.xml is ``edit(text)``."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                new = edit(data.decode())
                assert new != data.decode(), "the edit changed nothing"
                data = new.encode()
            zout.writestr(item, data)
    return dst


@pytest.fixture
def kinematic(built_fmus):
    return built_fmus["Kinematic"]["ME2"]


def one_line(capsys, rc, *causes):
    err = capsys.readouterr().err
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("wmr-cosim: error: ") and "Traceback" not in err, err
    for cause in causes:
        assert cause in lines[0], (cause, lines[0])


def toml(tmp_path, text):
    p = tmp_path / "iface.toml"
    p.write_text('plant = "kinematic"\n' + text)
    return p


@pytest.mark.parametrize("text, needle", [
    ('[outputs]\nx = "y"\n', "roles 'x' and 'y' both map to variable 'y'"),
    ('[outputs]\ny = "x"\n', "roles 'x' and 'y' both map to variable 'x'"),
    ('[parameters]\nV_max = "Vmax"\n', "[parameters] V_max = 'Vmax': the FMU lacks variable 'Vmax'"),
])
def test_interfaces_refused_against_the_fmu(kinematic, tmp_path, text, needle):
    with pytest.raises(PlantError) as e:
        open_plant(kinematic, toml(tmp_path, text))
    assert needle in str(e.value) and "\n" not in str(e.value)
    report = inspect_fmu(kinematic, toml(tmp_path, text))
    match = report.kinds["kinematic"]
    assert not match.satisfied and any(needle.split(": ")[0] in p for p in match.problems), match.problems


@pytest.mark.parametrize("text, needle", [
    ('[inputs]\nv = { name = "v", scale = 2 }\n', "role 'v' has unknown key(s) scale (known: name, unit)"),
    ('[parameters]\nv_max = "x"\n', "[parameters] has unknown name(s) v_max (known: V_max)"),
])
def test_unknown_keys_are_refused_when_read(tmp_path, text, needle):
    import tomllib
    with pytest.raises(InterfaceError) as e:
        interface_from_dict(tomllib.loads('plant = "kinematic"\n' + text), "iface.toml")
    assert needle in str(e.value)


def test_a_valid_interface_with_parameters_still_opens(kinematic, tmp_path):
    plant = open_plant(kinematic, toml(tmp_path, '[inputs]\nv = "v"\n[parameters]\nV_max = "x"\n'))
    try:
        assert plant.input_roles == ("v", "omega")
    finally:
        plant.close()
    assert inspect_fmu(kinematic).kinds["kinematic"].satisfied


def test_run_with_two_roles_on_one_variable_exits_2(kinematic, tmp_path, capsys):
    iface = toml(tmp_path, '[outputs]\ny = "x"\n')
    sc = tmp_path / "run.toml"
    sc.write_text(f'plant = "{kinematic}"\ninterface = "{iface}"\nstop_time = 0.1\nstep = 0.01\n'
                  f'out = "{tmp_path / "out"}"\n')
    one_line(capsys, main(["run", str(sc), "--no-plots", "--quiet"]), "roles 'x' and 'y' both map to variable 'x'")


@pytest.mark.parametrize("factor", ["0", "-1", "inf", "nan"])
def test_a_base_unit_factor_that_converts_nothing_is_refused(kinematic, tmp_path, factor):
    def edit(text):
        text = text.replace('<Unit name="m">\n            <BaseUnit m="1" />',
                            f'<Unit name="furlong">\n            <BaseUnit m="1" factor="{factor}" />'
                            f'\n        </Unit>\n        <Unit name="m">\n            <BaseUnit m="1" />')
        return re.sub(r'(name="x" [^>]*>\s*<Real unit=")m"', r'\1furlong"', text)
    fmu = edited_fmu(kinematic, tmp_path / "Furlong.fmu", edit)
    with pytest.raises(PlantError) as e:
        open_plant(fmu)
    assert f"unit 'furlong' has <BaseUnit factor=\"{float(factor):g}\">" in str(e.value)


def test_a_base_unit_factor_that_converts_is_used(kinematic, tmp_path):
    # The same edit with factor 201.168 (a furlong in metres): the plant opens and x's scale is that factor.
    def edit(text):
        text = text.replace('<Unit name="m">\n            <BaseUnit m="1" />',
                            '<Unit name="furlong">\n            <BaseUnit m="1" factor="201.168" />'
                            '\n        </Unit>\n        <Unit name="m">\n            <BaseUnit m="1" />')
        return re.sub(r'(name="x" [^>]*>\s*<Real unit=")m"', r'\1furlong"', text)
    plant = open_plant(edited_fmu(kinematic, tmp_path / "Furlong.fmu", edit))
    try:
        assert {m.role: m.scale for m in plant.interface.outputs}["x"] == 201.168
    finally:
        plant.close()


@pytest.mark.parametrize("step", ["0", "-0.1", "nan"])
def test_a_default_experiment_step_size_of_zero_is_refused(kinematic, tmp_path, capsys, step):
    def edit(text):
        return text.replace("    <ModelVariables>", f'    <DefaultExperiment startTime="0" stopTime="1" '
                                                    f'stepSize="{step}" />\n    <ModelVariables>', 1)
    fmu = edited_fmu(kinematic, tmp_path / "Step0.fmu", edit)
    with pytest.raises(SimulationConfigError, match=f'stepSize="{step}", which is no output interval'):
        simulate_fmu(fmu)
    one_line(capsys, main(["simulate", str(fmu), "--no-plots", "--output-file", str(tmp_path / "r.csv")]),
             f'stepSize="{step}"', "--output-interval")
    res = simulate_fmu(fmu, output_interval=0.1)            # given, the experiment's step is not needed
    assert len(res.time) == 11 and math.isclose(res.time[-1], 1.0)


def test_a_start_value_of_time_is_refused(kinematic, tmp_path, capsys, built_fmus):
    for fmu in (kinematic, built_fmus["Kinematic"]["ME3"]):
        with pytest.raises(SimulationConfigError, match=r"'time' is the independent variable"):
            simulate_fmu(fmu, start_values={"time": 3})
        one_line(capsys, main(["simulate", str(fmu), "--start-values", "time", "5", "--no-plots",
                               "--output-file", str(tmp_path / "r.csv")]), "'time' is the independent variable")


def test_the_adapter_refuses_a_value_of_time_itself(kinematic):
    # The master refuses it before a run; the adapter's own set_values (scripts call it) refuses it too.
    plant = open_plant(kinematic)
    try:
        with pytest.raises(PlantError, match=r"'time' is the independent variable"):
            plant.initialize({"time": 3.0})
    finally:
        plant.close()
