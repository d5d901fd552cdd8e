"""An independent plain-Python implementation of one DPTCController control period.

Written from the equations of torque-control.md (and the choices documented in docs/controller.md),
not from the C code: it reads the same machine tables through srm_cosim.machine.data, decides
phase roles per phase from the angle, and evaluates every method the direct way (e.g. FCS-MPTC
builds all nine candidates as a list, DPTC lists its whole allocation set). The tests compare its
duties, allocations and strategy with the FMU's for random controller states.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from srm_cosim.machine.data import MachineData, fold_position, lookup
from srm_cosim.machine.speed import rad_per_s_to_rpm

OMEGA_LIM_UNBOUNDED = 1e4  # rad/s, reported when no outgoing phase carries flux
PENALTY = 1e6  # current-limit penalty scale
DITC, FCS_MPTC, PWM_DITC, DPTC = 1, 2, 3, 4


@dataclass(frozen=True)
class Params:
    """Controller parameters with the defaults of torque-control.md (angles in rad)."""

    method: int = DPTC
    control_mode: int = 0
    Ts: float = 1e-4
    Kp: float = 0.14
    Ki: float = 0.18
    T_max: float = 12.0
    T_ref_0: float = 0.0
    theta_on: float = math.radians(2.0)
    theta_off: float = math.radians(19.0)
    dT1: float = 0.1
    dT2: float = 0.3
    lambda_i: float = 0.02
    lambda_sw: float = 0.0
    n_alloc: int = 10
    alloc_set: int = 0  # DPTC: 0 the spec's reading of (20)-(24), 1 the symmetric reading
    speed_limit: int = 1  # DPTC switch: 0 off, 1 per-period omega_lim, 2 speed boundary
    i_max: float = 10.0
    speed_hysteresis: float = 0.9
    delay_compensation: bool = True
    U_dc: float = 300.0
    R: float = 0.9

    def fmu_parameters(self) -> dict:
        """The same values as FMU parameter names."""
        return {name: getattr(self, name) for name in self.__dataclass_fields__}


@dataclass(frozen=True)
class Memory:
    """What the controller remembers between periods."""

    integrator: float = 0.0
    duty_prev: tuple[float, float, float] = (0.0, 0.0, 0.0)
    fallback: bool = False


@dataclass(frozen=True)
class Inputs:
    i: tuple[float, float, float]
    theta: float
    omega: float
    omega_ref: float = 0.0
    T_ref_in: float = 0.0


@dataclass
class Decision:
    duty: list[float]
    T_phase_ref: list[float]
    strategy: int
    alloc_index: int
    T_ref: float = 0.0
    T_est: float = 0.0
    omega_lim: float = 0.0
    memory: Memory = field(default_factory=Memory)


@dataclass(frozen=True)
class Phase:
    """One phase: sampled values, base instant (when the new duty starts) and planning instant."""

    x: float  # sampled position in [0, 2S)
    i: float
    psi: float
    T: float
    x_base: float
    i_base: float
    psi_base: float
    T_base: float
    x_next: float  # planning position in [0, 2S), unfolded


def _wrap(md: MachineData, x: float) -> float:
    period = 2.0 * md.half_pitch
    x = math.fmod(x, period)
    if x < 0.0:
        x += period
    return 0.0 if x >= period else x


def _signed(md: MachineData, table: str, x: float, y: float) -> float:
    folded, sign = fold_position(md, x)
    return sign * lookup(md, table, folded, y)


def _unsigned(md: MachineData, table: str, x: float, y: float) -> float:
    folded, _ = fold_position(md, x)
    return lookup(md, table, folded, y)


class Oracle:
    """One control period at a time, for given machine tables and parameters."""

    def __init__(self, md: MachineData, params: Params):
        self.md = md
        self.p = params

    # --- estimation --------------------------------------------------------------------------

    def phases(self, u: Inputs, duty_prev) -> list[Phase]:
        md, p = self.md, self.p
        lead = p.Ts * u.omega
        out = []
        for k in range(3):
            x = _wrap(md, u.theta - k * md.stroke)
            i = max(0.0, u.i[k])
            psi = _unsigned(md, "psi_xi", x, i)
            T = _signed(md, "T_xi", x, i)
            if p.delay_compensation:
                x_base = _wrap(md, u.theta + lead - k * md.stroke)
                x_next = _wrap(md, u.theta + 2.0 * lead - k * md.stroke)
                psi_base = max(0.0, psi + p.Ts * (duty_prev[k] * p.U_dc - p.R * i))
                i_base = max(0.0, _unsigned(md, "i_xpsi", x_base, psi_base))
                T_base = _signed(md, "T_xpsi", x_base, psi_base)
            else:
                x_base, psi_base, i_base, T_base = x, psi, i, T
                x_next = _wrap(md, u.theta + lead - k * md.stroke)
            out.append(Phase(x, i, psi, T, x_base, i_base, psi_base, T_base, x_next))
        return out

    def roles(self, ph: list[Phase]) -> tuple[int, int, int]:
        """(incoming, outgoing, third): the phases whose base position minus theta_on falls in
        the first, second and third stroke of the electrical period."""
        md, p = self.md, self.p
        sector = []
        for q in ph:
            r = (q.x_base - p.theta_on) % (2.0 * md.half_pitch)
            sector.append(min(2, int(r // md.stroke)))
        return sector.index(0), sector.index(1), sector.index(2)

    def flux_next(self, q: Phase, d: float) -> float:
        return max(0.0, q.psi_base + self.p.Ts * (d * self.p.U_dc - self.p.R * q.i_base))

    def torque_next(self, q: Phase, psi: float) -> float:
        return _signed(self.md, "T_xpsi", q.x_next, psi)

    def current_next(self, q: Phase, psi: float) -> float:
        return max(0.0, _unsigned(self.md, "i_xpsi", q.x_next, psi))

    def motoring_next(self, q: Phase) -> bool:
        return q.x_next <= self.md.half_pitch

    def flux_target(self, q: Phase, T: float) -> float:
        if not self.motoring_next(q) or T <= 0.0:
            return 0.0
        return max(0.0, _unsigned(self.md, "psi_xT", q.x_next, T))

    def duty_for(self, q: Phase, psi_target: float) -> float:
        p = self.p
        d = ((psi_target - q.psi_base) / p.Ts + p.R * q.i_base) / p.U_dc
        return min(1.0, max(-1.0, d))

    def bounds(self, q: Phase) -> dict:
        """T at psi_max (d = +1), at psi_min (d = -1) and at constant flux, planning instant."""
        return {
            "max": self.torque_next(q, self.flux_next(q, 1.0)),
            "min": self.torque_next(q, self.flux_next(q, -1.0)),
            "const": self.torque_next(q, q.psi_base),
        }

    @staticmethod
    def penalty(i: float, i_max: float) -> float:
        return PENALTY * (1.0 + i - i_max) if i > i_max else 0.0

    # --- speed loop and speed limit ----------------------------------------------------------

    def torque_reference(self, u: Inputs, integrator: float) -> tuple[float, float]:
        p = self.p
        if p.control_mode == 1:
            return min(p.T_max, max(0.0, u.T_ref_in)), integrator
        e = rad_per_s_to_rpm(u.omega_ref - u.omega)
        trial = integrator + p.Ki * p.Ts * e
        raw = p.Kp * e + trial
        if not ((raw > p.T_max and e > 0) or (raw < 0 and e < 0)):
            integrator = min(p.T_max, max(0.0, trial))
        return min(p.T_max, max(0.0, p.Kp * e + integrator)), integrator

    def speed_limit(self, q: Phase) -> float:
        S = self.md.half_pitch
        if q.psi <= 0.0:
            return OMEGA_LIM_UNBOUNDED
        if q.x >= S:
            return 0.0
        return min(OMEGA_LIM_UNBOUNDED, (self.p.U_dc + self.p.R * q.i) * (S - q.x) / q.psi)

    def speed_boundary(self, T_ref: float) -> float:
        """The operating point's limit: the outgoing phase at the commutation start
        x_c = theta_on + stroke carries T_ref alone."""
        md, p = self.md, self.p
        S, x_c = md.half_pitch, p.theta_on + md.stroke
        if T_ref <= 0.0:
            return OMEGA_LIM_UNBOUNDED
        if x_c >= S:
            return 0.0
        psi_c = lookup(md, "psi_xT", x_c, T_ref)
        if psi_c <= 0.0:
            return OMEGA_LIM_UNBOUNDED
        i_c = max(0.0, lookup(md, "i_xpsi", x_c, psi_c))
        return min(OMEGA_LIM_UNBOUNDED, (p.U_dc + p.R * i_c) * (S - x_c) / psi_c)

    # --- methods -----------------------------------------------------------------------------

    def ditc(self, ph, roles, T_ref, duty_prev) -> Decision:
        p = self.p
        T = sum(q.T_base for q in ph)
        inc, out, _ = roles
        duty = [-1.0, -1.0, -1.0]
        in_window = [p.theta_on <= q.x_base < p.theta_off for q in ph]
        if in_window[inc]:
            if T < T_ref - p.dT1:
                duty[inc] = 1.0
            elif T > T_ref + p.dT1:
                duty[inc] = 0.0
            else:
                duty[inc] = duty_prev[inc]
        if in_window[out]:
            if T < T_ref - p.dT2:
                duty[out] = 0.0
            elif T > T_ref:
                duty[out] = -1.0
            else:
                duty[out] = duty_prev[out]
        T_pred = [self.torque_next(q, self.flux_next(q, d)) for q, d in zip(ph, duty)]
        return Decision(duty, T_pred, DITC, -1)

    def fcs_mptc(self, ph, roles, T_ref, duty_prev) -> Decision:
        p = self.p
        inc, out, third = roles
        T3 = self.torque_next(ph[third], self.flux_next(ph[third], -1.0))
        candidates = []
        for s_in in (-1.0, 0.0, 1.0):
            for s_out in (-1.0, 0.0, 1.0):
                psi_in, psi_out = self.flux_next(ph[inc], s_in), self.flux_next(ph[out], s_out)
                i_in, i_out = self.current_next(ph[inc], psi_in), self.current_next(ph[out], psi_out)
                T_in, T_out = self.torque_next(ph[inc], psi_in), self.torque_next(ph[out], psi_out)
                J = (
                    (T_ref - (T_in + T_out + T3)) ** 2
                    + p.lambda_i * (i_in**2 + i_out**2)
                    + p.lambda_sw * (abs(s_in - duty_prev[inc]) + abs(s_out - duty_prev[out]))
                    + self.penalty(i_in, p.i_max)
                    + self.penalty(i_out, p.i_max)
                )
                candidates.append((J, s_in, s_out, T_in, T_out))
        J, s_in, s_out, T_in, T_out = min(candidates, key=lambda c: c[0])  # first minimum
        duty, T_phase = [-1.0] * 3, [0.0] * 3
        duty[inc], duty[out] = s_in, s_out
        T_phase[inc], T_phase[out], T_phase[third] = T_in, T_out, T3
        return Decision(duty, T_phase, FCS_MPTC, -1)

    def _allocated(self, ph, roles, T_in, T_out, strategy, index, demagnetise=False) -> Decision:
        inc, out, third = roles
        duty, T_phase = [-1.0] * 3, [0.0] * 3
        duty[inc] = self.duty_for(ph[inc], self.flux_target(ph[inc], T_in))
        duty[out] = -1.0 if demagnetise else self.duty_for(ph[out], self.flux_target(ph[out], T_out))
        T_phase[inc], T_phase[out] = T_in, T_out
        return Decision(duty, T_phase, strategy, index)

    def commutating(self, ph, roles) -> bool:
        q = ph[roles[1]]
        return q.psi_base > 0.0 and self.motoring_next(q)

    def single_phase(self, ph, roles, T_ref, strategy) -> Decision:
        T_out = self.bounds(ph[roles[1]])["min"]
        return self._allocated(ph, roles, T_ref - T_out, T_out, strategy, -1, demagnetise=True)

    @staticmethod
    def pwm_ditc_allocation(T_ref: float, b_in: dict, b_out: dict) -> tuple[float, float]:
        """Section 3.2: incoming phase first, outgoing tracks the rest."""
        if T_ref - b_in["max"] >= b_out["min"]:
            T_in = min(b_in["max"], T_ref)
            return T_in, T_ref - T_in
        return T_ref - b_out["min"], b_out["min"]

    def pwm_ditc(self, ph, roles, T_ref, strategy=PWM_DITC) -> Decision:
        if not self.commutating(ph, roles):
            return self.single_phase(ph, roles, T_ref, strategy)
        T_in, T_out = self.pwm_ditc_allocation(T_ref, self.bounds(ph[roles[0]]), self.bounds(ph[roles[1]]))
        return self._allocated(ph, roles, T_in, T_out, strategy, -1)

    def dptc_candidates(self, T_ref: float, b_in: dict, b_out: dict, n: int) -> list[tuple[float, float]]:
        """The allocation set (18)-(24): n + 1 pairs (T_in, T_out), slow end first."""
        if self.p.alloc_set == 1:
            return self.dptc_candidates_symmetric(T_ref, b_in, b_out, n)
        lam = T_ref - (b_in["const"] + b_out["const"])
        if lam >= 0.0:
            top = min(b_in["max"], T_ref - b_out["min"])  # (19)
            reach = top - b_in["const"]  # (20)
            slow = min(lam, reach)
            T_in = [b_in["const"] + slow + (reach - slow) * j / n for j in range(n + 1)]
            return [(t, T_ref - t) for t in T_in]  # (21)
        bottom = max(b_out["min"], T_ref - b_in["max"])  # (22)
        reach = bottom - b_out["const"]  # (23), <= 0
        slow = max(lam, reach)
        T_out = [b_out["const"] + slow + (reach - slow) * j / n for j in range(n + 1)]
        return [(T_ref - t, t) for t in T_out]  # (24)

    @staticmethod
    def dptc_candidates_symmetric(T_ref: float, b_in: dict, b_out: dict, n: int) -> list[tuple[float, float]]:
        """The symmetric reading: the phase that moves first (incoming for lambda >= 0, outgoing
        otherwise) steps by j/n of its maximum change from its constant-flux torque; the other
        phase takes the rest, kept within its own reachable range."""
        lam = T_ref - (b_in["const"] + b_out["const"])
        if lam >= 0.0:
            top = min(b_in["max"], T_ref - b_out["min"])  # (19)
            reach = top - b_in["const"]  # (20)
            lo = T_ref - b_out["max"]  # the outgoing phase cannot rise above its max
            T_in = [b_in["const"] + reach * j / n for j in range(n + 1)]
            T_in = [top if lo > top else min(top, max(lo, t)) for t in T_in]
            return [(t, T_ref - t) for t in T_in]
        bottom = max(b_out["min"], T_ref - b_in["max"])  # (22)
        reach = bottom - b_out["const"]  # (23)
        hi = T_ref - b_in["min"]  # the incoming phase cannot fall below its min
        T_out = [b_out["const"] + reach * j / n for j in range(n + 1)]
        T_out = [bottom if bottom > hi else max(bottom, min(hi, t)) for t in T_out]
        return [(T_ref - t, t) for t in T_out]

    def dptc_cost(self, ph, roles, T_in: float, T_out: float) -> float:
        q_in, q_out = ph[roles[0]], ph[roles[1]]
        i_in = self.current_next(q_in, self.flux_target(q_in, T_in))
        i_out = self.current_next(q_out, self.flux_target(q_out, T_out))
        return i_in**2 + i_out**2 + self.penalty(i_in, self.p.i_max) + self.penalty(i_out, self.p.i_max)

    def dptc(self, ph, roles, T_ref, fallback: bool, omega: float, omega_lim: float) -> tuple[Decision, bool]:
        p = self.p
        if p.speed_limit == 0:
            fallback = False
        elif fallback:
            fallback = not (omega < p.speed_hysteresis * omega_lim)
        else:
            fallback = omega > omega_lim
        if fallback:
            return self.pwm_ditc(ph, roles, T_ref, PWM_DITC), True
        if not self.commutating(ph, roles):
            return self.single_phase(ph, roles, T_ref, DPTC), False
        cands = self.dptc_candidates(T_ref, self.bounds(ph[roles[0]]), self.bounds(ph[roles[1]]), p.n_alloc)
        costs = [self.dptc_cost(ph, roles, a, b) for a, b in cands]
        j = min(range(len(costs)), key=lambda k: costs[k])  # first minimum
        return self._allocated(ph, roles, cands[j][0], cands[j][1], DPTC, j), False

    # --- one period ----------------------------------------------------------------------------

    def step(self, u: Inputs, memory: Memory) -> Decision:
        T_ref, integrator = self.torque_reference(u, memory.integrator)
        ph = self.phases(u, memory.duty_prev)
        roles = self.roles(ph)
        omega_lim = self.speed_boundary(T_ref) if self.p.speed_limit == 2 else self.speed_limit(ph[roles[1]])
        fallback = memory.fallback
        if self.p.method == DITC:
            d = self.ditc(ph, roles, T_ref, memory.duty_prev)
        elif self.p.method == FCS_MPTC:
            d = self.fcs_mptc(ph, roles, T_ref, memory.duty_prev)
        elif self.p.method == PWM_DITC:
            d = self.pwm_ditc(ph, roles, T_ref)
        else:
            d, fallback = self.dptc(ph, roles, T_ref, fallback, u.omega, omega_lim)
        d.T_ref, d.T_est, d.omega_lim = T_ref, sum(q.T for q in ph), omega_lim
        d.memory = replace(memory, integrator=integrator, duty_prev=tuple(d.duty), fallback=fallback)
        return d


# ------------------------------------------------------------------------------------------------
# The FMU side of the comparison (kept apart from the oracle above, which never calls the FMU).

CONTROLLER_OUTPUTS = (
    "duty[1]",
    "duty[2]",
    "duty[3]",
    "T_ref",
    "T_ref_phase[1]",
    "T_ref_phase[2]",
    "T_ref_phase[3]",
    "T_est",
    "omega_lim",
)


CONTROLLER_INPUTS = ("i[1]", "i[2]", "i[3]", "theta", "omega", "omega_ref", "T_ref_in")


class FmuController:
    """One DPTCController instance re-initialised per trial (fmi2Reset), so a trial can start from
    any controller memory: the previous duties through `duty_0`, the PI integrator through `T_ref_0`.
    A context manager: the instance is freed at the end of the `with` block, also on a failure."""

    def __init__(self, path, instance_name: str = "controller"):
        from srm_cosim.fmi.fmu import Fmu

        self.fmu = Fmu(path, instance_name, logging_on=True)
        self.started = False

    def __enter__(self) -> FmuController:
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    def start(self, params: Params, duty_0=(0.0, 0.0, 0.0)) -> None:
        if self.started:
            self.fmu.reset()
        self.fmu.initialize(
            {**params.fmu_parameters(), "duty_0[1]": duty_0[0], "duty_0[2]": duty_0[1], "duty_0[3]": duty_0[2]}
        )
        self.started, self.Ts = True, params.Ts

    def period(self, u: Inputs) -> dict:
        self.fmu.set_reals(CONTROLLER_INPUTS, [*u.i, u.theta, u.omega, u.omega_ref, u.T_ref_in])
        self.fmu.do_step(self.Ts)  # on the grid k*Ts from the start of the trial
        values = dict(zip(CONTROLLER_OUTPUTS, self.fmu.get_reals(CONTROLLER_OUTPUTS)))
        values["strategy"], values["alloc_index"] = self.fmu.get_integers(["strategy", "alloc_index"])
        return values

    def close(self) -> None:
        self.fmu.close()
