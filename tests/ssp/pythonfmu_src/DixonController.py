"""A stand-in for the controller FMU ``WMR.Control.DixonController``: an FMI 2.0 Co-Simulation FMU written
with pythonfmu that evaluates the project's sampled law (``orchestrate.controllers.dixon.DixonRegulator``:
``signals`` at each sample, ``advance`` over the sample period with the sampled pose held).

Sampling: the inputs ``x, y, theta`` are read at ``exitInitializationMode`` (t0) and at the start of
every ``doStep`` whose communication point is a sample instant ``t0 + i * sample_period``; the outputs
are the law at that sample, held until the next one. Built at test time (``pythonfmu build``); it runs
in the importing process's Python (fmpy and libcosim load it in-process), which has ``orchestrate``.
"""

import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

PARAMETERS = {"x_d": 0.0, "y_d": 0.0, "theta_d": 0.0, "k": 0.3, "alpha0": 2.0, "alpha1": 0.125,
              "delta_min": 1e-3, "phase0": 0.0, "sample_period": 0.01}
OUTPUTS = ("v", "omega", "w", "z1", "z2", "zd1", "zd2", "delta_d", "V")


class DixonController(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.description = "stand-in for WMR.Control.DixonController (the project's sampled law in pythonfmu)"
        self.p = dict(PARAMETERS)
        self.pose = [0.0, 0.0, 0.0]
        self.out = [0.0] * len(OUTPUTS)
        for i, name in enumerate(("x", "y", "theta")):
            self.register_variable(Real(name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                                        start=0.0, getter=(lambda i=i: self.pose[i]),
                                        setter=(lambda v, i=i: self.pose.__setitem__(i, v))))
        for name, value in PARAMETERS.items():
            self.register_variable(Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                        start=value, getter=(lambda n=name: self.p[n]),
                                        setter=(lambda v, n=name: self.p.__setitem__(n, v))))
        for i, name in enumerate(OUTPUTS):
            self.register_variable(Real(name, causality=Fmi2Causality.output, variability=Fmi2Variability.discrete,
                                        getter=(lambda i=i: self.out[i])))
        self.law = None

    def setup_experiment(self, start_time, stop_time, tolerance):
        self.t0 = float(start_time)

    def exit_initialization_mode(self):
        from orchestrate.controllers.dixon.gains import DixonGains
        from orchestrate.controllers.dixon.regulator import DixonRegulator
        p = self.p
        gains = DixonGains(k=p["k"], alpha0=p["alpha0"], alpha1=p["alpha1"], delta_min=p["delta_min"],
                           phase0=p["phase0"])
        self.law = DixonRegulator(gains, (p["x_d"], p["y_d"], p["theta_d"]))
        self.n = 0                                        # samples taken
        self.t_s = getattr(self, "t0", 0.0)               # time of the last sample
        self.xc = self.law.initial_state()
        self.held = list(self.pose)
        self._sample(self.t_s)

    def _sample(self, t):
        self.held = list(self.pose)
        self.out = [float(s) for s in self.law.signals(t, self.held, self.xc)]

    def do_step(self, current_time, step_size):
        T = self.p["sample_period"]
        nxt = self.t0 + (self.n + 1) * T
        if self.n == 0 and abs(current_time - self.t0) <= 1e-9 * max(1.0, T):
            self._sample(self.t_s)                        # the first step: the inputs set for it
        while abs(current_time - nxt) <= 1e-9 * max(1.0, abs(nxt)) or current_time > nxt:
            self.xc = self.law.advance(self.t_s, nxt - self.t_s, self.held, self.xc)
            self.n += 1
            self.t_s = nxt
            self._sample(nxt)
            nxt = self.t0 + (self.n + 1) * T
        return True
