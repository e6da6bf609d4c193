"""The unicycle kinematics both pythonfmu robots integrate inside ``do_step`` (eqs. (1)-(4) of Dixon,
Jiang & Dawson 2000): RK4 on sub-steps of at most 1 ms, as the project's own Co-Simulation FMU does.
Packed into each FMU's resources as a project file (``pythonfmu build -f ROBOT.py robot_kinematics.py``)."""

import math


def _rates(s, v, w):
    return (v * math.cos(s[2]), v * math.sin(s[2]), w)


def advance(s, v, w, step_size):
    """The state ``s = [x, y, theta]`` (m, m, rad) after ``step_size`` s at speed ``v`` [m/s] and turn rate ``w`` [rad/s]."""
    n = max(1, math.ceil(step_size / 1e-3 - 1e-9))
    dt = step_size / n
    for _ in range(n):
        k1 = _rates(s, v, w)
        k2 = _rates([s[i] + 0.5 * dt * k1[i] for i in range(3)], v, w)
        k3 = _rates([s[i] + 0.5 * dt * k2[i] for i in range(3)], v, w)
        k4 = _rates([s[i] + dt * k3[i] for i in range(3)], v, w)
        s = [s[i] + dt / 6.0 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]) for i in range(3)]
    return s
