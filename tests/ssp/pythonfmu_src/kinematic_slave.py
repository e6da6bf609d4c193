"""The kinematic unicycle the pythonfmu test plants share (FMI 2.0 Co-Simulation): two command inputs
(named by ``INPUTS``, in the order ``v`` [m/s], ``omega`` [rad/s]) and the pose ``x, y`` [m], ``theta``
[rad] as outputs, whose start values are the initial pose; ``do_step`` integrates eqs. (1)-(4) of Dixon,
Jiang & Dawson (2000) by RK4 on sub-steps of at most 1 ms (``robot_kinematics.advance``). Packed into each
FMU's resources as a project file beside ``robot_kinematics.py``; each plant's script subclasses it
(pythonfmu takes the script's Fmi2Slave class with the longest hierarchy)."""

from robot_kinematics import advance
from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real


class KinematicSlave(Fmi2Slave):
    #: The names of the speed and turn-rate inputs.
    INPUTS = ("v", "omega")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.s = [0.0, 0.0, 0.0]
        self.u = [0.0, 0.0]
        for i, name in enumerate(self.INPUTS):
            self.register_variable(Real(name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                                        start=0.0, getter=(lambda i=i: self.u[i]),
                                        setter=(lambda v, i=i: self.u.__setitem__(i, v))))
        for i, name in enumerate(("x", "y", "theta")):
            self.register_variable(Real(name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                        initial=Fmi2Initial.exact, start=0.0, getter=(lambda i=i: self.s[i]),
                                        setter=(lambda v, i=i: self.s.__setitem__(i, v))))

    def do_step(self, current_time, step_size):
        self.s = advance(self.s, self.u[0], self.u[1], step_size)
        return True
