"""A stand-in for the controller FMU WMR.Control.DixonController (FMI 2.0 Co-Simulation, written with
pythonfmu, no units declared): inputs ``x, y, theta``; parameters ``x_d, y_d, theta_d, k, alpha0, alpha1,
delta_min, phase0``; outputs ``v, omega, w, z1, z2, zd1, zd2, delta_d, V``. It evaluates the project's
``DixonRegulator`` at the inputs as they are read (so a communication point's outputs are the law at
that point's pose) and advances the oscillator phase exactly over each ``doStep`` with the pose held:
the zero-order hold of the project's sampled master, from inside an FMU. Built at test time."""

import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

from orchestrate.controllers.dixon.gains import DixonGains
from orchestrate.controllers.dixon.regulator import DixonRegulator

PARAMETERS = {"x_d": 0.0, "y_d": 0.0, "theta_d": 0.0, "k": 0.3, "alpha0": 2.0, "alpha1": 0.125,
              "delta_min": 1e-3, "phase0": 0.0}
OUTPUTS = ("v", "omega", "w", "z1", "z2", "zd1", "zd2", "delta_d", "V")


class StandInController(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.description = "stand-in Dixon controller (pythonfmu)"
        self.pose = [0.0, 0.0, 0.0]
        self.p = dict(PARAMETERS)
        self.t = 0.0
        self.reg = None
        self.xc = None
        for k, name in enumerate(("x", "y", "theta")):
            self.register_variable(Real(name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                                        start=0.0, getter=lambda k=k: self.pose[k],
                                        setter=lambda v, k=k: self.pose.__setitem__(k, v)))
        for name, value in PARAMETERS.items():
            self.register_variable(Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable,
                                        start=value, getter=lambda n=name: self.p[n],
                                        setter=lambda v, n=name: self.p.__setitem__(n, v)))
        for k, name in enumerate(OUTPUTS):
            self.register_variable(Real(name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                        getter=lambda k=k: self._signals()[k]))

    def _make(self):
        p = self.p
        gains = DixonGains(k=p["k"], alpha0=p["alpha0"], alpha1=p["alpha1"], delta_min=p["delta_min"],
                           phase0=p["phase0"])
        self.reg = DixonRegulator(gains, setpoint=(p["x_d"], p["y_d"], p["theta_d"]))
        self.xc = self.reg.initial_state()

    def _signals(self):
        if self.reg is None:
            self._make()
        return [float(s) for s in self.reg.signals(self.t, np.array(self.pose), self.xc)]

    def exit_initialization_mode(self):
        self._make()

    def do_step(self, current_time, step_size):
        if self.reg is None:
            self._make()
        self.xc = self.reg.advance(current_time, step_size, np.array(self.pose), self.xc)
        self.t = current_time + step_size
        return True
