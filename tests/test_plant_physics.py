"""SRMPlant against known answers: R-L circuit, zero-flux clamp, coast-down, PWM averaging,
energy balance, and an independent reference solution at a 100x finer step."""

from __future__ import annotations

import math

import numpy as np
import pytest

from srm_cosim.fmi.fmu import Fmu
from srm_cosim.machine.geometry import Geometry
from srm_cosim.machine.speed import rpm_to_rad_per_s

pytestmark = pytest.mark.physics

DEG = math.pi / 180.0
U_DC, R, J, B = 300.0, 0.9, 0.01, 0.005
LOCKED_UNALIGNED = {"speed_mode": 1, "omega_set": 0.0, "theta_0": 0.0}


def unaligned_inductance(md) -> float:
    """At x = 0 the analytic model is linear, psi = Lq*i: the table's slope there."""
    return float(md.psi_xi[0, -1] / md.i[-1])


def set_duties(plant: Fmu, d) -> None:
    plant.set({"duty[1]": d[0], "duty[2]": d[1], "duty[3]": d[2]})


def test_locked_unaligned_voltage_step_follows_the_analytic_rl_current(plant_fmu, plant_machine_data, open_fmu):
    Lq = unaligned_inductance(plant_machine_data)
    duty = 0.01
    for pwm_mode in (0, 1):
        plant = open_fmu(plant_fmu, {**LOCKED_UNALIGNED, "pwm_mode": pwm_mode})
        set_duties(plant, (duty, 0.0, 0.0))
        t, i = [], []
        for _ in range(600):  # 60 ms, 2.4 time constants
            plant.do_step(1e-4)
            t.append(plant.time)
            i.append(plant.get("i[1]"))
        t, i = np.array(t), np.array(i)
        R_declared = plant.get("R")  # the FMU's own R: a plant that uses another R in its dynamics fails
        analytic = duty * U_DC / R_declared * (1.0 - np.exp(-R_declared * t / Lq))
        error = np.max(np.abs(i - analytic)) / np.max(analytic)
        # locked rotor: no mechanical work, so E_in = E_cu + W_field with E_cu the bigger part
        # the field energy of the linear unaligned inductance, psi^2 / (2 Lq), not the W_field table
        # (whose interpolation error here, 2.8e-4 of E_in, would hide a 0.1 % error of E_cu)
        E_in, E_cu, psi = (plant.get(n) for n in ("E_in", "E_cu", "psi[1]"))
        balance = (E_in - E_cu - psi**2 / (2.0 * Lq)) / E_in
        print(
            f"pwm_mode {pwm_mode}: max |i - i_RL| = {error:.2e} of the final current; "
            f"E_cu {E_cu / E_in:.3f} of E_in, residual {balance:.2e} of E_in"
        )
        # carrier mode samples at the carrier valley, the ripple's mean: measured 6.4e-7; bound 5e-6.
        # Average mode solves the same linear ODE, RK4 error only: measured 2.1e-12; bound 2e-11.
        # A 0.1 % higher R in the plant's dynamics moves the current by 7.6e-4 of it.
        assert error < (2e-11 if pwm_mode == 0 else 5e-6)
        # measured 2.1e-13 of E_in in both modes (rounding); bound 2e-12. E_cu is 72 % of E_in here, so
        # E_cu integrated 0.1 % high shows as 7.2e-4 of E_in.
        assert abs(balance) < 2e-12


