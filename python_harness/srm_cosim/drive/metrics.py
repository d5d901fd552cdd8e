"""Figures of merit of a torque-controlled SRM drive (torque-control.md, the paper's (32)-(34)),
computed from the plant's exact per-step statistics over whole electrical periods (of `period`
rad mech, the machine's rotor pole pitch: geometry.Geometry.electrical_period)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from srm_cosim.errors import UserError
from srm_cosim.machine.speed import rad_per_s_to_rpm


@dataclass(frozen=True)
class Figures:
    T_avg: float  # N.m, mean electromagnetic torque
    K_pk: float  # %, (T_max - T_min) / T_avg
    K_rms: float  # %, RMS of T_e - T_avg over T_avg
    I_cu: float  # A, sqrt(mean(sum i^2)): copper loss = R * I_cu^2
    i_peak: float  # A, largest phase current sample
    speed_error: float  # rpm, mean(omega - omega_ref)
    periods: int  # whole electrical periods in the window
    window: float  # s


# the plant outputs figures_of_merit reads
FIGURE_SIGNALS = (
    "theta",
    "omega",
    "T_e_mean",
    "T_e_min",
    "T_e_max",
    "T_e_sq_mean",
    "i_sq_mean",
    "i[1]",
    "i[2]",
    "i[3]",
)


def steady_window(theta: np.ndarray, period: float, settle_fraction: float = 0.3, min_periods: int = 4) -> slice:
    """Steps [a, b) covering whole electrical periods after the first settle_fraction of the run.

    theta holds the rotor angle at the END of each step; a step belongs to the window when it
    starts at or after the first period boundary and ends at or before the last one."""
    if len(theta) < 2:
        raise UserError("need at least two steps to find a window")
    start_angle = theta[0] + settle_fraction * (theta[-1] - theta[0])
    first = math.ceil(start_angle / period) * period
    n_periods = math.floor((theta[-1] - first) / period)
    if n_periods < min_periods:
        raise UserError(
            f"the run covers {max(n_periods, 0)} whole electrical periods after settling; {min_periods} are needed "
            "(run longer)"
        )
    return _periods(theta, first, n_periods, period)


def time_window(
    time: np.ndarray, theta: np.ndarray, period: float, t0: float, t1: float, min_periods: int = 4
) -> slice:
    """Steps [a, b) covering the whole electrical periods inside [t0, t1] s: the same rule as
    steady_window, with the span given in time instead of after the first part of the run.

    time and theta: per recorded point (theta at the END of each step, as in steady_window)."""
    time, theta = np.asarray(time), np.asarray(theta)
    tolerance = 1e-9 * max(1.0, abs(t1))  # t0 + k*h is exact, a user's 0.3 may not be
    inside = np.flatnonzero((time >= t0 - tolerance) & (time <= t1 + tolerance))
    if len(inside) < 2:
        raise UserError(f"no two recorded points inside [{t0:g}, {t1:g}] s")
    start_angle, end_angle = theta[inside[0]], theta[inside[-1]]
    first = math.ceil(start_angle / period) * period
    n_periods = math.floor((end_angle - first) / period)
    if n_periods < min_periods:
        raise UserError(
            f"[{t0:g}, {t1:g}] s holds {max(n_periods, 0)} whole electrical periods; {min_periods} are needed"
        )
    return _periods(theta, first, n_periods, period)


def _periods(theta: np.ndarray, first: float, n_periods: int, period: float) -> slice:
    """The steps from the period boundary at angle `first` to the one n_periods later."""
    last = first + n_periods * period
    theta_start = np.concatenate([[theta[0] - (theta[1] - theta[0])], theta[:-1]])
    a = int(np.searchsorted(theta_start, first - 1e-12, side="left"))
    b = int(np.searchsorted(theta, last + 1e-12, side="right"))
    return slice(a, b)


def figures_of_merit(
    signals: dict[str, np.ndarray],
    period: float,
    *,
    omega_ref: float | None = None,
    settle_fraction: float = 0.3,
    min_periods: int = 4,
    window: slice | None = None,
) -> Figures:
    """signals: per-step arrays FIGURE_SIGNALS (the plant's outputs) and 'time'.

    window: the steps to take (time_window); by default steady_window's."""
    w = (
        window
        if window is not None
        else steady_window(np.asarray(signals["theta"]), period, settle_fraction, min_periods)
    )
    T_mean = np.asarray(signals["T_e_mean"])[w]
    T_avg = float(T_mean.mean())
    if abs(T_avg) < 1e-9:
        raise UserError("the mean torque is zero: ripple figures are undefined")
    T_max = float(np.max(np.asarray(signals["T_e_max"])[w]))
    T_min = float(np.min(np.asarray(signals["T_e_min"])[w]))
    T_sq = float(np.mean(np.asarray(signals["T_e_sq_mean"])[w]))
    variance = max(T_sq - T_avg**2, 0.0)
    currents = np.stack([np.asarray(signals[f"i[{p}]"])[w] for p in (1, 2, 3)])
    omega = np.asarray(signals["omega"])[w]
    time = np.asarray(signals["time"])
    speed_error = rad_per_s_to_rpm(float(omega.mean() - omega_ref)) if omega_ref is not None else float("nan")
    theta = np.asarray(signals["theta"])
    periods = int(round((theta[w.stop - 1] - theta[max(w.start - 1, 0)]) / period))
    return Figures(
        T_avg=T_avg,
        K_pk=(T_max - T_min) / abs(T_avg) * 100.0,
        K_rms=math.sqrt(variance) / abs(T_avg) * 100.0,
        I_cu=math.sqrt(float(np.mean(np.asarray(signals["i_sq_mean"])[w]))),
        i_peak=float(currents.max()),
        speed_error=speed_error,
        periods=periods,
        window=float(time[w.stop - 1] - time[max(w.start - 1, 0)]),
    )


def switching_frequency(duty: np.ndarray, h: float) -> float:
    """Mean switching frequency per phase [Hz] of a discrete (-1/0/1) duty sequence: each change
    of converter state counts as one switching event."""
    duty = np.asarray(duty)
    changes = np.count_nonzero(np.diff(duty, axis=0), axis=0)
    return float(np.mean(changes) / (h * (len(duty) - 1)))
