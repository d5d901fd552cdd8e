"""A plant FMU of the 12/8 SRM that srm-cosim did not write: exported with pythonfmu (PyPI), a
third-party FMI 2.0 Co-Simulation exporter, for tests/test_foreign_plant.py.

An independent model of the machine of machine-model.md: the analytic magnetisation (not the
shipped tables), average PWM (v_p = duty_p * U_dc over the step), the zero-flux clamp, Heun
substeps, free or held mechanics. It has the drive's interface (inputs duty[1..3], T_load,
omega_set; outputs i[1..3], theta, omega, T_e) and none of SRMPlant's per-step statistics: its
outputs are the values at the communication points only. Standard library only (math), so the
FMU needs nothing beyond the Python it runs in."""

import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real

S = math.pi / 8  # half the rotor pole pitch: 22.5 deg, unaligned at x = 0, aligned at x = S
STROKE = math.pi / 12  # 15 deg between the phases
LQ, LD, LSAT, IM, PSIM = 0.023, 0.30, 0.030, 15.0, 0.85
K1 = PSIM - LSAT * IM
K2 = (LD - LSAT) / K1
SUBSTEPS = 10
# outputs under other names (the tests build variants of this plant: a plant whose angle is
# "angle", not "theta", gives the figures no rotor angle under the name they read)
RENAME: dict[str, str] = {}


def _shape(x: float) -> tuple[float, float]:
    """g(x) and g'(x) of the phase position x in [0, 2S)."""
    u = x / S if x <= S else (2 * S - x) / S
    slope = 6.0 / S * (u - u * u)
    return 3 * u * u - 2 * u**3, slope if x <= S else -slope


def _flux(g: float, i: float) -> float:
    return LQ * i + g * ((LSAT - LQ) * i + K1 * (1.0 - math.exp(-K2 * i)))


def _current(g: float, psi: float, guess: float) -> float:
    """i(x, psi) by Newton: psi is strictly increasing in i."""
    if psi <= 0.0:
        return 0.0
    i = max(guess, 0.0)
    for _ in range(30):
        slope = LQ + g * ((LSAT - LQ) + K1 * K2 * math.exp(-K2 * i))
        step = (_flux(g, i) - psi) / slope
        i = max(i - step, 0.0)
        if abs(step) < 1e-12:
            break
    return i


def _torque(slope: float, i: float) -> float:
    return slope * (0.5 * (LSAT - LQ) * i * i + K1 * (i - (1.0 - math.exp(-K2 * i)) / K2))


def _named(output: str) -> str:
    return RENAME.get(output, output)


class LinearSRMPlant(Fmi2Slave):
    author = "srm-cosim tests"
    description = "12/8 SRM, analytic magnetisation, average PWM (a third-party FMU for the tests)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.U_dc, self.R, self.J, self.B = 300.0, 0.9, 0.01, 0.005
        self.theta_0, self.omega_0, self.speed_mode = 0.0, 0.0, 0
        self.duty, self.current, self.psi = [0.0] * 3, [0.0] * 3, [0.0] * 3
        self.T_load, self.omega_set = 0.0, 0.0
        self.theta, self.omega, self.T_e = 0.0, 0.0, 0.0
        self.started = False
        fixed = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        for name in ("U_dc", "R", "J", "B", "theta_0", "omega_0"):
            self.register_variable(Real(name, **fixed))
        self.register_variable(Integer("speed_mode", **fixed))
        for p in range(3):
            self.register_variable(
                Real(
                    f"duty[{p + 1}]",
                    causality=Fmi2Causality.input,
                    getter=lambda p=p: self.duty[p],
                    setter=lambda v, p=p: self.duty.__setitem__(p, v),
                )
            )
        self.register_variable(Real("T_load", causality=Fmi2Causality.input))
        self.register_variable(Real("omega_set", causality=Fmi2Causality.input))
        for p in range(3):
            self.register_variable(
                Real(_named(f"i[{p + 1}]"), causality=Fmi2Causality.output, getter=lambda p=p: self.current[p])
            )
        for name in ("theta", "omega", "T_e"):
            self.register_variable(
                Real(_named(name), causality=Fmi2Causality.output, getter=lambda name=name: getattr(self, name))
            )

    def exit_initialization_mode(self):
        self.theta, self.omega = self.theta_0, self.omega_0
        self.started = True

    def _derivatives(self, psi, theta, omega, guesses):
        currents, torque = [], 0.0
        for p in range(3):
            g, slope = _shape((theta - p * STROKE) % (2 * S))
            i = _current(g, psi[p], guesses[p])
            currents.append(i)
            torque += _torque(slope, i)
        dpsi = []
        for p in range(3):
            v = self.duty[p] * self.U_dc
            dpsi.append(0.0 if psi[p] <= 0.0 and v <= 0.0 else v - self.R * currents[p])
        held = self.speed_mode == 1
        domega = 0.0 if held else (torque - self.T_load - self.B * omega) / self.J
        return dpsi, domega, currents, torque

    def do_step(self, current_time, step_size):
        h = step_size / SUBSTEPS
        held = self.speed_mode == 1
        for _ in range(SUBSTEPS):
            if held:
                self.omega = self.omega_set
            d1, w1, c1, _t = self._derivatives(self.psi, self.theta, self.omega, self.current)
            psi_e = [max(self.psi[p] + h * d1[p], 0.0) for p in range(3)]
            d2, w2, _c, _t = self._derivatives(psi_e, self.theta + h * self.omega, self.omega + h * w1, c1)
            self.psi = [max(self.psi[p] + 0.5 * h * (d1[p] + d2[p]), 0.0) for p in range(3)]
            self.theta += 0.5 * h * (2 * self.omega + h * w1)
            self.omega += 0.5 * h * (w1 + w2)
            self.current = c1
        _d, _w, self.current, self.T_e = self._derivatives(self.psi, self.theta, self.omega, self.current)
        return True