def test_demagnetisation_reaches_zero_flux_at_the_analytic_time_and_stays(plant_fmu, plant_machine_data, open_fmu):
    Lq = unaligned_inductance(plant_machine_data)
    h = 1e-4
    plant = open_fmu(plant_fmu, {**LOCKED_UNALIGNED, "pwm_mode": 1})
    set_duties(plant, (1.0, 0.0, 0.0))
    for _ in range(8):
        plant.do_step(h)
    psi0, t_start = plant.get("psi[1]"), plant.time
    # dpsi/dt = -U - (R/Lq) psi  ->  zero at t* = (Lq/R) ln(1 + psi0 R / (U Lq))
    t_star = Lq / R * math.log(1.0 + psi0 * R / (U_DC * Lq))
    set_duties(plant, (-1.0, 0.0, 0.0))
    t_zero = None
    for _ in range(40):
        t_before = plant.time
        plant.do_step(h)
        psi, i = plant.get("psi[1]"), plant.get("i[1]")
        assert psi >= 0.0 and i >= 0.0
        if psi == 0.0 and t_zero is None:
            # the step's mean voltage tells how long the phase was under -U_dc within the step
            t_zero = t_before - t_start - plant.get("v_mean[1]") * h / U_DC
    assert t_zero is not None
    print(f"zero flux after {t_zero * 1e6:.6f} us, analytic {t_star * 1e6:.6f} us, {abs(t_zero - t_star):.1e} s apart")
    assert abs(t_zero - t_star) < 1e-16  # measured 8e-18 s (rounding of t near 1 ms); bound 1e-16 s
    set_duties(plant, (0.0, 0.0, 0.0))
    for _ in range(20):
        plant.do_step(h)
        assert plant.get("psi[1]") == 0.0 and plant.get("i[1]") == 0.0 and plant.get("v_mean[1]") == 0.0


def test_coast_down_follows_the_exponential(plant_fmu, open_fmu):
    omega_0 = 100.0
    plant = open_fmu(plant_fmu, {"speed_mode": 0, "omega_0": omega_0, "theta_0": 0.3})
    worst_omega = worst_theta = 0.0
    for _ in range(200):
        plant.do_step(1e-2)
        t = plant.time
        omega_exact = omega_0 * math.exp(-B * t / J)
        theta_exact = 0.3 + omega_0 * J / B * (1.0 - math.exp(-B * t / J))
        worst_omega = max(worst_omega, abs(plant.get("omega") - omega_exact) / omega_0)
        worst_theta = max(worst_theta, abs(plant.get("theta") - theta_exact) / theta_exact)
        assert plant.get("T_e") == 0.0 and plant.get("i[1]") == 0.0
    print(f"coast-down over 2 s: omega error {worst_omega:.2e}, theta error {worst_theta:.2e} (relative)")
    # measured 8.7e-15 and 1.2e-14 (rounding; no current flows, the mechanics are linear); bound 1e-13
    assert worst_omega < 1e-13 and worst_theta < 1e-13


def test_carrier_mean_current_agrees_with_average_mode_within_the_ripple(plant_fmu, plant_geometry, open_fmu):
    """At a locked mid position (nonlinear inductance), the carrier current's mean over each
    period equals the average-mode current to within the PWM ripple measured here."""
    theta = plant_geometry.half_pitch / 2  # midway from unaligned to aligned (11.25 deg)
    duty = 0.02
    fine = 100  # sub-steps per carrier period to see the ripple
    runs = {}
    for mode in (0, 1):
        with open_fmu(plant_fmu, {"speed_mode": 1, "omega_set": 0.0, "theta_0": theta, "pwm_mode": mode}) as plant:
            set_duties(plant, (duty, 0.0, 0.0))
            samples = []
            for _ in range(300 * fine):  # 30 ms
                plant.do_step(1e-4 / fine)
                samples.append(plant.get("i[1]"))
        runs[mode] = np.array(samples).reshape(300, fine)
    carrier, average = runs[1], runs[0]
    ripple = np.max(carrier[-50:].max(axis=1) - carrier[-50:].min(axis=1))
    period_mean_carrier = carrier.mean(axis=1)
    period_mean_average = average.mean(axis=1)
    difference = np.max(np.abs(period_mean_carrier - period_mean_average))
    print(
        f"PWM current ripple {ripple * 1e3:.2f} mA peak-peak at d = {duty}; "
        f"largest period-mean difference carrier vs average {difference * 1e3:.3f} mA"
    )
    assert ripple > 0.0
    assert difference < ripple
    assert difference < 2e-4  # measured 0.021 mA (ripple 7.6 mA); bound 0.2 mA


