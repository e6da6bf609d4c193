"""inspect's suggested interface file is written with tomli-w: names that a hand-written writer
broke (quotes, backslashes, control characters, non-ASCII) and notes with newlines round-trip
through the standard library's tomllib (an independent reader) and the interface parser."""

from __future__ import annotations

import tomllib

from orchestrate.plant.inspect_fmu import Suggestion, _toml
from orchestrate.plant.interface import interface_from_dict

NAMES = {"v": 'cmd."v"', "omega": "cmd\\omega", "x": "body.x\ttab", "y": "ünï.y", "theta": "θ\x7f[1]"}


def test_suggestion_round_trips_through_tomllib():
    chosen = {role: Suggestion(name, 90, "unit match\nplant = 'injected'", "deg" if role == "theta" else None)
              for role, name in NAMES.items()}
    text = _toml("kinematic", chosen, "odd\nname.fmu")
    data = tomllib.loads(text)                  # a newline in a note or the file name cannot end a comment
    assert data["plant"] == "kinematic" and "injected" not in str(data)
    iface = interface_from_dict(data)
    assert {m.role: m.name for m in iface.inputs + iface.outputs} == NAMES
    assert next(m for m in iface.outputs if m.role == "theta").unit == "deg"


def test_a_missing_role_is_a_comment():
    chosen = {role: Suggestion(name, 90, "mapped") for role, name in NAMES.items()} | {"y": None}
    data = tomllib.loads(_toml("kinematic", chosen, "robot.fmu"))
    assert "y" not in data["outputs"] and data["outputs"]["x"] == NAMES["x"]
