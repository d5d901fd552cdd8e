"""Independent reference solver of the SRM plant equations (machine-model.md) for the tests.

Same equations and tables as the plant FMU, different integrator: scipy solve_ivp (DOP853 by
default) on every interval between switching edges, with the zero-flux clamp located as a
terminal event.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp

from srm_cosim.machine.data import MachineData

PHASES = 3
# State vector layout: fluxes, mechanics, then running integrals.
THETA, OMEGA, E_IN, E_CU, E_MECH, INT_TORQUE, INT_I2 = range(PHASES, PHASES + 7)
N_STATES = PHASES + 7


class _Table:
    """Scalar bilinear lookups with the semantics of srm_cosim.machine.data.lookup."""

    def __init__(self, x_axis: np.ndarray, y_axis: np.ndarray, *tables: np.ndarray) -> None:
        self.x = x_axis.tolist()
        self.y = y_axis.tolist()
        self.tables = [t.tolist() for t in tables]

    @staticmethod
    def _cell(axis: list[float], value: float) -> tuple[int, float]:
        k = min(max(bisect_right(axis, value) - 1, 0), len(axis) - 2)
        return k, (value - axis[k]) / (axis[k + 1] - axis[k])

    def __call__(self, x: float, y: float) -> list[float]:
        """Values of every table at (x clamped to the x range, y extended linearly)."""
        x = min(max(x, self.x[0]), self.x[-1])
        ix, fx = self._cell(self.x, x)
        iy, fy = self._cell(self.y, y)
        values = []
        for t in self.tables:
            low = t[ix][iy] + fy * (t[ix][iy + 1] - t[ix][iy])
            high = t[ix + 1][iy] + fy * (t[ix + 1][iy + 1] - t[ix + 1][iy])
            values.append(low + fx * (high - low))
        return values


def switching_pieces(
    duty: np.ndarray, Ts: float, U_dc: float, pwm: str
) -> list[tuple[float, float, tuple[float, ...]]]:
    """The intervals of one control period with constant phase voltages.

    Returns:
        [(start, end, voltages)] with times relative to the period start
    """
    if pwm == "average":
        return [(0.0, Ts, tuple(float(d) * U_dc for d in duty))]
    if pwm != "carrier":
        raise ValueError(f"pwm must be 'carrier' or 'average', got {pwm!r}")
    edges = {0.0, Ts}
    for d in duty:
        if 0.0 < abs(d) < 1.0:
            edges.update((0.5 * (1.0 - abs(d)) * Ts, 0.5 * (1.0 + abs(d)) * Ts))
    times = [0.0]
    for edge in sorted(edges):  # merge edges within round-off (duty ~0 or ~1, equal duties)
        if edge - times[-1] > 1e-12 * Ts:
            times.append(edge)
    times[-1] = Ts
    pieces = []
    for start, end in zip(times[:-1], times[1:]):
        middle = 0.5 * (start + end)
        # centre-aligned: mode sign(d) for the middle |d|*Ts of the period, freewheel otherwise
        voltages = tuple(math.copysign(U_dc, d) if abs(middle - 0.5 * Ts) < 0.5 * abs(d) * Ts else 0.0 for d in duty)
        pieces.append((start, end, voltages))
    return pieces


class _Plant:
    """Right-hand side and bookkeeping of the plant for one machine and parameter set."""

    def __init__(self, md: MachineData, R: float, J: float, B: float, T_load: float, free_speed: bool) -> None:
        if md.phases != PHASES:
            raise ValueError(f"the reference plant has {PHASES} phases, the data {md.phases}")
        self.flux_tables = _Table(md.x, md.psi, md.i_xpsi, md.T_xpsi, md.Wf_xpsi)
        self.half_pitch = md.half_pitch
        self.stroke = md.stroke
        self.R, self.J, self.B, self.T_load = R, J, B, T_load
        self.free_speed = free_speed

    def phase_position(self, theta: float, p: int) -> tuple[float, float]:
        """Folded position of phase p (0-based) and its torque sign."""
        x = (theta - p * self.stroke) % (2.0 * self.half_pitch)
        if x > self.half_pitch:
            return 2.0 * self.half_pitch - x, -1.0
        return x, 1.0

    def phase_quantities(self, theta: float, flux: float, p: int) -> tuple[float, float, float]:
        """Current, torque (signed) and field energy of phase p."""
        x, sign = self.phase_position(theta, p)
        current, torque, field = self.flux_tables(x, flux)
        return current, sign * torque, field

    def rhs(self, voltages: tuple[float, ...], clamped: list[bool]) -> Callable:
        R, J, B, T_load, free = self.R, self.J, self.B, self.T_load, self.free_speed

        def derivative(t: float, y: np.ndarray) -> list[float]:
            theta, omega = y[THETA], y[OMEGA]
            dy = [0.0] * N_STATES
            torque = power = i2 = 0.0
            for p in range(PHASES):
                if clamped[p]:
                    continue  # psi = 0, i = 0, v = 0 until the next mode +1
                current, phase_torque, _ = self.phase_quantities(theta, y[p], p)
                dy[p] = voltages[p] - R * current
                torque += phase_torque
                power += voltages[p] * current
                i2 += current * current
            dy[THETA] = omega
            dy[OMEGA] = (torque - T_load - B * omega) / J if free else 0.0
            dy[E_IN], dy[E_CU], dy[E_MECH] = power, R * i2, torque * omega
            dy[INT_TORQUE], dy[INT_I2] = torque, i2
            return dy

        return derivative

    def sample(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """Phase currents, phase torques and total field energy at state y."""
        values = [self.phase_quantities(y[THETA], max(y[p], 0.0), p) for p in range(PHASES)]
        currents, torques, fields = (np.array(v) for v in zip(*values))
        return currents, torques, float(fields.sum())


def _zero_flux_event(p: int) -> Callable:
    def event(t: float, y: np.ndarray) -> float:
        return y[p]

    event.terminal = True
    event.direction = -1.0
    return event


def _integrate_piece(
    plant: _Plant,
    y: np.ndarray,
    t_start: float,
    t_end: float,
    voltages: tuple[float, ...],
    clamped: list[bool],
    solver: dict,
) -> np.ndarray:
    """Integrates over one constant-voltage piece, landing on every zero-flux event."""
    for p in range(PHASES):
        if voltages[p] > 0.0:
            clamped[p] = False
        elif y[p] <= 0.0:
            clamped[p], y[p] = True, 0.0
    t = t_start
    while t < t_end:
        watched = [p for p in range(PHASES) if not clamped[p] and voltages[p] <= 0.0]
        solution = solve_ivp(
            plant.rhs(voltages, clamped), (t, t_end), y, events=[_zero_flux_event(p) for p in watched], **solver
        )
        if solution.status < 0:
            raise RuntimeError(f"reference integration failed at t = {t:.9g}: {solution.message}")
        y, t = solution.y[:, -1].copy(), float(solution.t[-1])
        if solution.status == 1:
            for p, times in zip(watched, solution.t_events):
                if times.size:
                    clamped[p], y[p] = True, 0.0
        else:
            t = t_end
    return y


def simulate(
    md: MachineData,
    duties: np.ndarray,
    *,
    Ts: float = 1e-4,
    U_dc: float = 300.0,
    R: float = 0.9,
    J: float = 0.01,
    B: float = 0.005,
    theta0: float = 0.0,
    omega0: float = 0.0,
    speed_mode: str = "held",
    pwm: str = "carrier",
    max_step: float = 1e-6,
    T_load: float = 0.0,
    psi0: tuple[float, float, float] = (0.0, 0.0, 0.0),
    rtol: float = 1e-10,
    atol: float = 1e-13,
    method: str = "DOP853",
) -> dict[str, np.ndarray | float]:
    """Simulates the plant for len(duties) control periods of length Ts.

    Parameters:
        md: machine tables (i_xpsi, T_xpsi, Wf_xpsi are used)
        duties: (n_periods, 3) duty commands in [-1, 1], each held for one period
        speed_mode: "held" (omega = omega0 throughout) or "free" (J domega/dt = T_e - T_load - B omega)
        pwm: "carrier" (centre-aligned, modes +1/0/-1) or "average" (v = d U_dc)
        max_step, rtol, atol, method: passed to scipy solve_ivp within every piece
    Returns:
        arrays sampled at the period ends t_k = (k+1) Ts: t, theta, omega, psi (n,3), i (n,3),
        T_phase (n,3), T_e, E_in, E_cu, E_mech, W_f; per-period means T_e_mean and i2_mean
        (of sum i_p^2); and W_f_initial (float)
    """
    duties = np.asarray(duties, dtype=float)
    if duties.ndim != 2 or duties.shape[1] != PHASES or np.any(np.abs(duties) > 1.0):
        raise ValueError("duties must be an (n_periods, 3) array with values in [-1, 1]")
    if speed_mode not in ("held", "free"):
        raise ValueError(f"speed_mode must be 'held' or 'free', got {speed_mode!r}")
    plant = _Plant(md, R, J, B, T_load, free_speed=speed_mode == "free")
    solver = dict(method=method, rtol=rtol, atol=atol, max_step=max_step)
    y = np.zeros(N_STATES)
    y[:PHASES], y[THETA], y[OMEGA] = psi0, theta0, omega0
    clamped = [psi <= 0.0 for psi in psi0]
    W_f_initial = plant.sample(y)[2]
    names = ("t", "theta", "omega", "T_e", "E_in", "E_cu", "E_mech", "W_f", "T_e_mean", "i2_mean")
    out: dict[str, list] = {n: [] for n in names + ("psi", "i", "T_phase")}
    for k, duty in enumerate(duties):
        t0 = k * Ts
        y_start = y.copy()
        for start, end, voltages in switching_pieces(duty, Ts, U_dc, pwm):
            y = _integrate_piece(plant, y, t0 + start, t0 + end, voltages, clamped, solver)
        currents, torques, field = plant.sample(y)
        for name, value in (
            ("t", t0 + Ts),
            ("theta", y[THETA]),
            ("omega", y[OMEGA]),
            ("T_e", torques.sum()),
            ("E_in", y[E_IN]),
            ("E_cu", y[E_CU]),
            ("E_mech", y[E_MECH]),
            ("W_f", field),
            ("T_e_mean", (y[INT_TORQUE] - y_start[INT_TORQUE]) / Ts),
            ("i2_mean", (y[INT_I2] - y_start[INT_I2]) / Ts),
            ("psi", y[:PHASES].copy()),
            ("i", currents),
            ("T_phase", torques),
        ):
            out[name].append(value)
    result: dict[str, np.ndarray | float] = {n: np.array(v) for n, v in out.items()}
    result["W_f_initial"] = W_f_initial
    return result
