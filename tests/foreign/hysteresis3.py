"""The controller of tests/fmus/hysteresis (HysteresisController, C, FMI 2.0) as an FMI 3.0
Co-Simulation FMU exported with pythonfmu3 (PyPI), for tests/test_fmi3_members.py: a controller
we did not build with our tool chain, with FMI 3.0 arrays (`phase_current` in, `gate` out), a
Boolean array output (`conducting`) and an Int32 counter (`commutations`).

The law is the C one, operation for operation (math.fmod is C's fmod), so with our plant it
gives the C controller's run bit for bit: inside [angle_on, angle_off) after a phase's unaligned
position the phase is switched on below current_ref - band and freewheels above
current_ref + band; outside the window it is demagnetised (-1). Sampled at the start of each
step, the command is output at its end."""

import math

import numpy as np
from pythonfmu3 import Boolean, Dimension, Float64, Fmi3Causality, Fmi3Slave, Fmi3Status, Fmi3Variability, Int32

THREE = [Dimension(start="3")]
DEFAULTS = {
    "current_ref": 6.0,
    "band": 0.2,
    "angle_on": 0.03490658503988659,
    "angle_off": 0.29670597283903605,
    "stroke": 0.2617993877991494,
    "rotor_pitch": 0.7853981633974483,
}


class HysteresisController3(Fmi3Slave):
    author = "srm-cosim tests"
    description = "Hysteresis current control of a 3-phase SRM, FMI 3.0 (a third-party FMU for the tests)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.phase_current = np.zeros(3)
        self.rotor_angle = 0.0
        self.gate = np.full(3, -1.0)
        self.conducting = np.zeros(3, dtype=bool)
        self.commutations = 0
        for name, value in DEFAULTS.items():
            setattr(self, name, value)
        self.time = 0.0
        continuous = dict(variability=Fmi3Variability.continuous)
        self.register_variable(Float64("time", causality=Fmi3Causality.independent, **continuous))
        self.register_variable(
            Float64(
                "phase_current",
                causality=Fmi3Causality.input,
                dimensions=THREE,
                start=[0.0] * 3,
                setter=self._set_currents,
                **continuous,
            )
        )
        self.register_variable(Float64("rotor_angle", causality=Fmi3Causality.input, start=0.0, **continuous))
        self.register_variable(
            Float64(
                "gate",
                causality=Fmi3Causality.output,
                dimensions=THREE,
                getter=lambda: self.gate.tolist(),
                **continuous,
            )
        )
        self.register_variable(
            Boolean(
                "conducting",
                causality=Fmi3Causality.output,
                variability=Fmi3Variability.discrete,
                dimensions=THREE,
                getter=lambda: self.conducting.tolist(),
            )
        )
        self.register_variable(
            Int32("commutations", causality=Fmi3Causality.output, variability=Fmi3Variability.discrete)
        )
        for name, value in DEFAULTS.items():
            self.register_variable(
                Float64(name, causality=Fmi3Causality.parameter, variability=Fmi3Variability.fixed, start=value)
            )

    def _set_currents(self, values):
        self.phase_current[:] = values

    def exit_initialization_mode(self):
        if not (self.band >= 0.0 and self.rotor_pitch > 0.0 and self.angle_on < self.angle_off):
            self.log("parameters: need band >= 0, rotor_pitch > 0 and angle_on < angle_off", Fmi3Status.error)
            return Fmi3Status.error
        self.gate[:] = -1.0
        return Fmi3Status.ok

    def do_step(self, current_time, step_size):
        for p in range(3):
            x = math.fmod(self.rotor_angle - p * self.stroke, self.rotor_pitch)
            if x < 0.0:
                x += self.rotor_pitch
            i, g = float(self.phase_current[p]), float(self.gate[p])
            if self.angle_on <= x < self.angle_off:
                if i < self.current_ref - self.band:
                    g = 1.0
                elif i > self.current_ref + self.band:
                    g = 0.0
                elif g < 0.0:
                    g = 1.0
            else:
                g = -1.0
            if (g > 0.0) != bool(self.conducting[p]):
                self.commutations += 1
            self.conducting[p] = g > 0.0
            self.gate[p] = g
        self.time = current_time + step_size
        return True
