"""The scenario's ``[sensors]`` table: types, ranges, unknown keys, what it refuses, the written scenario.

The round trip is checked with the standard library's ``tomllib`` (an independent reader) and by
running the written ``scenario.toml`` again: the same ``result.csv`` bytes.
"""

from __future__ import annotations

import tomllib
import warnings
from pathlib import Path

import pytest

from orchestrate.controllers.sensors import SensedBlock, SensorConfig, SensorWarning
from orchestrate.errors import WmrCosimError
from orchestrate.plant.adapter import open_plant
from orchestrate.scenario.closed_loop import ToolchainError, closed_loop_start_values
from orchestrate.scenario.registry import make_controller, odometry_geometry, with_sensors
from orchestrate.scenario.run import run_scenario
from orchestrate.scenario.scenario import Scenario, ScenarioError, default_scenario, load_scenario


def _load(tmp_path: Path, text: str) -> Scenario:
    p = tmp_path / "s.toml"
    p.write_text(text)
    return load_scenario(p)


def _refused(tmp_path: Path, text: str) -> str:
    with pytest.raises(ScenarioError) as info:
        _load(tmp_path, text)
    msg = str(info.value)
    assert "\n" not in msg and isinstance(info.value, WmrCosimError)
    return msg


def test_sensors_table_is_read(tmp_path):
    sc = _load(tmp_path, "[sensors]\nnoise = [0.001, 0.002]\nencoder_ticks = 512\ndelay = 0.02\n"
                         "controller_period = 0.05\nseed = 9\n")
    cfg = sc.sensor_config()
    assert cfg == SensorConfig(noise=(0.001, 0.002), encoder_ticks=512, delay=0.02, controller_period=0.05, seed=9)
    assert default_scenario().sensor_config() is None


@pytest.mark.parametrize("text, cause", [
    ("[sensors]\nnosie = [0.001, 0.0]\n", "unknown key 'nosie' (did you mean 'noise'?)"),
    ("[sensors]\nnoise = 0.001\n", "'sensors.noise' must be two finite numbers"),
    ("[sensors]\nnoise = [-0.001, 0.0]\n", "sensors.noise sigma_pos must be >= 0"),
    ("[sensors]\nencoder_ticks = 0\n", "sensors.encoder_ticks must be a positive whole number"),
    ("[sensors]\nencoder_ticks = 512.0\n", "'sensors.encoder_ticks' must be a whole number"),
    ("[sensors]\nseed = true\n", "'sensors.seed' must be a whole number"),
    ("[sensors]\ndelay = \"1\"\n", "'sensors.delay' must be a finite number"),
    ("step = 0.01\n[sensors]\ndelay = 0.015\n", "sensors.delay 0.015 s is not a whole number of communication steps"),
    ("step = 0.01\n[sensors]\ncontroller_period = 0.025\n", "controller_period 0.025 s is not a whole number"),
    ("mode = \"continuous\"\n[sensors]\nnoise = [0.001, 0.0]\n", "needs mode = sampled"),
    ("engine = \"compiled\"\n[sensors]\nnoise = [0.001, 0.0]\n", "needs engine = python"),
    ("sensors = 3\n", "'sensors' must be a table"),
])
def test_bad_sensor_tables_are_refused_in_one_line(tmp_path, text, cause):
    assert cause in _refused(tmp_path, text)


def test_an_empty_sensor_changes_nothing_in_the_written_scenario():
    assert "sensors" not in default_scenario().to_toml()
    sc = default_scenario().with_overrides(sensors={"noise": [1e-3, 0.0], "seed": 3})
    assert tomllib.loads(sc.to_toml())["sensors"] == {"noise": [1e-3, 0.0], "seed": 3}


def test_the_compiled_closed_loop_refuses_a_sensor():
    sc = default_scenario().with_overrides(sensors={"noise": [1e-3, 0.0]})
    with pytest.raises(ToolchainError, match="no sensor"):
        closed_loop_start_values(sc)


def test_odometry_geometry_comes_from_the_plant_when_it_declares_it(built_fmus):
    rigid = open_plant(built_fmus["RigidBody"]["CS2"])
    kin = open_plant(built_fmus["Kinematic"]["CS2"])
    sc = default_scenario()
    assert odometry_geometry(sc, rigid) == {"wheel_radius": rigid.start_value("r"), "half_axle": rigid.start_value("L")}
    assert odometry_geometry(replace_sensors(sc, {"wheel_radius": 0.05}), kin) == {"wheel_radius": 0.05}
    over = Scenario(start_values={"r": 0.08})
    assert odometry_geometry(over, rigid)["wheel_radius"] == 0.08
    with pytest.raises(ScenarioError, match="contradicts the plant's parameter r"):
        odometry_geometry(replace_sensors(sc, {"wheel_radius": 0.05}), rigid)
    block = with_sensors(make_controller({"type": "aicardi"}, (0, 0, 0)),
                         replace_sensors(sc, {"encoder_ticks": 100, "wheel_radius": 0.05}), kin)
    assert isinstance(block, SensedBlock) and block.config.wheel_radius == 0.05 and block.config.half_axle == 0.165


def replace_sensors(sc: Scenario, table: dict) -> Scenario:
    return sc.with_overrides(sensors=table)


def test_with_sensors_warns_for_the_dixon_law_only():
    sc = default_scenario().with_overrides(sensors={"noise": [1e-3, 1e-3]})
    with pytest.warns(SensorWarning, match=r"= 0.01 safe \(k = 1, P = 0.01 s\): --delta-min 0.01$"):
        with_sensors(make_controller({"type": "dixon", "k": 1.0}, (0, 0, 0)), sc)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with_sensors(make_controller({"type": "dixon", "k": 1.0, "delta_min": 0.01}, (0, 0, 0)), sc)
        with_sensors(make_controller({"type": "dixon", "k": 1.0, "delta_min": 0.01}, (0, 0, 0)),
                     sc.with_overrides(sensors=sc.sensors | {"controller_period": 0.01}), None)
    with pytest.warns(SensorWarning, match=r"P = 0.04 s\): --delta-min 0.02$"):   # sqrt(1e-3 * 0.04 / 0.1)
        with_sensors(make_controller({"type": "dixon", "k": 1.0, "delta_min": 0.01}, (0, 0, 0)),
                     sc.with_overrides(sensors=sc.sensors | {"controller_period": 0.04}), None)
        with_sensors(make_controller({"type": "aicardi"}, (0, 0, 0)), sc)


def test_written_scenario_repeats_the_sensed_run_byte_for_byte(built_fmus, tmp_path):
    sc = Scenario(plant=str(built_fmus["Kinematic"]["CS2"]), stop_time=3.0, out=str(tmp_path / "a"),
                  controller={"type": "dixon", "delta_min": 0.01},
                  sensors={"noise": [1e-3, 1e-3], "encoder_ticks": 256, "delay": 0.03, "controller_period": 0.02,
                           "seed": 4})
    run_scenario(sc, progress=False, plots=False)
    again = load_scenario(tmp_path / "a" / "scenario.toml").with_overrides(out=str(tmp_path / "b"))
    run_scenario(again, progress=False, plots=False)
    assert (tmp_path / "a" / "result.csv").read_bytes() == (tmp_path / "b" / "result.csv").read_bytes()
