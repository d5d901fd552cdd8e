"""Scenario profiles, the machine geometry and the figures of merit against known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from srm_cosim.drive.metrics import figures_of_merit, steady_window, switching_frequency
from srm_cosim.drive.scenario import Profile, ProfileError
from srm_cosim.machine.geometry import Geometry, GeometryError, default_stop_time, plot_window

ELECTRICAL_PERIOD = Geometry(phases=3, rotor_poles=8).electrical_period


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
    sq = T0**2 + 2 * T0 * (mean - T0) + A**2 * sin2
    grid = np.linspace(a, b, 50)
    T = T0 + A * np.sin(k * grid)
    current = np.full(n, 3.0)
    return {
        "time": theta_end / 40.0,
        "theta": theta_end,
        "omega": np.full(n, 40.0),
        "T_e_mean": mean,
        "T_e_min": T.min(axis=0),
        "T_e_max": T.max(axis=0),
        "T_e_sq_mean": sq,
        "i_sq_mean": np.full(n, 3 * 9.0),
        "i[1]": current,
        "i[2]": current * 0,
        "i[3]": current * 0,
    }


def test_figures_of_merit_of_a_known_sinusoidal_torque():
    f = figures_of_merit(synthetic(n_periods=10.5), ELECTRICAL_PERIOD, omega_ref=40.0)  # window: periods 4..10
    assert f.T_avg == pytest.approx(5.0, abs=1e-12)
    assert f.K_pk == pytest.approx(2 * 0.5 / 5.0 * 100, rel=1e-4)
    assert f.K_rms == pytest.approx(0.5 / math.sqrt(2) / 5.0 * 100, rel=1e-9)
    assert f.I_cu == pytest.approx(math.sqrt(27.0))
    assert f.speed_error == pytest.approx(0.0, abs=1e-12)
    assert f.periods == 6 and f.i_peak == 3.0


def test_window_covers_whole_periods_and_refuses_short_runs():
    sig = synthetic()
    w = steady_window(sig["theta"], ELECTRICAL_PERIOD)
    span = sig["theta"][w.stop - 1] - (sig["theta"][w.start] - ELECTRICAL_PERIOD / 400)
    assert span / ELECTRICAL_PERIOD == pytest.approx(round(span / ELECTRICAL_PERIOD), abs=1e-9)
    with pytest.raises(ValueError, match="whole electrical periods"):
        figures_of_merit(synthetic(n_periods=4.0), ELECTRICAL_PERIOD)


def test_plot_window_spans_the_asked_periods_by_angle():
    sig = synthetic()
    steady = steady_window(sig["theta"], ELECTRICAL_PERIOD)
    window = plot_window(sig["theta"], steady, ELECTRICAL_PERIOD, periods=2)
    assert window.start == steady.start and window.stop - window.start == 2 * 400


def test_geometry_of_the_shipped_machine_data(plant_fmu, controller_fmu):
    """Both FMUs describe the paper's 12/8 three-phase machine: a 45 deg period, 15 deg stroke."""
    for fmu in (plant_fmu, controller_fmu):
        g = Geometry.of_fmu(fmu)
        assert g == Geometry(phases=3, rotor_poles=8)
        assert math.degrees(g.electrical_period) == pytest.approx(45.0, rel=1e-15)
        assert math.degrees(g.stroke) == pytest.approx(15.0, rel=1e-15)
        assert math.degrees(g.half_pitch) == pytest.approx(22.5, rel=1e-15)
        # one electrical period at 400 rpm: 45 deg at 2400 deg/s
        assert g.period_time(400.0) == pytest.approx(45.0 / 2400.0, rel=1e-15)


def test_geometry_from_a_bad_header_names_file_and_line(tmp_path):
    bad = tmp_path / "md.txt"
    bad.write_text("srm-machine-data 1\nname x\nphases three\nrotor_poles 8\naxis x deg 2\n0 22.5\n")
    with pytest.raises(GeometryError, match=r"md.txt:3: expected 'phases <whole number>'"):
        Geometry.from_machine_data(bad)
    bad.write_text("srm-machine-data 1\nname x\nphases 3\naxis x deg 2\n0 22.5\nrotor_poles 8\n")
    with pytest.raises(GeometryError, match="no positive rotor_poles record before the first axis"):
        Geometry.from_machine_data(bad)


@pytest.mark.parametrize("period, expected", [(45.0 / 1200.0, 0.45), (45.0 / 2400.0, 0.225), (45.0 / 4800.0, 0.2)])
def test_stop_time_rule_is_twelve_periods_at_least_a_fifth_of_a_second(period, expected):
    stop = default_stop_time(period)
    assert stop == pytest.approx(expected, abs=1e-15)
    assert abs(stop / 1e-4 - round(stop / 1e-4)) < 1e-9  # on the 10 kHz grid


def test_switching_frequency_counts_state_changes():
    duty = np.array([[1, 0, -1], [0, 0, -1], [1, 0, -1], [1, 0, -1], [0, 1, -1]], dtype=float)
    # phase 1: 3 changes, phase 2: 1, phase 3: 0, over 4 steps of 1e-4 s
    assert switching_frequency(duty, 1e-4) == pytest.approx((3 + 1 + 0) / 3 / 4e-4)
