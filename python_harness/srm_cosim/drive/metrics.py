"""Figures of merit of a torque-controlled SRM drive (torque-control.md, the paper's (32)-(34)),
computed from the plant's exact per-step statistics over whole electrical periods (of `period`
rad mech, the machine's rotor pole pitch: geometry.Geometry.electrical_period).

A plant without those statistics (an FMU we did not write) gets every figure its recorded signals
allow, from the values at the communication points ("sampled"), and the names of what is missing
for the rest (docs/master.md, "Figures of merit")."""

from __future__ import annotations

import math
from collections.abc import Mapping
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
    periods: int  # whole electrical periods in the window (0: a time window, no rotor angle)
    window: float  # s
    sampled: tuple[str, ...] = ()  # the figures taken from the values at the communication points
    absent: tuple[tuple[str, tuple[str, ...]], ...] = ()  # figures missing (NaN), the signals they lack
    basis: str = "theta"  # the window's angle: "theta", "omega" (its integral) or "time" (no angle)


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
EXACT_TORQUE = ("T_e_mean", "T_e_min", "T_e_max", "T_e_sq_mean")  # the plant's per-step statistics
EXACT_SIGNALS = (*EXACT_TORQUE, "i_sq_mean")
PHASE_CURRENTS = ("i[1]", "i[2]", "i[3]")
NAN = float("nan")
SETTLE_FRACTION = 0.3  # the default window starts after this share of the run
Absent = list[tuple[str, tuple[str, ...]]]  # (the figures, the signals they lack)


def steady_window(
    theta: np.ndarray, period: float, settle_fraction: float = SETTLE_FRACTION, min_periods: int = 4
) -> slice:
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


def rotor_angle(signals: Mapping[str, np.ndarray]) -> tuple[np.ndarray | None, str]:
    """The rotor angle per recorded point and what it came from: "theta"; without it "omega", its
    trapezoidal integral over the recorded times (from 0: whole periods need only differences of
    angle); without either (None, "time")."""
    if "theta" in signals:
        return np.asarray(signals["theta"], dtype=float), "theta"
    if "omega" in signals and "time" in signals:
        omega, time = np.asarray(signals["omega"], dtype=float), np.asarray(signals["time"], dtype=float)
        return np.concatenate([[0.0], np.cumsum(0.5 * (omega[1:] + omega[:-1]) * np.diff(time))]), "omega"
    return None, "time"


def time_span(time: np.ndarray, t0: float, t1: float) -> slice:
    """With no rotor angle: the steps inside [t0, t1] s (a step ends at its recorded point and
    starts at the one before), whole electrical periods or not."""
    time = np.asarray(time)
    tolerance = 1e-9 * max(1.0, abs(t1))
    start = np.concatenate([[time[0] - (time[1] - time[0])], time[:-1]]) if len(time) > 1 else time
    rows = np.flatnonzero((start >= t0 - tolerance) & (time <= t1 + tolerance))
    if len(rows) < 2:
        raise UserError(f"no two recorded steps inside [{t0:g}, {t1:g}] s")
    return slice(int(rows[0]), int(rows[-1]) + 1)