def angle_duty_pattern(geometry: Geometry, theta: float) -> tuple[float, float, float]:
    """A plain open-loop drive: phase on (d = 0.4) from 2 to 16 deg after unaligned, then -1."""
    duties = []
    for p in range(geometry.phases):
        x = (theta - p * geometry.stroke) % geometry.electrical_period
        duties.append(0.4 if 2 * DEG <= x < 16 * DEG else -1.0)
    return tuple(duties)


@pytest.mark.parametrize("speed_mode", [1, 0])
def test_energy_balance_closes(plant_fmu, plant_geometry, open_fmu, speed_mode):
    params = {
        "speed_mode": speed_mode,
        "omega_set": rpm_to_rad_per_s(400),
        "omega_0": rpm_to_rad_per_s(400),
        "pwm_mode": 1,
    }
    plant = open_fmu(plant_fmu, params)
    plant.set({"T_load": 2.0})
    for _ in range(600):  # 60 ms
        set_duties(plant, angle_duty_pattern(plant_geometry, plant.get("theta")))
        plant.do_step(1e-4)
    E_in, E_cu, E_mech, W = (plant.get(n) for n in ("E_in", "E_cu", "E_mech", "W_field"))
    residual = E_in - E_cu - E_mech - W
    print(
        f"speed_mode {speed_mode}: E_in {E_in:.4f} J, E_cu {E_cu:.4f} J, E_mech {E_mech:.4f} J, "
        f"W_field {W:.5f} J, residual {residual / E_in:.2e} of E_in"
    )
    assert E_in > 1.0 and E_mech > 0.1
    # measured 2.2e-5 (held) and 5.0e-5 (free) of E_in: the W_field table's interpolation error
    # against the torque table's; bound 2e-4 and 5e-4. (E_cu is 13 % and 9 % of E_in here: a 0.1 %
    # error of E_cu shows as 1.3e-4; the locked R-L and brake balances catch that.)
    assert abs(residual) < (2e-4 if speed_mode == 1 else 5e-4) * E_in


def varying_duties(n: int) -> np.ndarray:
    """A duty pattern that changes every period on all phases: charging, freewheeling and
    demagnetising, with the zero-flux clamp hit repeatedly."""
    k = np.arange(n)[:, None]
    phase = np.array([0.0, 2.1, 4.2])[None, :]
    d = 0.5 * np.sin(2 * np.pi * k / 31.0 + phase) + 0.45 * np.sin(2 * np.pi * k / 5.3 + 2 * phase)
    return np.clip(d, -1.0, 1.0)


@pytest.mark.slow
def test_carrier_run_matches_an_independent_reference_at_a_100x_finer_step(plant_fmu, plant_machine_data, open_fmu):
    from reference_plant import simulate

    n = 200  # 20 ms
    duties = varying_duties(n)
    omega = rpm_to_rad_per_s(400)
    plant = open_fmu(plant_fmu, {"speed_mode": 1, "omega_set": omega, "theta_0": 0.05, "pwm_mode": 1})
    currents = []
    for d in duties:
        set_duties(plant, d)
        plant.do_step(1e-4)
        currents.append(plant.get_reals(["i[1]", "i[2]", "i[3]"]))
    currents = np.array(currents)
    ref = simulate(
        plant_machine_data,
        duties,
        Ts=1e-4,
        U_dc=U_DC,
        R=R,
        J=J,
        B=B,
        theta0=0.05,
        omega0=omega,
        speed_mode="held",
        pwm="carrier",
        max_step=1e-6,
    )
    ref_i = np.asarray(ref["i"])
    peak = np.max(ref_i)
    error = np.max(np.abs(currents - ref_i)) / peak
    print(f"peak current {peak:.3f} A, largest deviation from the reference {error:.2e} of it")
    assert 3.0 < peak < 15.0  # the drive's range, with the clamp hit on every phase
    assert error < 4e-7  # measured 3.7e-8 of the peak; bound 4e-7 (the plant's bar: 0.2 %)


