"""An FMI 3.0 Co-Simulation FMU (pythonfmu3) whose fmi3DoStep, from t >= t_flag on, returns the
flag chosen by `flag`: 0 terminateSimulation, 1 eventHandlingNeeded, 2 earlyReturn. The master
runs without Event Mode or early return and must refuse each with a message
(tests/test_fmi3_members.py). Output `steps`: the steps done."""

from pythonfmu3 import Float64, Fmi3Causality, Fmi3Slave, Fmi3Variability, Int32
from pythonfmu3.fmi3slave import Fmi3StepResult

FLAGS = ("terminateSimulation", "eventHandlingNeeded", "earlyReturn")


class Flags3(Fmi3Slave):
    author = "srm-cosim tests"
    description = "Returns a doStep flag from t_flag on"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time, self.steps, self.flag, self.t_flag = 0.0, 0.0, 0, 0.01
        self.register_variable(
            Float64("time", causality=Fmi3Causality.independent, variability=Fmi3Variability.continuous)
        )
        self.register_variable(Float64("steps", causality=Fmi3Causality.output, variability=Fmi3Variability.continuous))
        fixed = dict(causality=Fmi3Causality.parameter, variability=Fmi3Variability.fixed)
        self.register_variable(Int32("flag", start=0, **fixed))
        self.register_variable(Float64("t_flag", start=0.01, **fixed))

    def do_step(self, current_time, step_size):
        self.steps += 1
        self.time = current_time + step_size
        if current_time < self.t_flag - 1e-12:
            return True
        return Fmi3StepResult(**{FLAGS[self.flag]: True})
