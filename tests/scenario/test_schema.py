"""The scenario schema: types and ranges of every key, unknown keys, bounded reads, TOML round trip.

The round trip is checked against an independent reader (the standard library's ``tomllib``) and
against the writer's own output for values a hand-written writer got wrong (nested tables,
quotes, backslashes, control characters, non-ASCII names).
"""

from __future__ import annotations

import math
import os
import tomllib
from dataclasses import replace
from pathlib import Path

import pytest

from orchestrate.errors import WmrCosimError, unknown_key_message
from orchestrate.scenario.schema import MAX_ROWS, MAX_SCENARIO_BYTES, TOP_LEVEL, ScenarioError, ScenarioTypeError
from orchestrate.scenario.scenario import PROJECT_FMU_DIR, Scenario, default_scenario, load_scenario


def _load(tmp_path: Path, text: str | bytes, name: str = "s.toml") -> Scenario:
    p = tmp_path / name
    p.write_bytes(text if isinstance(text, bytes) else text.encode())
    return load_scenario(p)


def _refused(tmp_path: Path, text: str | bytes) -> str:
    with pytest.raises(ScenarioError) as info:
        _load(tmp_path, text)
    msg = str(info.value)
    assert "\n" not in msg and isinstance(info.value, WmrCosimError)
    return msg


def test_every_field_has_a_rule():
    assert set(TOP_LEVEL) == set(Scenario.__dataclass_fields__) - {"base_dir"}


@pytest.mark.parametrize("text, cause", [
    ("stop_time = true\n", "'stop_time' must be a positive number of seconds, got True"),
    ("step = true\n", "'step' must be a positive number of seconds, got True"),
    ("step = false\n", "'step' must be a positive number"),
    ('stop_time = "30"\n', "'stop_time' must be a positive number"),
    ("stop_time = -1.0\n", "'stop_time' must be a positive number of seconds, got -1.0"),
    ("stop_time = inf\n", "'stop_time' must be a positive number"),
    ("step = nan\n", "'step' must be a positive number"),
    ("step = 0\n", "'step' must be a positive number"),
    ('animate = "yes"\n', "'animate' must be true or false, got 'yes'"),
    ("animate = 1\n", "'animate' must be true or false, got 1"),
    ('[controller]\ncompiled = "yes"\n', "'controller.compiled' must be true or false"),
    ("[controller]\nk = true\n", "'controller.k' must be a finite number, got True"),
    ('[controller]\nk = "1"\n', "'controller.k' must be a finite number"),
    ("[controller]\nk = nan\n", "'controller.k' must be a finite number"),
    ("[controller]\ntype = 3\n", "'controller.type' must be a controller name"),
    ('[controller]\nphase0 = "north"\n', "'controller.phase0' must be a finite angle"),
    ("[controller]\nka = [1.0, true]\n", "'controller.ka' must be finite numbers"),
    ("controller = 5\n", "'controller' must be a table"),
    ("[start_values]\nfoo = {a = 1}\n", "'start_values.foo' must be a finite number"),
    ("start_values = 5\n", "'start_values' must be a table"),
    ('[start_values]\nx = "str"\n', "'start_values.x' must be a finite number (the variable's start value), got 'str'"),
    ("[start_values]\nx = true\n", "'start_values.x' must be a finite number"),
    ("initial = [1, 2]\n", "'initial' must be three finite numbers"),
    ("initial = [1, 2, true]\n", "'initial' must be three finite numbers"),
    ('setpoint = "origin"\n', "'setpoint' must be three finite numbers"),
    ("plant = 3\n", "'plant' must be a path (a string), got 3"),
    ('plant = ""\n', "'plant' is an empty path"),
    ('out = ""\n', "'out' is an empty path"),
    ('out = "  "\n', "'out' is an empty path"),
    (f'out = "{"a" * 300}"\n', "'out' has a file name of 300 bytes (at most 255)"),
    ('interface = ["a"]\n', "'interface' must be a path"),
    ('mode = "fast"\n', "'mode' must be sampled or continuous, got 'fast'"),
    ("mode = true\n", "'mode' must be sampled or continuous"),
    ('solver = "radau"\n', "'solver' must be cvode or rk4 or dop853 or euler"),
    ('integrator = "radau"\n', "'solver' must be cvode or rk4 or dop853 or euler"),
    ('solver = "rk4"\nintegrator = "rk4"\n', "'integrator' is the former name of 'solver'"),
    ('relative_tolerance = 0\n', "'relative_tolerance' must be a number in (0, 1)"),
    ('relative_tolerance = 1.5\n', "'relative_tolerance' must be a number in (0, 1)"),
    ('relative_tolerance = true\n', "'relative_tolerance' must be a number in (0, 1)"),
    ('mode = "continuous"\nsolver = "cvode"\n', "integrates the joint state"),
    ('engine = "c"\n', "'engine' must be python or compiled"),
    ('loop = "fast"\n', "'loop' must be auto or python or native"),
    ("step = 1e-300\n", "asks for 3e+301 rows (at most 1e+12)"),
    ("stop_time = 1.0\nstep = 2.0\n", "step 2.0 s exceeds stop_time 1.0 s"),
])
def test_wrong_types_and_ranges_are_refused(tmp_path, text, cause):
    msg = _refused(tmp_path, text)
    assert cause in msg and str(tmp_path / "s.toml") in msg, msg


