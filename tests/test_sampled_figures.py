"""Figures of merit from the values at the communication points (metrics.figures_of_merit on a plant
without the step statistics) on synthetic signals with known figures, and the drive figures drawn
from every subset of the signals, with no warning (the FMU-level tests: test_foreign_plant.py)."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from srm_cosim.drive.metrics import figures_of_merit, rotor_angle, time_span
from srm_cosim.report.drive import overview_figure, steady_figure

PERIOD = math.pi / 4  # 45 deg, the 12/8 machine's electrical period
H = 1e-4
OMEGA = 2 * math.pi * 400 / 60
T0, A = 5.0, 0.2  # torque T0 + A sin(8 theta): K_pk 2A/T0, K_rms A/sqrt(2)/T0


def signals(*leave_out: str) -> dict[str, np.ndarray]:
    time = np.arange(0, 0.3 + H / 2, H)
    theta = OMEGA * time
    currents = {f"i[{p}]": 5.0 * np.clip(np.sin(8 * theta - (p - 1) * 2 * math.pi / 3), 0, None) for p in (1, 2, 3)}
    out = {"time": time, "theta": theta, "omega": np.full_like(time, OMEGA), "T_e": T0 + A * np.sin(8 * theta)}
    out.update(currents)
    return {k: v for k, v in out.items() if k not in leave_out}


def test_sampled_figures_match_their_definitions():
    s = signals()
    f = figures_of_merit(s, PERIOD, omega_ref=OMEGA)
    assert f.sampled == ("T_avg", "K_pk", "K_rms", "I_cu") and f.absent == () and f.basis == "theta"
    assert f.T_avg == pytest.approx(T0, rel=1e-6)
    assert f.K_pk == pytest.approx(2 * A / T0 * 100, rel=1e-3)
    assert f.K_rms == pytest.approx(A / math.sqrt(2) / T0 * 100, rel=1e-3)
    # the three half-waves of 5 A, a third of a period apart: mean of sum i^2 = 3 * 25 / 4
    assert f.I_cu == pytest.approx(math.sqrt(3 * 25 / 4), rel=1e-3)
    assert f.speed_error == pytest.approx(0.0, abs=1e-9) and f.periods >= 4


@pytest.mark.parametrize(
    "leave_out, absent, basis",
    [
        (("T_e",), [("T_avg, K_pk, K_rms", ("T_e", "T_e_mean", "T_e_min", "T_e_max", "T_e_sq_mean"))], "theta"),
        (("i[2]",), [("I_cu, peak current", ("i[2]", "i_sq_mean"))], "theta"),
        (("theta",), [], "omega"),
        (("omega",), [("speed error", ("omega",))], "theta"),
        (("theta", "omega"), [("speed error", ("omega",))], "time"),
    ],
)
def test_a_missing_signal_leaves_out_its_figures_only(leave_out, absent, basis):
    f = figures_of_merit(signals(*leave_out), PERIOD, omega_ref=OMEGA)
    assert list(f.absent) == absent and f.basis == basis
    whole = figures_of_merit(signals(), PERIOD, omega_ref=OMEGA)
    for name in ("T_avg", "K_pk", "K_rms", "I_cu", "speed_error"):
        value, expected = getattr(f, name), getattr(whole, name)
        if any(name.replace("_error", " error") in what for what, _ in absent):
            assert math.isnan(value), name
        elif basis == "time":  # another window: the last 70 % of the run, not whole periods
            assert value == pytest.approx(expected, rel=0.02, abs=0.05), name
        else:  # the integral of omega may put a boundary one step off theta's (rounding)
            assert value == pytest.approx(expected, rel=1e-9 if basis == "theta" else 1e-3, abs=1e-9), name


def test_the_angle_without_theta_is_the_integral_of_omega():
    s = signals()
    angle, basis = rotor_angle(signals("theta"))
    assert basis == "omega" and angle is not None
    assert np.allclose(angle, s["theta"] - s["theta"][0], atol=1e-12)
    assert rotor_angle(signals("theta", "omega")) == (None, "time")
    w = time_span(s["time"], 0.1, 0.2)
    assert s["time"][w.start - 1] == pytest.approx(0.1) and s["time"][w.stop - 1] == pytest.approx(0.2)


@pytest.mark.parametrize("leave_out", [(), ("T_e",), ("i[1]", "i[2]", "i[3]"), ("theta",), ("omega",), ("time_only",)])
def test_the_drive_figures_draw_any_subset_without_a_warning(leave_out):
    s = signals(*leave_out)
    if leave_out == ("time_only",):
        s = {"time": s["time"]}
    controller = {"time": s["time"], "T_ref": np.full_like(s["time"], T0)}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for figure in (
            overview_figure(s, controller, title="t"),
            overview_figure(s, None, title="t"),
            steady_figure(s, controller, title="t", window=slice(100, 400)),
            steady_figure(s, None, title="t", window=slice(None)),
        ):
            figure.canvas.draw()
