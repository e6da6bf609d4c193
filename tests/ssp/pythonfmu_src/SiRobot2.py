"""A kinematic robot in SI names (``v``, ``omega`` in; ``x``, ``y``, ``theta`` out) as an FMI 2.0
Co-Simulation FMU written with pythonfmu (no units declared; the SSP's connectors give them), for an SSP
in place of the project's plant. It integrates eqs. (1)-(4) with the RK4 of ``robot_kinematics.py``
(sub-steps of at most 1 ms; ``kinematic_slave.KinematicSlave``). Built at test time."""

from kinematic_slave import KinematicSlave


class SiRobot2(KinematicSlave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.description = "kinematic robot (pythonfmu, SI names)"