def test_booleans_are_not_numbers_and_numbers_not_booleans(tmp_path):
    """TOML true is not 1: the bug was a 2-row run for `step = true` (True == 1 s)."""
    with pytest.raises(ScenarioTypeError):
        _load(tmp_path, "step = true\n")
    with pytest.raises(ScenarioTypeError):
        _load(tmp_path, "animate = 1\n")
    assert _load(tmp_path, "animate = true\nstep = 1\nstop_time = 2\n").step == 1


@pytest.mark.parametrize("key, hint", [
    ("stop_tme", "did you mean 'stop_time'?"),
    ("setpiont", "did you mean 'setpoint'?"),
    ("intial", "did you mean 'initial'?"),
    ("Step", "did you mean 'step'?"),
    ("zzz", "known: animate, controller, engine"),
])
def test_unknown_key_names_the_closest_known_key(tmp_path, key, hint):
    msg = _refused(tmp_path, f"{key} = 1\n")
    assert f"unknown key '{key}' ({hint}" in msg, msg


def test_unknown_key_message_is_one_line_for_any_key():
    for key in ("", "a\nb", "x" * 1000, "ü"):
        assert "\n" not in unknown_key_message(key.replace("\n", " "), ["stop_time"])


def test_the_valid_keys_are_accepted(tmp_path):
    sc = _load(tmp_path, 'plant = "Kinematic_CS2.fmu"\ninitial = [1, 2, 0.5]\nsetpoint = [0.0, 0.0, 0.0]\n'
                         'stop_time = 2\nstep = 0.5\nmode = "continuous"\nintegrator = "dop853"\nengine = "python"\n'
                         'loop = "python"\nout = "o"\nanimate = false\n[controller]\ntype = "dixon"\nk = 2\n'
                         'phase0 = "aligned"\ncompiled = true\n[start_values]\nx = 1\n')
    assert sc.initial == (1, 2, 0.5) and sc.controller["k"] == 2 and sc.start_values == {"x": 1}


