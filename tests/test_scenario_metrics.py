"""Scenario profiles and the figures of merit against known answers."""
from __future__ import annotations

import math

import numpy as np
import pytest

from srm_cosim.metrics import ELECTRICAL_PERIOD, figures_of_merit, steady_window, switching_frequency
from srm_cosim.scenario import Profile, ProfileError


def test_profiles_constant_steps_and_csv(tmp_path):
    assert Profile.parse("400", "--speed").sample(np.array([0.0, 1.0])).tolist() == [400.0, 400.0]
    steps = Profile.parse("0:200,0.1:400", "--speed")
    assert steps.sample(np.array([0.0, 0.0999, 0.1, 0.5])).tolist() == [200.0, 200.0, 400.0, 400.0]
    csv = tmp_path / "speed.csv"
    csv.write_text("time,speed\n0,0\n0.1,500\n")
    ramp = Profile.parse(str(csv), "--speed")
    assert ramp.sample(np.array([0.05, 0.2])).tolist() == [250.0, 500.0]
    csv.write_text("time,speed\n0,0\n0.1,fast\n")
    with pytest.raises(ProfileError, match=r"speed.csv:3: expected <time>,<value>"):
        Profile.parse(str(csv), "--speed")
    with pytest.raises(ProfileError, match="neither a number"):
        Profile.parse(str(tmp_path / "nope.csv"), "--load")


def synthetic(n_periods: float = 10.0, steps_per_period: int = 400, T0: float = 5.0, A: float = 0.5):
    """A rotor at constant speed with T_e = T0 + A sin(8 theta): exact step statistics."""
    n = int(n_periods * steps_per_period)
    dtheta = ELECTRICAL_PERIOD / steps_per_period
    theta_end = dtheta * np.arange(1, n + 1)
    a, b = theta_end - dtheta, theta_end
    k = 2 * math.pi / ELECTRICAL_PERIOD
    mean = T0 + A * (np.cos(k * a) - np.cos(k * b)) / (k * dtheta)
    # exact mean of (T0 + A sin)^2 over the step
    sin2 = 0.5 - (np.sin(2 * k * b) - np.sin(2 * k * a)) / (4 * k * dtheta)
    sq = T0 ** 2 + 2 * T0 * (mean - T0) + A ** 2 * sin2
    grid = np.linspace(a, b, 50)
    T = T0 + A * np.sin(k * grid)
    current = np.full(n, 3.0)
    return {"time": theta_end / 40.0, "theta": theta_end, "omega": np.full(n, 40.0), "T_e_mean": mean,
            "T_e_min": T.min(axis=0), "T_e_max": T.max(axis=0), "T_e_sq_mean": sq,
            "i_sq_mean": np.full(n, 3 * 9.0), "i[1]": current, "i[2]": current * 0, "i[3]": current * 0}


def test_figures_of_merit_of_a_known_sinusoidal_torque():
    f = figures_of_merit(synthetic(n_periods=10.5), omega_ref=40.0)   # window: periods 4..10
    assert f.T_avg == pytest.approx(5.0, abs=1e-12)
    assert f.K_pk == pytest.approx(2 * 0.5 / 5.0 * 100, rel=1e-4)
    assert f.K_rms == pytest.approx(0.5 / math.sqrt(2) / 5.0 * 100, rel=1e-9)
    assert f.I_cu == pytest.approx(math.sqrt(27.0))
    assert f.speed_error == pytest.approx(0.0, abs=1e-12)
    assert f.periods == 6 and f.i_peak == 3.0


def test_window_covers_whole_periods_and_refuses_short_runs():
    sig = synthetic()
    w = steady_window(sig["theta"])
    span = sig["theta"][w.stop - 1] - (sig["theta"][w.start] - ELECTRICAL_PERIOD / 400)
    assert span / ELECTRICAL_PERIOD == pytest.approx(round(span / ELECTRICAL_PERIOD), abs=1e-9)
    with pytest.raises(ValueError, match="whole electrical periods"):
        figures_of_merit(synthetic(n_periods=4.0))


def test_switching_frequency_counts_state_changes():
    duty = np.array([[1, 0, -1], [0, 0, -1], [1, 0, -1], [1, 0, -1], [0, 1, -1]], dtype=float)
    # phase 1: 3 changes, phase 2: 1, phase 3: 0, over 4 steps of 1e-4 s
    assert switching_frequency(duty, 1e-4) == pytest.approx((3 + 1 + 0) / 3 / 4e-4)
