"""The robot of ``ForeignRobot3.py`` as an FMI 2.0 Co-Simulation FMU written with pythonfmu (which
declares no units): inputs ``cmd.lin`` [m/s], ``cmd.ang`` [deg/s], outputs ``pose.x_mm``,
``pose.y_mm`` [mm], ``pose.heading`` [deg], plus an Integer output ``steps`` (doStep calls) and a
Boolean output ``moving``. Built at test time (``pythonfmu build``)."""

import math

from robot_kinematics import advance
from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real

DEG = math.pi / 180.0



class ForeignRobot2(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.description = "kinematic robot with foreign names and units (FMI 2)"
        self.lin, self.ang = 0.0, 0.0
        self.s = [0.0, 0.0, 0.0]
        self.steps = 0
        self.moving = False
        io = Fmi2Causality.input
        self.register_variable(Real("cmd.lin", causality=io, variability=Fmi2Variability.continuous, start=0.0,
                                    getter=lambda: self.lin, setter=lambda v: setattr(self, "lin", v)))
        self.register_variable(Real("cmd.ang", causality=io, variability=Fmi2Variability.continuous, start=0.0,
                                    getter=lambda: self.ang, setter=lambda v: setattr(self, "ang", v)))
        for name, k, scale in (("pose.x_mm", 0, 1000.0), ("pose.y_mm", 1, 1000.0), ("pose.heading", 2, 1.0 / DEG)):
            self.register_variable(Real(name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                        getter=(lambda k=k, c=scale: self.s[k] * c)))
        self.register_variable(Integer("steps", causality=Fmi2Causality.output, variability=Fmi2Variability.discrete))
        self.register_variable(Boolean("moving", causality=Fmi2Causality.output, variability=Fmi2Variability.discrete))

    def do_step(self, current_time, step_size):
        self.s = advance(self.s, self.lin, self.ang * DEG, step_size)
        self.steps += 1
        self.moving = self.lin != 0.0 or self.ang != 0.0
        return True
