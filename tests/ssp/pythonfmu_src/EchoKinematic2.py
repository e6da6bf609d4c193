"""A unicycle plant that also outputs a velocity it measures: FMI 2.0 Co-Simulation written with
pythonfmu. Inputs ``u_v`` [m/s], ``u_omega`` [rad/s] (the commands, mapped to the roles ``v``,
``omega`` by an interface file); outputs ``x, y`` [m], ``theta`` [rad] (start values: the initial
pose) and ``v``, ``omega``: half the commands (a deliberately different signal, so that a record
which took the plant's ``v`` for the command held would show it). ``do_step`` integrates eqs.
(1)-(4) of Dixon, Jiang & Dawson (2000) by RK4 on sub-steps of at most 1 ms (``robot_kinematics``)."""

from robot_kinematics import advance
from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real


class EchoKinematic2(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.description = "kinematic unicycle with velocity outputs, by pythonfmu (FMI 2 CS)"
        self.s = [0.0, 0.0, 0.0]
        self.u = [0.0, 0.0]
        for i, name in enumerate(("u_v", "u_omega")):
            self.register_variable(Real(name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                                        start=0.0, getter=(lambda i=i: self.u[i]),
                                        setter=(lambda v, i=i: self.u.__setitem__(i, v))))
        for i, name in enumerate(("x", "y", "theta")):
            self.register_variable(Real(name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                        initial=Fmi2Initial.exact, start=0.0, getter=(lambda i=i: self.s[i]),
                                        setter=(lambda v, i=i: self.s.__setitem__(i, v))))
        for i, name in enumerate(("v", "omega")):
            self.register_variable(Real(name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                        initial=Fmi2Initial.calculated, getter=(lambda i=i: 0.5 * self.u[i])))

    def do_step(self, current_time, step_size):
        self.s = advance(self.s, self.u[0], self.u[1], step_size)
        return True
