"""The static copper-loss bounds of the paper study: offline optimisations over the torque sharing
on the plant's own machine tables, with no simulation; and the demagnetisation angle that makes
the commutation voltage-limited.

- `copper_bound`: the least I_cu of any sharing that makes exactly T at every angle;
- `copper_bound_mean_torque`: the least I_cu of any sharing whose torque only averages T."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from srm_cosim.drive.operating_point import LOAD
from srm_cosim.fmi.fmu import unpacked
from srm_cosim.machine.data import MachineData, load, lookup
from srm_cosim.machine.speed import rpm_to_rad_per_s
from srm_cosim.paper.study import DEG, StudyConfig

FRICTION = 0.005  # the plant's default B: the speed loop's T_avg is LOAD + B*omega


def operating_torque(speed_rpm: float, load: float = LOAD) -> float:
    return load + FRICTION * rpm_to_rad_per_s(speed_rpm)


def plant_machine_data(config: StudyConfig) -> MachineData:
    if config.plant_machine is not None:
        return load(config.plant_machine)
    return load(Path(unpacked(config.plant)) / "resources" / "machine_data.txt")


def _phase_curves(md: MachineData, x: float) -> tuple[np.ndarray, np.ndarray]:
    """(T, i) along the flux axis at a motoring position x, as the plant computes them
    (bilinear on its T(x, psi) and i(x, psi) tables): linear between flux nodes, so sampling on
    the nodes plus a fine grid is exact."""
    psi_axis = md.axis("psi")
    psi = np.union1d(psi_axis, np.linspace(psi_axis[0], psi_axis[-1], 4000))
    T = np.asarray(lookup(md, "T_xpsi", x, psi))
    i = np.maximum(np.asarray(lookup(md, "i_xpsi", x, psi)), 0.0)
    # keep the rising part (T increases with flux in the motoring half)
    keep = np.concatenate([[True], np.diff(np.maximum.accumulate(T)) > 0])
    return T[keep], i[keep]


def _current_for_torque(curves: tuple[np.ndarray, np.ndarray], T: np.ndarray, i_max: float) -> np.ndarray:
    T_axis, i_axis = curves
    i = np.interp(T, T_axis, i_axis, left=0.0, right=np.inf)
    return np.where((i > i_max) | (T > T_axis[-1]), np.inf, i)


def min_copper_at(md: MachineData, theta: float, T: float, i_max: float = 10.0) -> tuple[float, list[float]]:
    """min sum i_p^2 over the torque sharings of the motoring phases with sum T_p = T, at one
    rotor angle (a phase in its generating half carries nothing: it could only subtract)."""
    S, stroke = md.half_pitch, md.stroke
    xs = [((theta - p * stroke) % (2 * S)) for p in range(md.phases)]
    motoring = [p for p, x in enumerate(xs) if 0.0 < x < S]
    shares = [0.0] * md.phases
    if not motoring:
        return math.inf, shares
    curves = {p: _phase_curves(md, xs[p]) for p in motoring}
    if len(motoring) == 1:
        p = motoring[0]
        i = float(_current_for_torque(curves[p], np.array([T]), i_max)[0])
        shares[p] = T
        return i * i, shares
    a, b = motoring[:2]

    def cost(s: float | np.ndarray) -> np.ndarray:
        s = np.asarray(s, dtype=float)
        ia = _current_for_torque(curves[a], s, i_max)
        ib = _current_for_torque(curves[b], T - s, i_max)
        return ia * ia + ib * ib

    grid = np.linspace(0.0, T, 401)
    k = int(np.argmin(cost(grid)))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
    res = minimize_scalar(lambda s: float(cost(s)), bounds=(lo, hi), method="bounded", options={"xatol": 1e-9})
    s_best = float(res.x) if res.fun <= cost(grid[k]) else float(grid[k])
    shares[a], shares[b] = s_best, T - s_best
    return float(cost(s_best)), shares


def copper_bound(md: MachineData, T: float, i_max: float = 10.0, n_theta: int = 240) -> dict[str, Any]:
    """The least I_cu = sqrt(mean sum i^2) any torque sharing can reach while making exactly T
    at every angle (static: no voltage limit, no ripple), over one stroke (the pattern repeats)."""
    thetas = (np.arange(n_theta) + 0.5) / n_theta * md.stroke
    results = [min_copper_at(md, float(t), T, i_max) for t in thetas]
    isq = np.array([r[0] for r in results])
    return {
        "T": T,
        "I_cu": float(math.sqrt(np.mean(isq))),
        "theta": thetas,
        "i_sq": isq,
        "shares": np.array([r[1] for r in results]),
    }


def copper_bound_mean_torque(md: MachineData, T: float, i_max: float = 10.0, n_theta: int = 240) -> dict[str, Any]:
    """The least I_cu of any sharing whose torque only AVERAGES T over the stroke (ripple
    allowed): min mean sum i^2 s.t. mean sum T_p = T. With a multiplier mu the problem separates
    by angle and phase, min (i^2 - mu*T_p) on each phase's curve; mu is found by brentq so that
    the mean torque is T. Any drive with mean torque T, whatever its ripple, is above it."""
    thetas = (np.arange(n_theta) + 0.5) / n_theta * md.stroke
    S = md.half_pitch
    curves: list[tuple[int, np.ndarray, np.ndarray]] = []
    for t in thetas:
        for p in range(md.phases):
            x = (float(t) - p * md.stroke) % (2 * S)
            if 0.0 < x < S:
                T_axis, i_axis = _phase_curves(md, x)
                ok = i_axis <= i_max
                curves.append((len(curves), T_axis[ok], i_axis[ok]))

    def choice(mu: float) -> tuple[float, float]:
        T_sum = isq = 0.0
        for _, T_axis, i_axis in curves:
            k = int(np.argmin(i_axis * i_axis - mu * T_axis))
            T_sum += T_axis[k]
            isq += i_axis[k] ** 2
        return T_sum / n_theta, isq / n_theta

    mu = brentq(lambda m: choice(m)[0] - T, 1e-6, 1e3, xtol=1e-12)
    T_mean, isq = choice(mu)
    return {"T": T, "I_cu": math.sqrt(isq), "mu": mu, "T_mean": T_mean}


def demagnetisation_angle(
    config: StudyConfig, speed: float, theta_on: float, U_dc: float = 300.0, R: float = 0.9
) -> dict:
    """Why the commutation is voltage-limited: the outgoing phase's flux at commutation start
    (carrying T alone at x_c = theta_on + stroke) and the rotor angle -U_dc takes to remove it at
    this speed, against the angle left to alignment."""
    md = plant_machine_data(config)
    x_c = theta_on + md.stroke
    T = operating_torque(speed, config.load)
    psi = float(lookup(md, "psi_xT", x_c, T))
    i = float(lookup(md, "i_xpsi", x_c, psi))
    omega = rpm_to_rad_per_s(speed)
    angle = omega * psi / (U_dc + R * i)
    return {
        "speed_rpm": speed,
        "theta_on_deg": theta_on / DEG,
        "psi_c": psi,
        "i_c": i,
        "demag_deg": angle / DEG,
        "left_deg": (md.half_pitch - x_c) / DEG,
    }
