"""A unicycle plant that also outputs a velocity it measures: FMI 2.0 Co-Simulation written with
pythonfmu. Inputs ``u_v`` [m/s], ``u_omega`` [rad/s] (the commands, mapped to the roles ``v``,
``omega`` by an interface file); outputs ``x, y`` [m], ``theta`` [rad] (start values: the initial
pose) and ``v``, ``omega``: half the commands (a deliberately different signal, so that a record
which took the plant's ``v`` for the command held would show it). ``do_step`` integrates eqs.
(1)-(4) of Dixon, Jiang & Dawson (2000) by RK4 on sub-steps of at most 1 ms
(``kinematic_slave.KinematicSlave``, with ``robot_kinematics.advance``)."""

from kinematic_slave import KinematicSlave
from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Variability, Real


class EchoKinematic2(KinematicSlave):
    INPUTS = ("u_v", "u_omega")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.description = "kinematic unicycle with velocity outputs, by pythonfmu (FMI 2 CS)"
        for i, name in enumerate(("v", "omega")):
            self.register_variable(Real(name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                        initial=Fmi2Initial.calculated, getter=(lambda i=i: 0.5 * self.u[i])))
