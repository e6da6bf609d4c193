"""The SSP systems of the tests: the kinematic loop (a plant and the controller FMU) and the split
motor-driven plant (MotorStage, Gearbox, DriveBody), and the pythonfmu FMUs they use (built at test time)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from ssp_files import Comp, write_ssp

HERE = Path(__file__).resolve().parent
SOURCES = HERE / "pythonfmu_src"
KINEMATICS = HERE.parent / "plant" / "pythonfmu_src" / "robot_kinematics.py"
#: The files packed into every pythonfmu FMU built here (its resources): the kinematic plants' base class
#: and the RK4 it integrates with.
PROJECT_FILES = (SOURCES / "kinematic_slave.py", KINEMATICS)

POSE = [("x", "output", "m"), ("y", "output", "m"), ("theta", "output", "rad")]
COMMANDS = [("v", "input", "m/s"), ("omega", "input", "rad/s")]
AUX = ("w", "z1", "z2", "zd1", "zd2", "delta_d", "V")
LOOP_CONNECTIONS = ([("plant", n, "controller", n) for n in ("x", "y", "theta")]
                    + [("controller", n, "plant", n) for n in ("v", "omega")])
SPLIT_CONNECTIONS = [("motor", "tau_mR", "gearbox", "tau_mR"), ("motor", "tau_mL", "gearbox", "tau_mL"),
                     ("gearbox", "w_mR", "motor", "w_mR"), ("gearbox", "w_mL", "motor", "w_mL"),
                     ("gearbox", "tau_R", "body", "tau_R"), ("gearbox", "tau_L", "body", "tau_L"),
                     ("body", "w_R", "gearbox", "w_R"), ("body", "w_L", "gearbox", "w_L")]
BODY_OUTPUTS = (("x", "m"), ("y", "m"), ("theta", "rad"), ("v", "m/s"), ("omega", "rad/s"), ("w_R", "rad/s"),
                ("w_L", "rad/s"))


def build_pythonfmu(script: str, out: Path) -> Path:
    """``pythonfmu build`` of ``pythonfmu_src/<script>``, with :data:`PROJECT_FILES` (the plants' shared
    ``KinematicSlave`` and the ``robot_kinematics.py`` it integrates with) packed and importable."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([*(str(f.parent) for f in PROJECT_FILES),
                                                       os.environ.get("PYTHONPATH", "")]))
    subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(SOURCES / script), "-d", str(out),
                    *map(str, PROJECT_FILES)], check=True, capture_output=True, text=True, env=env)
    return out / script.replace(".py", ".fmu")


def controller_comp(fmu: Path, units: dict[str, str] | None = None) -> Comp:
    """The controller component (the stand-in declares no units: the connectors give them)."""
    units = units or {}
    return Comp("controller", fmu, [(n, "input", units.get(n, u)) for n, _, u in POSE]
                + [(n, "output", u) for n, _, u in COMMANDS] + [(n, "output", None) for n in AUX])


def loop_ssp(path: Path, plant_fmu: Path, controller_fmu: Path, *, parameters: dict[str, float],
             stop_time: float = 4.0, **kw) -> Path:
    """The kinematic closed loop: ``plant`` (any FMU with x, y, theta out and v, omega in) and ``controller``."""
    plant = Comp("plant", plant_fmu, POSE + COMMANDS)
    return write_ssp(path, [plant, controller_comp(controller_fmu)], LOOP_CONNECTIONS, parameters=parameters,
                     stop_time=stop_time, **kw)


def split_components(fmus: Path, variant: str = "CS2") -> list[Comp]:
    """MotorStage, Gearbox and DriveBody of the project's build, with their coupling connectors."""
    motor = Comp("motor", fmus / f"MotorStage_{variant}.fmu",
                 [("w_mR", "input", "rad/s"), ("w_mL", "input", "rad/s"), ("tau_mR", "output", "N.m"),
                  ("tau_mL", "output", "N.m"), ("i_R", "output", "A"), ("i_L", "output", "A")])
    gear = Comp("gearbox", fmus / f"Gearbox_{variant}.fmu",
                [("tau_mR", "input", "N.m"), ("tau_mL", "input", "N.m"), ("w_R", "input", "rad/s"),
                 ("w_L", "input", "rad/s"), ("tau_R", "output", "N.m"), ("tau_L", "output", "N.m"),
                 ("w_mR", "output", "rad/s"), ("w_mL", "output", "rad/s"), ("phi_R", "output", "rad"),
                 ("phi_L", "output", "rad")])
    body = Comp("body", fmus / f"DriveBody_{variant}.fmu",
                [("tau_R", "input", "N.m"), ("tau_L", "input", "N.m")] + [(n, "output", u) for n, u in BODY_OUTPUTS])
    return [motor, gear, body]


def split_ssp(path: Path, fmus: Path, *, voltages: tuple[float, float] | None = (6.0, 4.0), stop_time: float = 1.0,
              variant: str = "CS2") -> Path:
    """The split plant; ``voltages`` bound as start values of the motor's (unconnected) inputs, or None:
    the voltages are the system's inputs ``V_R``, ``V_L`` (a controller's commands)."""
    comps = split_components(fmus, variant)
    if voltages is not None:
        return write_ssp(path, comps, SPLIT_CONNECTIONS, stop_time=stop_time,
                         parameters={"motor.V_R": voltages[0], "motor.V_L": voltages[1]})
    comps[0].connectors += [("V_R", "input", "V"), ("V_L", "input", "V")]
    return write_ssp(path, comps, SPLIT_CONNECTIONS + [("", "V_R", "motor", "V_R"), ("", "V_L", "motor", "V_L")],
                     stop_time=stop_time, system_connectors=[("V_R", "input", "V"), ("V_L", "input", "V")])


def one_plant_ssp(path: Path, fmu: Path, *, voltages: tuple[float, float] = (6.0, 4.0), stop_time: float = 1.0) -> Path:
    """The one-FMU MotorDriven as a one-component system (the same open-loop path as the split plant)."""
    outputs = [(n, "output", u) for n, u in BODY_OUTPUTS] + [("i_R", "output", "A"), ("i_L", "output", "A")]
    return write_ssp(path, [Comp("plant", fmu, outputs)], [], stop_time=stop_time,
                     parameters={"plant.V_R": voltages[0], "plant.V_L": voltages[1]})