def test_file_size_is_bounded(tmp_path):
    """A file over 1 MiB is refused by its size: only MAX_SCENARIO_BYTES + 1 bytes are read."""
    big = tmp_path / "big.toml"
    with open(big, "wb") as fh:
        fh.write(b"# padding\n" * (MAX_SCENARIO_BYTES // 10 + 1))
    with pytest.raises(ScenarioError, match=f"larger than {MAX_SCENARIO_BYTES} bytes"):
        load_scenario(big)
    ok = tmp_path / "ok.toml"
    ok.write_bytes(b"#" * (MAX_SCENARIO_BYTES - 2) + b"\n")
    assert load_scenario(ok).stop_time == Scenario().stop_time


@pytest.mark.parametrize("special", ["/dev/zero", "/dev/null", "/dev/urandom", "FOLDER", "FIFO"])
def test_non_regular_files_are_refused_without_reading(tmp_path, special):
    path = {"FOLDER": str(tmp_path), "FIFO": str(tmp_path / "fifo")}.get(special, special)
    if special == "FIFO":
        os.mkfifo(path)       # opening it for reading would block without a writer: refused before open()
    if not Path(path).exists():
        pytest.skip(f"{path} does not exist here")
    with pytest.raises(ScenarioError, match="is not a regular file"):
        load_scenario(path)


def test_binary_file_is_refused_naming_the_file(tmp_path):
    msg = _refused(tmp_path, bytes(range(256)) * 4)
    assert "is not UTF-8 text" in msg and "s.toml" in msg


def test_missing_file(tmp_path):
    with pytest.raises(ScenarioError, match="scenario file not found"):
        load_scenario(tmp_path / "nope.toml")


# -- paths: one rule ---------------------------------------------------------------------------

def test_relative_paths_are_relative_to_the_file(tmp_path, monkeypatch):
    folder = tmp_path / "cfg"
    folder.mkdir()
    (folder / "robot.fmu").write_bytes(b"x")
    sc = _load(folder, 'plant = "robot.fmu"\ninterface = "robot.toml"\nout = "res/a"\n', "run.toml")
    monkeypatch.chdir(tmp_path)     # elsewhere: the paths do not move with the current folder
    assert sc.plant_path() == folder / "robot.fmu"
    assert sc.interface_path() == folder / "robot.toml"
    assert sc.out_path() == folder / "res" / "a"


def test_bare_fmu_name_falls_back_to_the_project_fmus(tmp_path):
    sc = _load(tmp_path, 'plant = "Kinematic_ME3.fmu"\n')
    assert sc.plant_path() == PROJECT_FMU_DIR / "Kinematic_ME3.fmu"


def test_absolute_paths_stay(tmp_path):
    sc = _load(tmp_path, f'plant = "{tmp_path}/x.fmu"\nout = "{tmp_path}/o"\n')
    assert sc.plant_path() == tmp_path / "x.fmu" and sc.out_path() == tmp_path / "o"


def test_default_scenario_paths_are_relative_to_the_current_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert default_scenario().out_path().resolve() == tmp_path / "results" / "default"


# -- writing: tomli-w, round trip --------------------------------------------------------------

ODD = ['quote"d', "back\\slash", "tab\there", "new\nline", "ünïcødé", "dotted.name[1]", "  spaces  ", "#hash", "=eq"]


def test_to_toml_round_trips_through_tomllib(tmp_path):
    """What to_toml writes is read back by tomllib (an independent reader) and by load_scenario to
    the same scenario (paths made absolute, out = '.' i.e. the folder the file is in)."""
    sc = replace(default_scenario(), start_values={name: float(i) + 0.1 for i, name in enumerate(ODD)},
                 controller={"type": "dixon", "k": 1e12, "alpha0": 5e-324, "alpha1": 0.4, "delta_min": 0.0,
                             "phase0": "aligned", "compiled": True},
                 initial=(-1.0, 2.5e-300, math.pi), interface=str(tmp_path / 'my "robot".toml'), animate=True)
    text = sc.to_toml()
    data = tomllib.loads(text)
    assert data["start_values"] == sc.start_values and data["controller"] == sc.controller
    assert data["initial"] == list(sc.initial) and data["out"] == "." and data["animate"] is True
    f = tmp_path / "w" / "scenario.toml"
    f.parent.mkdir()
    f.write_text(text)
    back = load_scenario(f)
    assert back.out_path() == f.parent
    assert back.plant_path() == sc.plant_path().resolve() and back.interface_path() == Path(sc.interface)
    for name in ("initial", "setpoint", "stop_time", "step", "mode", "solver", "relative_tolerance", "engine", "loop", "animate",
                 "controller", "start_values"):
        assert getattr(back, name) == getattr(sc, name), name


def test_to_toml_refuses_what_toml_cannot_hold():
    sc = replace(default_scenario(), start_values={"x": None})
    with pytest.raises(ScenarioTypeError, match="cannot be written as TOML"):
        sc.to_toml()


def test_rows_bound_is_enforced_before_allocation():
    with pytest.raises(ScenarioError, match="rows"):
        default_scenario().with_overrides(stop_time=1.0, step=1.0 / (MAX_ROWS + 10))
    default_scenario().with_overrides(stop_time=1.0, step=1e-6)
