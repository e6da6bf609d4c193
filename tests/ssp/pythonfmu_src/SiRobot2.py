"""A kinematic robot in SI names (``v``, ``omega`` in; ``x``, ``y``, ``theta`` out) as an FMI 2.0
Co-Simulation FMU written with pythonfmu (no units declared; the SSP's connectors give them), for an SSP
in place of the project's plant. It integrates eqs. (1)-(4) with the RK4 of ``robot_kinematics.py``
(sub-steps of at most 1 ms). Built at test time."""

from robot_kinematics import advance
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class SiRobot2(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.description = "kinematic robot (pythonfmu, SI names)"
        self.cmd = [0.0, 0.0]
        self.s = [0.0, 0.0, 0.0]
        for k, name in enumerate(("v", "omega")):
            self.register_variable(Real(name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                                        start=0.0, getter=lambda k=k: self.cmd[k],
                                        setter=lambda v, k=k: self.cmd.__setitem__(k, v)))
        for k, name in enumerate(("x", "y", "theta")):
            self.register_variable(Real(name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                        initial="exact", start=0.0, getter=lambda k=k: self.s[k],
                                        setter=lambda v, k=k: self.s.__setitem__(k, v)))

    def do_step(self, current_time, step_size):
        self.s = advance(self.s, self.cmd[0], self.cmd[1], step_size)
        return True
