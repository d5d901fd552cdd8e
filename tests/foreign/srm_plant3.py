"""The plant of srm_plant.py as an FMI 3.0 FMU, exported with pythonfmu3 (PyPI, a third-party
FMI 3.0 exporter), for tests/test_fmi3_members.py. One FMU, both interfaces:

- Co-Simulation: the Heun substeps of srm_plant.py over each communication step;
- Model Exchange: the same right-hand side, states psi[3], theta, omega, integrated by the
  importer (the master's cvode or euler).

Its interface uses FMI 3.0 arrays where srm_plant.py has scalars: inputs `duty` (3) and outputs
`i` (3) are arrays, so a copy of the default map connects their elements ("plant.i[2]"). The
physics (magnetisation, current inversion, torque) is srm_plant.py's, shipped beside this script
(a project file of the build) and imported from it."""

import numpy as np
from pythonfmu3 import (
    CoSimulation,
    Dimension,
    Float64,
    Fmi3Causality,
    Fmi3Initial,
    Fmi3SlaveBase,
    Fmi3Variability,
    Int32,
    ModelExchange,
)
from srm_plant import STROKE, SUBSTEPS, S, _current, _shape, _torque

THREE = [Dimension(start="3")]


class SRMPlant3(Fmi3SlaveBase, ModelExchange, CoSimulation):
    author = "srm-cosim tests"
    description = "12/8 SRM, analytic magnetisation, average PWM, FMI 3.0 (a third-party FMU for the tests)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time = 0.0
        self.U_dc, self.R, self.J, self.B = 300.0, 0.9, 0.01, 0.005
        self.theta_0, self.omega_0, self.speed_mode = 0.0, 0.0, 0
        self.duty = np.zeros(3)
        self.psi = np.zeros(3)
        self.der_psi = np.zeros(3)
        self.guess = [0.0, 0.0, 0.0]
        self.T_load, self.omega_set = 0.0, 0.0
        self.theta_s, self.omega_s = 0.0, 0.0  # the mechanical states
        self.der_theta, self.der_omega = 0.0, 0.0
        self.register_variable(
            Float64("time", causality=Fmi3Causality.independent, variability=Fmi3Variability.continuous)
        )
        fixed = dict(causality=Fmi3Causality.parameter, variability=Fmi3Variability.fixed)
        for name in ("U_dc", "R", "J", "B", "theta_0", "omega_0"):
            self.register_variable(Float64(name, start=getattr(self, name), **fixed))
        self.register_variable(Int32("speed_mode", start=0, **fixed))
        continuous = dict(variability=Fmi3Variability.continuous)
        self.register_variable(  # its own setter: pythonfmu3 0.3.4's array setter calls numpy.reshape(newshape=...)
            Float64(
                "duty",
                causality=Fmi3Causality.input,
                dimensions=THREE,
                start=[0.0] * 3,
                setter=self._set_duty,
                **continuous,
            )
        )
        self.register_variable(Float64("T_load", causality=Fmi3Causality.input, start=0.0, **continuous))
        self.register_variable(Float64("omega_set", causality=Fmi3Causality.input, start=0.0, **continuous))
        self.register_variable(
            Float64(
                "i", causality=Fmi3Causality.output, dimensions=THREE, getter=lambda: self._currents(), **continuous
            )
        )
        self.register_variable(
            Float64("theta", causality=Fmi3Causality.output, getter=lambda: self.theta_s, **continuous)
        )
        self.register_variable(
            Float64("omega", causality=Fmi3Causality.output, getter=lambda: self._speed(), **continuous)
        )
        self.register_variable(
            Float64("T_e", causality=Fmi3Causality.output, getter=lambda: self._rhs()[3], **continuous)
        )
        local = dict(causality=Fmi3Causality.local, **continuous)
        exact = dict(start=0.0, initial=Fmi3Initial.exact, **local)
        for p in range(3):  # scalar states: pythonfmu3 0.3.4 writes no derivative of an array
            vr = len(self.vars)
            self.register_variable(
                Float64(f"psi{p + 1}", getter=lambda p=p: self.psi[p], setter=self._psi_setter(p), **exact)
            )
            self.register_variable(
                Float64(f"der_psi{p + 1}", derivative=vr, getter=lambda p=p: self.der_psi[p], **local)
            )
        theta = len(self.vars)
        self.register_variable(Float64("theta_s", **exact))
        self.register_variable(Float64("der_theta", derivative=theta, **local))
        omega = len(self.vars)
        self.register_variable(Float64("omega_s", **exact))
        self.register_variable(Float64("der_omega", derivative=omega, **local))

    def _set_duty(self, values):
        self.duty[:] = values

    def _psi_setter(self, p):
        def set_psi(value):
            self.psi[p] = value

        return set_psi

    def exit_initialization_mode(self):
        self.theta_s, self.omega_s = self.theta_0, self.omega_0

    def _speed(self) -> float:
        return self.omega_set if self.speed_mode == 1 else self.omega_s

    def _rhs(self, psi=None, theta=None, omega=None):
        """dpsi, dtheta, domega, torque and the currents at a state (default: the FMU's)."""
        psi = self.psi if psi is None else psi
        theta = self.theta_s if theta is None else theta
        omega = self._speed() if omega is None else omega
        currents, torque = [], 0.0
        for p in range(3):
            g, slope = _shape((theta - p * STROKE) % (2 * S))
            i = _current(g, float(psi[p]), self.guess[p])
            currents.append(i)
            torque += _torque(slope, i)
        self.guess = currents
        dpsi = []
        for p in range(3):
            v = float(self.duty[p]) * self.U_dc
            dpsi.append(0.0 if psi[p] <= 0.0 and v <= 0.0 else v - self.R * currents[p])
        domega = 0.0 if self.speed_mode == 1 else (torque - self.T_load - self.B * omega) / self.J
        return dpsi, omega, domega, torque, currents

    def _currents(self) -> list[float]:
        return self._rhs()[4]

    def get_continuous_state_derivatives(self) -> list[float]:
        dpsi, dtheta, domega, _, _ = self._rhs()
        self.der_psi[:] = dpsi
        self.der_theta, self.der_omega = dtheta, domega
        return [*dpsi, dtheta, domega]

    def do_step(self, current_time: float, step_size: float) -> bool:
        """srm_plant.py's Heun substeps (the zero-flux clamp after each stage)."""
        h = step_size / SUBSTEPS
        for _ in range(SUBSTEPS):
            d1, w, a1, _, _ = self._rhs()
            psi_e = np.maximum(self.psi + h * np.array(d1), 0.0)
            d2, _, a2, _, _ = self._rhs(psi_e, self.theta_s + h * w, w + h * a1)
            self.psi = np.maximum(self.psi + 0.5 * h * (np.array(d1) + np.array(d2)), 0.0)
            self.theta_s += 0.5 * h * (2 * w + h * a1)
            if self.speed_mode != 1:
                self.omega_s += 0.5 * h * (a1 + a2)
        self.time = current_time + step_size
        return True
