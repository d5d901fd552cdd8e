"""A bouncing ball as an FMI 3.0 Model Exchange FMU exported with pythonfmu3 (PyPI), for the
master's event handling (tests/test_fmi3_members.py): a state event (the floor, event
indicator h) and a time event (a kick of dv at t_kick, announced as the next event time), both
between communication points. States h, v; h' = v, v' = -g; at the floor v := -e v."""

from pythonfmu3 import Float64, Fmi3Causality, Fmi3Initial, Fmi3SlaveBase, Fmi3Variability, ModelExchange
from pythonfmu3.modelexchange import Fmi3UpdateDiscreteStatesResult


class Ball3(Fmi3SlaveBase, ModelExchange):
    author = "srm-cosim tests"
    description = "Bouncing ball with a kick (state and time events)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time = 0.0
        self.h, self.v, self.der_h, self.der_v = 1.0, 0.0, 0.0, 0.0
        self.g, self.e, self.t_kick, self.dv = 9.81, 0.8, 0.3, 2.0
        self.kicked = False
        self.z = self.h
        continuous = dict(variability=Fmi3Variability.continuous)
        self.register_variable(Float64("time", causality=Fmi3Causality.independent, **continuous))
        exact = dict(causality=Fmi3Causality.output, initial=Fmi3Initial.exact, **continuous)
        self.register_variable(Float64("h", start=1.0, **exact))
        self.register_variable(Float64("der_h", causality=Fmi3Causality.local, derivative=1, **continuous))
        self.register_variable(Float64("v", start=0.0, **exact))
        self.register_variable(Float64("der_v", causality=Fmi3Causality.local, derivative=3, **continuous))
        fixed = dict(causality=Fmi3Causality.parameter, variability=Fmi3Variability.fixed)
        for name in ("g", "e", "t_kick", "dv"):
            self.register_variable(Float64(name, start=getattr(self, name), **fixed))
        self.register_variable(
            Float64("z", causality=Fmi3Causality.local, getter=lambda: self.h, **continuous), has_event_indicator=True
        )

    def get_continuous_state_derivatives(self):
        self.der_h, self.der_v = self.v, -self.g
        return [self.der_h, self.der_v]

    def get_event_indicators(self):
        return [self.h]

    def update_discrete_states(self):
        changed = False
        if not self.kicked and self.time >= self.t_kick:
            self.v += self.dv
            self.kicked, changed = True, True
        if self.h <= 0.0 and self.v < 0.0:
            self.h, self.v, changed = 0.0, -self.e * self.v, True
        return Fmi3UpdateDiscreteStatesResult(
            valuesOfContinuousStatesChanged=changed,
            nextEventTimeDefined=not self.kicked,
            nextEventTime=self.t_kick,
        )
