"""A unicycle plant not made by the project: FMI 2.0 Co-Simulation written with pythonfmu, with the
project's role names (inputs ``v`` [m/s], ``omega`` [rad/s]; outputs ``x, y`` [m], ``theta`` [rad], whose
start values are the initial pose) and no units declared (pythonfmu writes none). ``do_step``
integrates eqs. (1)-(4) of Dixon, Jiang & Dawson (2000) by RK4 on sub-steps of at most 1 ms
(``kinematic_slave.KinematicSlave``, with ``robot_kinematics.advance``, packed as project files)."""

from kinematic_slave import KinematicSlave


class ForeignKinematic2(KinematicSlave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.description = "kinematic unicycle by pythonfmu (FMI 2 CS)"
