"""A kinematic robot as an FMI 3.0 Co-Simulation FMU written with pythonfmu3 (issue 13's example):
inputs ``cmd.lin`` [m/s] and ``cmd.ang`` [deg/s], outputs ``pose.x_mm`` [mm], ``pose.y_mm`` [mm],
``pose.heading`` [deg]; other FMI 3 types: an Int32 input ``gear`` (the speed is ``gear * cmd.lin``),
UInt64 ``steps`` (doStep calls), Int64 ``elapsed_ms`` and Boolean ``moving`` outputs; unicycle kinematics (eqs. (1)-(4) of Dixon, Jiang & Dawson 2000) integrated
inside ``do_step`` by ``robot_kinematics.advance``. Built at test time (``pythonfmu3 build``)."""

import math

from robot_kinematics import advance
from pythonfmu3 import Boolean, Fmi3Causality, Fmi3Slave, Fmi3Variability, Float64, Int32, Int64, UInt64, Unit
from pythonfmu3.default_experiment import DefaultExperiment

DEG = math.pi / 180.0



class ForeignRobot3(Fmi3Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.description = "kinematic robot with foreign names and units"
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=2.0, step_size=0.01)
        self.lin, self.ang = 0.0, 0.0            # m/s, deg/s
        self.x0_mm, self.y0_mm, self.heading0 = 0.0, 0.0, 0.0
        self.s = [0.0, 0.0, 0.0]                 # SI state: m, m, rad
        self.gear, self.steps, self.elapsed_ms, self.moving = 1, 0, 0, False
        self.register_units([Unit("m/s", m=1, s=-1), Unit("deg/s", rad=1, s=-1, factor=DEG),
                             Unit("mm", m=1, factor=0.001), Unit("deg", rad=1, factor=DEG)])
        io = Fmi3Causality.input
        self.register_variable(Float64("cmd.lin", causality=io, variability=Fmi3Variability.continuous,
                                       start=0.0, unit="m/s", getter=lambda: self.lin, setter=self._set("lin")))
        self.register_variable(Float64("cmd.ang", causality=io, variability=Fmi3Variability.continuous,
                                       start=0.0, unit="deg/s", getter=lambda: self.ang, setter=self._set("ang")))
        for name, k, scale, unit in (("pose.x_mm", 0, 1000.0, "mm"), ("pose.y_mm", 1, 1000.0, "mm"),
                                     ("pose.heading", 2, 1.0 / DEG, "deg")):
            self.register_variable(Float64(name, causality=Fmi3Causality.output, variability=Fmi3Variability.continuous,
                                           unit=unit, getter=(lambda k=k, c=scale: self.s[k] * c)))
        self.register_variable(Int32("gear", causality=io, variability=Fmi3Variability.discrete, start=1))
        self.register_variable(UInt64("steps", causality=Fmi3Causality.output, variability=Fmi3Variability.discrete))
        self.register_variable(Int64("elapsed_ms", causality=Fmi3Causality.output,
                                     variability=Fmi3Variability.discrete))
        self.register_variable(Boolean("moving", causality=Fmi3Causality.output,
                                       variability=Fmi3Variability.discrete))
        for name, attr in (("start.x_mm", "x0_mm"), ("start.y_mm", "y0_mm"), ("start.heading", "heading0")):
            self.register_variable(Float64(name, causality=Fmi3Causality.parameter, variability=Fmi3Variability.fixed,
                                           start=0.0, unit="mm" if "mm" in name else "deg",
                                           getter=(lambda a=attr: getattr(self, a)), setter=self._set(attr)))

    def _set(self, attr):
        def setter(value):
            setattr(self, attr, value)
            if attr.endswith("0_mm") or attr == "heading0":
                self.s = [self.x0_mm / 1000.0, self.y0_mm / 1000.0, self.heading0 * DEG]
        return setter

    def do_step(self, current_time, step_size):
        v = self.gear * self.lin
        self.s = advance(self.s, v, self.ang * DEG, step_size)
        self.steps += 1
        self.elapsed_ms = round(1000 * (current_time + step_size))
        self.moving = v != 0.0 or self.ang != 0.0
        return True