def figures_of_merit(
    signals: Mapping[str, np.ndarray],
    period: float,
    *,
    omega_ref: float | None = None,
    settle_fraction: float = SETTLE_FRACTION,
    min_periods: int = 4,
    window: slice | None = None,
) -> Figures:
    """signals: per-step arrays of the plant's outputs and 'time': FIGURE_SIGNALS for the exact
    figures; else whatever it has (sampled figures, the rest NaN and named in `absent`).

    window: the steps to take (time_window); by default steady_window's over rotor_angle's angle,
    the steps after the first settle_fraction of the run without one."""
    angle, basis = rotor_angle(signals)
    time = np.asarray(signals["time"])
    if window is not None:
        w = window
    elif angle is not None:
        w = steady_window(angle, period, settle_fraction, min_periods)
    else:
        w = time_span(time, time[0] + settle_fraction * (time[-1] - time[0]), time[-1])
    (T_avg, K_pk, K_rms), torque_sampled, torque_absent = _torque_figures(signals, w)
    I_cu, i_peak, current_sampled, current_absent = _current_figures(signals, w)
    if "omega" in signals:
        omega = np.asarray(signals["omega"])[w]
        speed_error = rad_per_s_to_rpm(float(omega.mean() - omega_ref)) if omega_ref is not None else NAN
    else:
        speed_error = NAN
    absent = [*torque_absent, *current_absent, *([] if "omega" in signals else [("speed error", ("omega",))])]
    periods = int(round((angle[w.stop - 1] - angle[max(w.start - 1, 0)]) / period)) if angle is not None else 0
    return Figures(
        T_avg=T_avg,
        K_pk=K_pk,
        K_rms=K_rms,
        I_cu=I_cu,
        i_peak=i_peak,
        speed_error=speed_error,
        periods=periods,
        window=float(time[w.stop - 1] - time[max(w.start - 1, 0)]),
        sampled=(("T_avg", "K_pk", "K_rms") if torque_sampled else ()) + (("I_cu",) if current_sampled else ()),
        absent=tuple(absent),
        basis=basis,
    )


def _torque_figures(signals: Mapping[str, np.ndarray], w: slice) -> tuple[tuple[float, float, float], bool, Absent]:
    """(T_avg, K_pk, K_rms) from the exact step statistics, else from the sampled T_e; whether
    sampled; why absent."""
    if all(name in signals for name in EXACT_TORQUE):
        T_mean = np.asarray(signals["T_e_mean"])[w]
        T_avg = _nonzero_mean(T_mean)
        T_max = float(np.max(np.asarray(signals["T_e_max"])[w]))
        T_min = float(np.min(np.asarray(signals["T_e_min"])[w]))
        T_sq = float(np.mean(np.asarray(signals["T_e_sq_mean"])[w]))
        variance = max(T_sq - T_avg**2, 0.0)
        return (T_avg, (T_max - T_min) / abs(T_avg) * 100.0, math.sqrt(variance) / abs(T_avg) * 100.0), False, []
    if "T_e" in signals:
        T = np.asarray(signals["T_e"], dtype=float)[w]
        T_avg = _nonzero_mean(T)
        K_pk = float(T.max() - T.min()) / abs(T_avg) * 100.0
        return (T_avg, K_pk, math.sqrt(float(np.mean((T - T_avg) ** 2))) / abs(T_avg) * 100.0), True, []
    lacking = ("T_e", *(name for name in EXACT_TORQUE if name not in signals))
    return (NAN, NAN, NAN), False, [("T_avg, K_pk, K_rms", lacking)]


def _nonzero_mean(torque: np.ndarray) -> float:
    T_avg = float(torque.mean())
    if abs(T_avg) < 1e-9:
        raise UserError("the mean torque is zero: ripple figures are undefined")
    return T_avg


def _current_figures(signals: Mapping[str, np.ndarray], w: slice) -> tuple[float, float, bool, Absent]:
    """I_cu (exact from i_sq_mean, else from the sampled phase currents) and the peak current;
    whether I_cu is sampled; why absent."""
    missing = [name for name in PHASE_CURRENTS if name not in signals]
    currents = None if missing else np.stack([np.asarray(signals[name], dtype=float)[w] for name in PHASE_CURRENTS])
    i_peak = float(currents.max()) if currents is not None else NAN
    if "i_sq_mean" in signals:
        I_cu = math.sqrt(float(np.mean(np.asarray(signals["i_sq_mean"])[w])))
        return I_cu, i_peak, False, [("peak current", tuple(missing))] if missing else []
    if currents is not None:
        return math.sqrt(float(np.mean(np.sum(currents**2, axis=0)))), i_peak, True, []
    return NAN, NAN, False, [("I_cu, peak current", (*missing, "i_sq_mean"))]


def switching_frequency(duty: np.ndarray, h: float) -> float:
    """Mean switching frequency per phase [Hz] of a discrete (-1/0/1) duty sequence: each change
    of converter state counts as one switching event."""
    duty = np.asarray(duty)
    changes = np.count_nonzero(np.diff(duty, axis=0), axis=0)
    return float(np.mean(changes) / (h * (len(duty) - 1)))
