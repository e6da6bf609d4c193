"""An FMI 2.0 Co-Simulation FMU (pythonfmu) that ends the simulation itself: ``do_step`` returns
False once the time reaches ``stop_at`` (0.5 s), which pythonfmu reports as ``fmi2Discard`` with
``fmi2Terminated`` true -- FMI 2's terminateSimulation for Co-Simulation."""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class Stopper2(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.t = 0.0
        self.stop_at = 0.5
        self.register_variable(Real("t", causality=Fmi2Causality.output))
        self.register_variable(Real("stop_at", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                    start=0.5))

    def do_step(self, current_time, step_size):
        self.t = current_time + step_size
        return self.t < self.stop_at - 1e-12