def test_step_statistics_are_exact_integrals_not_samples(plant_fmu, plant_geometry, open_fmu):
    """T_e mean/min/max, mean T_e^2 and mean sum i^2 over a 100 us step agree with the same run
    reported at a 100x finer communication step (the duty still changes every 100 us)."""
    omega = rpm_to_rad_per_s(400)
    # each statistic and how the 100 fine steps combine into the coarse step's value
    combine = {"T_e_mean": np.mean, "T_e_min": np.min, "T_e_max": np.max, "T_e_sq_mean": np.mean, "i_sq_mean": np.mean}
    names = list(combine)
    params = {"speed_mode": 1, "omega_set": omega, "pwm_mode": 1}
    coarse = open_fmu(plant_fmu, params, instance_name="coarse")
    fine = open_fmu(plant_fmu, params, instance_name="fine")
    worst = dict.fromkeys(names, 0.0)
    for _ in range(300):
        d = angle_duty_pattern(plant_geometry, coarse.get("theta"))
        set_duties(coarse, d)
        set_duties(fine, d)
        coarse.do_step(1e-4)
        rows = []
        for _ in range(100):
            fine.do_step(1e-6)
            rows.append(fine.get_reals(names))
        columns = dict(zip(names, np.array(rows).T))
        for name, value in zip(names, coarse.get_reals(names)):
            worst[name] = max(worst[name], abs(value - combine[name](columns[name])))
        assert coarse.get("T_e_sq_mean") >= coarse.get("T_e_mean") ** 2 - 1e-12
    print("largest differences coarse vs fine:", {name: f"{w:.2e}" for name, w in worst.items()})
    # means are integrals: equal to the integration error (measured 1.2e-4 N.m, 1.1e-3 N2.m2,
    # 6.2e-4 A2; bounds 1e-3, 1e-2, 6e-3); extremes fall on PWM edges (measured 1.1e-7 N.m; bound 1e-6)
    assert worst["T_e_mean"] < 1e-3 and worst["T_e_sq_mean"] < 1e-2 and worst["i_sq_mean"] < 6e-3
    assert worst["T_e_min"] < 1e-6 and worst["T_e_max"] < 1e-6


def test_two_phases_reaching_zero_flux_in_one_substep_are_each_clamped_at_their_own_time(plant_fmu, open_fmu):
    """Phase 1 holds more flux than phase 2, so under -U_dc phase 2 empties first and phase 1 a few
    microseconds later, in the same communication step. Each clamp instant is located, the earliest
    first: the run agrees with one whose substeps are 250x shorter to 1e-3 of the energy (measured
    9e-5; bilinear tables have kinks every flux cell, so RK4 converges at second order here). Taking
    the phases in index order instead of time order was off by 3 %."""
    runs = {}
    for substep in (2.5e-5, 1e-7):
        plant = open_fmu(
            plant_fmu, {"speed_mode": 1, "omega_set": 0.0, "theta_0": 0.3, "pwm_mode": 1, "max_substep": substep}
        )
        set_duties(plant, (1.0, 1.0, 0.0))
        for _ in range(4):
            plant.do_step(1e-4)
        set_duties(plant, (1.0, 0.9, 0.0))
        plant.do_step(1e-4)
        set_duties(plant, (-1.0, -1.0, 0.0))
        for _ in range(12):
            plant.do_step(1e-4)
        names = ["E_in", "E_cu", "psi[1]", "psi[2]", "W_field"]
        runs[substep] = dict(zip(names, plant.get_reals(names)))
        assert plant.get("psi[1]") == 0.0 and plant.get("psi[2]") == 0.0
    coarse, fine = runs[2.5e-5], runs[1e-7]
    print(
        f"E_in {coarse['E_in']:.6f} J vs {fine['E_in']:.6f} J "
        f"({abs(coarse['E_in'] / fine['E_in'] - 1):.1e}), "
        f"E_cu {coarse['E_cu']:.6f} J vs {fine['E_cu']:.6f} J ({abs(coarse['E_cu'] / fine['E_cu'] - 1):.1e})"
    )
    assert abs(coarse["E_in"] - fine["E_in"]) < 1e-3 * abs(fine["E_in"])
    assert abs(coarse["E_cu"] - fine["E_cu"]) < 3e-6 * abs(fine["E_cu"])  # measured 2.7e-7; bound 3e-6
