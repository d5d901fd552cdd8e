"""SRMPlant's converter, DC link and current sensor against known answers: the R-L step through
conducting switches and diodes, dead time's volt-seconds, the switching energy per edge, the DC
link's voltage against the exact solution of the linear R-L-C circuit, the first-order sensor's
response, and the energy balance with every loss in it."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm

from srm_cosim.fmi.fmu import FmuCallError
from srm_cosim.machine.speed import rpm_to_rad_per_s
from test_plant_physics import LOCKED_UNALIGNED, angle_duty_pattern, set_duties, unaligned_inductance

pytestmark = pytest.mark.physics

U_DC, R, T_PWM = 300.0, 0.9, 1e-4
DROPS = {"V_T0": 1.2, "r_T": 0.05, "V_F0": 0.9, "r_F": 0.03}


def rl_step(i_inf: float, tau: float, t: np.ndarray) -> np.ndarray:
    return i_inf * (1.0 - np.exp(-t / tau))


@pytest.mark.parametrize("pwm_mode, duty", [(1, 1.0), (0, 1.0), (0, 0.5)])
def test_rl_step_through_conducting_switches_and_diodes(plant_fmu, plant_machine_data, open_fmu, pwm_mode, duty):
    """Locked at unaligned (psi = Lq i): mode +1 puts two switches in the path,
    v = U - 2 (V_T0 + r_T i); the average model at d = 0.5 half of that and half freewheeling
    (a switch and a diode), so the current is again a first-order step with a known end and time constant."""
    Lq = unaligned_inductance(plant_machine_data)
    plant = open_fmu(plant_fmu, {**LOCKED_UNALIGNED, "pwm_mode": pwm_mode, **DROPS})
    set_duties(plant, (duty, 0.0, 0.0))
    t, i = [], []
    for _ in range(int(15 / duty)):  # up to about 20 A, inside the table's 30 A
        plant.do_step(1e-4)
        t.append(plant.time)
        i.append(plant.get("i[1]"))
    V_T0, r_T, V_F0, r_F = (DROPS[k] for k in ("V_T0", "r_T", "V_F0", "r_F"))
    # v = d U - [2 d (V_T0 + r_T i) + (1 - d)(V_T0 + V_F0 + (r_T + r_F) i)]
    source = duty * U_DC - 2 * duty * V_T0 - (1 - duty) * (V_T0 + V_F0)
    r_total = R + 2 * duty * r_T + (1 - duty) * (r_T + r_F)
    analytic = rl_step(source / r_total, Lq / r_total, np.array(t))
    error = np.max(np.abs(np.array(i) - analytic)) / np.max(analytic)
    ideal = rl_step(duty * U_DC / R, Lq / R, np.array(t))
    shift = np.max(np.abs(ideal - analytic)) / np.max(analytic)
    print(
        f"pwm_mode {pwm_mode}, d = {duty}: max |i - i_RL| {error:.2e} of the final current; "
        f"the drops move it {shift:.2e}"
    )
    assert shift > 1e-2  # the drops matter here
    # average mode: the linear ODE, RK4 error only (measured 1.3e-12); carrier mode at d = 1 has no edges
    assert error < 2e-11


def test_freewheeling_current_reaches_zero_at_the_time_the_drops_give(plant_fmu, plant_machine_data, open_fmu):
    """Mode 0 with drops: Lq di/dt = -(V_T0 + V_F0) - (R + r_T + r_F) i reaches i = 0 at
    t* = tau ln(1 + i0 R' / V0); without drops it would decay for ever."""
    Lq = unaligned_inductance(plant_machine_data)
    plant = open_fmu(plant_fmu, {**LOCKED_UNALIGNED, "pwm_mode": 1, **DROPS})
    set_duties(plant, (1.0, 0.0, 0.0))
    for _ in range(20):
        plant.do_step(1e-4)
    i0 = plant.get("i[1]")
    set_duties(plant, (0.0, 0.0, 0.0))
    V0 = DROPS["V_T0"] + DROPS["V_F0"]
    r_total = R + DROPS["r_T"] + DROPS["r_F"]
    t_star = Lq / r_total * math.log(1.0 + i0 * r_total / V0)
    h = 1e-5
    t_zero = None
    t_start = plant.time
    for _ in range(int(3 * t_star / h)):
        before = plant.time
        plant.do_step(h)
        if t_zero is None and plant.get("i[1]") == 0.0:
            t_zero = before
    assert t_zero is not None
    # the FMU clamps inside the step that reaches zero: t* lies in [t_zero, t_zero + h]
    assert t_zero - t_start <= t_star <= t_zero - t_start + h + 1e-12
    print(
        f"i0 = {i0:.3f} A: zero at {t_star * 1e3:.4f} ms analytic, "
        f"within the step from {(t_zero - t_start) * 1e3:.4f} ms"
    )


@pytest.mark.parametrize("pwm_mode", [1, 0])
def test_dead_time_volt_seconds(plant_fmu, open_fmu, pwm_mode):
    """Each switch turns on t_dead late. A positive pulse loses U t_d per period whatever the
    current; a negative one (the top switch turning back on late) gains -U t_d while current
    flows through both diodes, and nothing once the phase is at zero current."""
    t_dead = 2e-6
    plant = open_fmu(plant_fmu, {**LOCKED_UNALIGNED, "pwm_mode": pwm_mode, "t_dead": t_dead})
    set_duties(plant, (1.0, 0.0, 0.0))
    for _ in range(30):
        plant.do_step(T_PWM)
    errors = {}
    for duty in (0.3, 0.6, -0.2):
        set_duties(plant, (duty, 0.0, 0.0))
        plant.do_step(T_PWM)
        assert plant.get("i[1]") > 0.5  # current flowed through the whole period
        errors[duty] = plant.get("v_mean[1]") - duty * U_DC
    print(f"pwm_mode {pwm_mode}: v_mean - d U = {errors} V; analytic {-U_DC * t_dead / T_PWM:.3f} V")
    for duty, error in errors.items():
        # the volt-seconds are exact sums of pieces: measured within 5e-13 V
        assert error == pytest.approx(-U_DC * t_dead / T_PWM, abs=5e-12), duty
    # at zero current a negative command applies nothing, dead time or not
    set_duties(plant, (-1.0, 0.0, 0.0))
    for _ in range(60):
        plant.do_step(T_PWM)
    assert plant.get("i[1]") == 0.0
    set_duties(plant, (-0.2, 0.0, 0.0))
    plant.do_step(T_PWM)
    assert plant.get("v_mean[1]") == 0.0


def test_a_pulse_shorter_than_the_dead_time_is_swallowed(plant_fmu, open_fmu):
    t_dead = 5e-6
    plant = open_fmu(plant_fmu, {**LOCKED_UNALIGNED, "pwm_mode": 1, "t_dead": t_dead})
    set_duties(plant, (0.04, 0.0, 0.0))  # 4 us < 5 us
    for _ in range(5):
        plant.do_step(T_PWM)
        assert plant.get("i[1]") == 0.0 and plant.get("v_mean[1]") == 0.0
    set_duties(plant, (0.06, 0.0, 0.0))  # 6 us: 1 us survives
    plant.do_step(T_PWM)
    assert plant.get("v_mean[1]") == pytest.approx(U_DC * (0.06 - t_dead / T_PWM), rel=1e-9)


def test_switching_energy_per_edge_scales_with_voltage_and_current(plant_fmu, open_fmu):
    """Chopping at d = 0.5 on the carrier: the bottom switch turns on at 25 us (E_on + E_rr of the
    diode it takes the current from) and off at 75 us (E_off) of every period. Stepping exactly
    to the edges samples the current there, so each period's E_sw is known from the outputs."""
    E_on, E_off, E_rr, U_ref, I_ref = 2e-3, 1e-3, 0.5e-3, 600.0, 20.0
    params = {"E_on": E_on, "E_off": E_off, "E_rr": E_rr, "U_sw_ref": U_ref, "I_sw_ref": I_ref}
    plant = open_fmu(plant_fmu, {**LOCKED_UNALIGNED, "pwm_mode": 1, **params})
    set_duties(plant, (1.0, 0.0, 0.0))
    for _ in range(20):
        plant.do_step(T_PWM)
    E_before = plant.get("E_sw")
    assert E_before == 0.0  # d = 1: no edge yet (the first turn-on was at zero current)
    scale = U_DC / U_ref / I_ref
    # d = 1 -> 0.5 turns the bottom switch off at the period's start, at the present current
    expected, errors = E_off * scale * plant.get("i[1]"), []
    set_duties(plant, (0.5, 0.0, 0.0))
    for _ in range(10):
        plant.do_step(0.25 * T_PWM)
        i_on = plant.get("i[1]")
        plant.do_step(0.5 * T_PWM)
        i_off = plant.get("i[1]")
        plant.do_step(0.25 * T_PWM)
        expected += (E_on + E_rr) * scale * i_on + E_off * scale * i_off
        errors.append(plant.get("E_sw") - expected)
    E_sw = plant.get("E_sw")
    print(f"E_sw over 10 periods {E_sw * 1e3:.4f} mJ, max error {max(map(abs, errors)):.2e} J")
    assert E_sw > 0.0
    # both sides add the same products: rounding only
    assert max(map(abs, errors)) < 1e-15 * 10 + 1e-12 * E_sw


def test_dc_link_voltage_follows_the_exact_rlc_solution_of_a_step_load(plant_fmu, plant_machine_data, open_fmu):
    """Locked at unaligned, the phase switched fully on at t = 0 is a linear load on the link:
    Lq di/dt = u - R i, C du/dt = (U - u)/R_dc - i. Its exact solution (the matrix exponential)
    is the reference for u_dc; and the link's own energy balance closes."""
    Lq = unaligned_inductance(plant_machine_data)
    R_dc, C_dc = 0.5, 470e-6
    plant = open_fmu(plant_fmu, {**LOCKED_UNALIGNED, "pwm_mode": 1, "R_dc": R_dc, "C_dc": C_dc})
    set_duties(plant, (1.0, 0.0, 0.0))
    A = np.array([[-R / Lq, 1.0 / Lq], [-1.0 / C_dc, -1.0 / (R_dc * C_dc)]])
    b = np.array([0.0, U_DC / (R_dc * C_dc)])
    x_inf = -np.linalg.solve(A, b)
    t_grid, u_fmu, u_exact, i_fmu, i_exact = [], [], [], [], []
    h = 2e-5
    for _ in range(400):  # 8 ms: 34 link time constants, 0.3 R-L time constants
        plant.do_step(h)
        t = plant.time
        x = x_inf + expm(A * t) @ (np.array([0.0, U_DC]) - x_inf)
        t_grid.append(t)
        u_fmu.append(plant.get("u_dc"))
        i_fmu.append(plant.get("i[1]"))
        i_exact.append(x[0])
        u_exact.append(x[1])
    u_err = np.max(np.abs(np.array(u_fmu) - np.array(u_exact)))
    i_err = np.max(np.abs(np.array(i_fmu) - np.array(i_exact))) / max(i_exact)
    sag = U_DC - min(u_fmu)
    E_source, E_loss, E_in = plant.get("E_source"), plant.get("E_dc_loss"), plant.get("E_in")
    W_C = 0.5 * C_dc * (plant.get("u_dc") ** 2 - U_DC**2)
    link_balance = (E_source - E_loss - W_C - E_in) / E_source
    print(
        f"sag {sag:.3f} V; max |u - u_exact| {u_err:.2e} V, max |i - i_exact| {i_err:.2e} of i; "
        f"link balance {link_balance:.2e} of E_source"
    )
    assert sag > 1.0  # the load shows on the link
    # RK4 on the link's tau = 235 us (substeps of tau/4 at most): measured 2.7e-7 V of a 40 V sag
    # and 7.5e-11 of i; the balance 6.3e-12
    assert u_err < 3e-6 and i_err < 1e-9
    assert abs(link_balance) < 1e-10


def test_current_sensor_output_is_the_first_order_response_to_the_rl_current(plant_fmu, plant_machine_data, open_fmu):
    """i(t) = I (1 - e^(-t/tL)) through a first-order sensor of time constant ts reads
    I [1 - (tL e^(-t/tL) - ts e^(-t/ts)) / (tL - ts)]."""
    Lq = unaligned_inductance(plant_machine_data)
    f_sense = 30.0
    plant = open_fmu(plant_fmu, {**LOCKED_UNALIGNED, "pwm_mode": 0, "f_sense": f_sense})
    duty = 0.01
    set_duties(plant, (duty, 0.0, 0.0))
    tL, ts, I = Lq / R, 1.0 / (2 * math.pi * f_sense), duty * U_DC / R
    worst, lag = 0.0, 0.0
    for _ in range(300):
        plant.do_step(1e-4)
        t = plant.time
        exact = I * (1.0 - (tL * math.exp(-t / tL) - ts * math.exp(-t / ts)) / (tL - ts))
        worst = max(worst, abs(plant.get("i_sense[1]") - exact) / I)
        lag = max(lag, abs(plant.get("i[1]") - plant.get("i_sense[1]")) / I)
    print(f"max |i_sense - exact| {worst:.2e} of I (the sensor lags i by up to {lag:.3f} of I)")
    assert lag > 0.05
    # the response to a current linear over each substep; the R-L current's curvature over 25 us
    # steps: measured 5.3e-8
    assert worst < 5e-7


def test_a_fast_sensor_is_stable_and_reads_the_current(plant_fmu, open_fmu):
    plant = open_fmu(plant_fmu, {**LOCKED_UNALIGNED, "pwm_mode": 1, "f_sense": 1e6})
    set_duties(plant, (0.4, 0.0, 0.0))
    for _ in range(50):
        plant.do_step(1e-4)
    i, i_s = plant.get("i[1]"), plant.get("i_sense[1]")
    # lag of tau = 0.16 us on a slope of about U/Lq: a few mA
    assert abs(i - i_s) < 1e-2 * i


BENCH_LIKE = {
    **DROPS,
    "t_dead": 1.5e-6,
    "E_on": 1.5e-3,
    "E_off": 1.2e-3,
    "E_rr": 0.4e-3,
    "U_sw_ref": 300.0,
    "I_sw_ref": 20.0,
    "R_dc": 0.3,
    "C_dc": 1e-3,
}


@pytest.mark.parametrize("speed_mode, pwm_mode", [(1, 1), (0, 1), (1, 0)])
def test_energy_balance_closes_with_every_converter_loss(plant_fmu, plant_geometry, open_fmu, speed_mode, pwm_mode):
    """E_in = E_cu + E_cond + E_sw + E_mech + W_field, and on the link side
    E_source = E_dc_loss + (C/2)(u^2 - U^2) + E_in."""
    params = {
        "speed_mode": speed_mode,
        "omega_set": rpm_to_rad_per_s(400),
        "omega_0": rpm_to_rad_per_s(400),
        "pwm_mode": pwm_mode,
        **BENCH_LIKE,
    }
    plant = open_fmu(plant_fmu, params)
    plant.set({"T_load": 2.0})
    for _ in range(600):
        set_duties(plant, angle_duty_pattern(plant_geometry, plant.get("theta")))
        plant.do_step(1e-4)
    g = {
        n: plant.get(n)
        for n in ("E_in", "E_cu", "E_cond", "E_sw", "E_mech", "W_field", "E_source", "E_dc_loss", "u_dc")
    }
    residual = (g["E_in"] - g["E_cu"] - g["E_cond"] - g["E_sw"] - g["E_mech"] - g["W_field"]) / g["E_in"]
    W_C = 0.5 * BENCH_LIKE["C_dc"] * (g["u_dc"] ** 2 - U_DC**2)
    link = (g["E_source"] - g["E_dc_loss"] - W_C - g["E_in"]) / g["E_source"]
    print(
        f"speed_mode {speed_mode}, pwm_mode {pwm_mode}: E_in {g['E_in']:.4f} J, E_cond {g['E_cond']:.4f} J, "
        f"E_sw {g['E_sw']:.4f} J, E_cu {g['E_cu']:.4f} J; residual {residual:.2e} of E_in, link {link:.2e}"
    )
    assert g["E_cond"] > 0.01 * g["E_in"] and g["E_sw"] > 0.001 * g["E_in"]
    # the bar, 0.01 % of E_in; measured 2.8e-5..3.6e-5, as the ideal plant's (the W_field
    # table's interpolation against the torque table's). The link side is RK4 and exact edge
    # energies: measured 4.8e-9..6.0e-9
    assert abs(residual) < 1e-4
    assert abs(link) < 5e-8


BAD = [
    ("V_T0", -0.1),
    ("V_T0", 31.0),
    ("r_T", 11.0),
    ("V_F0", 100.0),
    ("r_F", -1.0),
    ("t_dead", 3e-5),
    ("E_on", -1e-3),
    ("E_off", 1.5),
    ("E_rr", 2.0),
    ("U_sw_ref", 0.0),
    ("I_sw_ref", -3.0),
    ("f_sense", 2e8),
    ("R_dc", -0.5),
    ("f_sense", -1.0),
]


@pytest.mark.parametrize("name, value", BAD)
def test_a_bad_converter_parameter_is_refused_by_name(plant_fmu, open_fmu, name, value):
    """(NaN and infinities never get this far: fmi2SetReal refuses them for every variable.)"""
    with pytest.raises(FmuCallError) as err:
        open_fmu(plant_fmu, {name: value})
    assert any(f"parameter '{name}'" in m and "must be" in m for m in err.value.messages), err.value.messages


def test_a_resistive_link_needs_a_capacitor(plant_fmu, open_fmu):
    with pytest.raises(FmuCallError) as err:
        open_fmu(plant_fmu, {"R_dc": 0.5, "C_dc": 0.0})
    assert any("parameter 'C_dc'" in m and "R_dc*C_dc" in m for m in err.value.messages)
