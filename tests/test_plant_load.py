"""SRMPlant's load modes (docs/plant.md "Load"): the constant load of old and the passive brake
(load_mode = 1), against the physics of a dry-friction brake:
- coasting against the brake, omega falls linearly, lands exactly on 0 mid-step and stays there
  (omega and theta exactly constant), and the brake has taken exactly the kinetic energy;
- at standstill a torque within the hold leaves the rotor exactly at rest, either sign;
- a torque beyond it breaks the rotor away at the instant |T_e| reaches the hold (located, not
  stepped through), in the torque's direction;
- the brake never does positive work on the rotor: with B = 0 its work E_mech - 1/2 J omega^2
  never decreases and equals |T_load| times the path the rotor travelled; the electrical balance
  still closes;
- the constant load (default) spins a rotor at rest backwards, as it always did."""

from __future__ import annotations

import math

import numpy as np
import pytest

from srm_cosim.fmi.fmu import FmuCallError

pytestmark = pytest.mark.physics

DEG = math.pi / 180.0
J = 0.01
BRAKE = {"speed_mode": 0, "load_mode": 1, "B": 0.0, "pwm_mode": 0}


def set_duties(plant, d) -> None:
    plant.set({"duty[1]": d[0], "duty[2]": d[1], "duty[3]": d[2]})


def test_coasting_against_the_brake_stops_exactly_and_sticks(plant_fmu, open_fmu):
    omega_0, T_b, h = 50.0, 2.0, 1e-3
    t_stop = J * omega_0 / T_b  # 0.25 s; with a 1e-3 s step at 0.25: a step boundary
    plant = open_fmu(plant_fmu, {**BRAKE, "omega_0": omega_0, "theta_0": 0.1, "max_substep": 3.7e-4})
    plant.set({"T_load": T_b})
    worst = 0.0
    theta_stop = 0.1 + 0.5 * omega_0 * t_stop
    for _ in range(400):
        plant.do_step(h)
        t, omega, theta = plant.time, plant.get("omega"), plant.get("theta")
        if t < t_stop + 1e-9:  # the step ending at t_stop may end a rounding error short of rest
            worst = max(worst, abs(omega - (omega_0 - T_b / J * t)) / omega_0)
            assert omega >= 0.0
        else:
            assert omega == 0.0, (t, omega)  # landed on zero, not stepped through it
            worst = max(worst, abs(theta - theta_stop) / theta_stop)
    assert plant.get("theta") == theta  # and stuck: not a single bit of motion afterwards
    brake_work = T_b * (plant.get("theta") - 0.1)  # the brake's work: its torque times the path
    print(
        f"\nbrake coast-down: omega/theta error {worst:.1e}; brake work {brake_work:.9f} J vs 1/2 J w0^2 "
        f"({abs(brake_work / (0.5 * J * omega_0**2) - 1):.1e})"
    )
    # measured 2.1e-14 and 2.1e-14 (rounding: constant deceleration, RK4 is exact); bound 2e-13
    assert worst < 2e-13
    assert brake_work == pytest.approx(0.5 * J * omega_0**2, rel=2e-13)


def test_the_brake_stops_the_rotor_inside_a_step(plant_fmu, open_fmu):
    """t_stop = J*omega_0/T_b = 0.0333.. s is not on the 1e-3 s grid: the step that contains it ends at rest."""
    omega_0, T_b = 10.0, 3.0
    plant = open_fmu(plant_fmu, {**BRAKE, "omega_0": omega_0})
    plant.set({"T_load": T_b})
    for _ in range(40):
        plant.do_step(1e-3)
    assert plant.get("omega") == 0.0
    print(f"\nstop inside a step: theta {abs(plant.get('theta') / (0.5 * omega_0**2 * J / T_b) - 1):.1e} relative")
    # T_b*theta = 1/2 J w0^2: measured 3.0e-14; bound 3e-13
    assert plant.get("theta") == pytest.approx(0.5 * omega_0**2 * J / T_b, rel=3e-13)


@pytest.mark.parametrize("x_deg", [11.25, 33.75], ids=["motoring", "generating"])
def test_standstill_holds_a_torque_within_the_brake(x_deg, plant_fmu, open_fmu):
    """Phase 1 at 5 A-ish at mid position makes |T_e| of about 5 N.m, below a 7 N.m brake: the
    rotor stays exactly at rest, for either sign of the torque."""
    plant = open_fmu(plant_fmu, {**BRAKE, "theta_0": x_deg * DEG})
    plant.set({"T_load": 7.0})
    set_duties(plant, (0.02, 0.0, 0.0))  # towards 6.7 A
    peak = 0.0
    for _ in range(600):
        plant.do_step(1e-4)
        peak = max(peak, abs(plant.get("T_e")))
        assert plant.get("omega") == 0.0 and plant.get("theta") == x_deg * DEG
    assert plant.get("E_mech") == 0.0
    assert 3.0 < peak < 7.0, peak  # the torque was real, and within the hold


@pytest.mark.parametrize("sign", [1, -1], ids=["forward", "backward"])
def test_breakaway_when_the_torque_exceeds_the_brake(sign, plant_fmu, open_fmu):
    """The same phase current against a 3 N.m brake: the rotor stays at rest exactly until T_e
    reaches 3 N.m (read from a locked-rotor twin run at a fine step), then moves in the torque's
    direction; omega's first motion starts at that instant."""
    x0 = (11.25 if sign > 0 else 33.75) * DEG
    T_b, h = 3.0, 2e-5
    locked = open_fmu(plant_fmu, {"speed_mode": 1, "omega_set": 0.0, "theta_0": x0, "pwm_mode": 0})
    free = open_fmu(plant_fmu, {**BRAKE, "theta_0": x0})
    free.set({"T_load": T_b})
    for p in (locked, free):
        set_duties(p, (0.02, 0.0, 0.0))
    t_break = first_motion = None
    for _ in range(4000):
        T_before = locked.get("T_e")
        locked.do_step(h)
        free.do_step(h)
        T_after = locked.get("T_e")
        if t_break is not None and first_motion is None:
            first_motion = free.get("omega")
        if t_break is None and abs(T_after) > T_b:
            # linear interpolation inside the step: the breakaway instant within the step
            t_break = locked.time - h + h * (T_b - abs(T_before)) / (abs(T_after) - abs(T_before))
        if t_break is None:
            assert free.get("omega") == 0.0 and free.get("theta") == x0
        else:
            assert sign * free.get("omega") >= 0.0
            if first_motion is None:  # the step in which |T_e| reached T_b: it broke away inside it
                assert sign * free.get("omega") > 0.0
    assert t_break is not None
    omega_end = free.get("omega")
    assert sign * omega_end > 0.0
    print(
        f"\nbreakaway ({'forward' if sign > 0 else 'backward'}) at t = {t_break * 1e3:.4f} ms, omega(80 ms) "
        f"{omega_end:.4f} rad/s"
    )


def phase_positions(theta: float) -> list[float]:
    return [(theta - p * 15 * DEG) % (45 * DEG) for p in range(3)]


def test_the_brake_never_does_positive_work_and_the_balances_close(plant_fmu, open_fmu):
    """Against a 1.5 N.m brake with B = 0 (carrier PWM): a phase drives the rotor forward, all
    phases off let the brake stop it, a phase in its generating half pushes it backwards, off
    again. The brake's work W = E_mech - 1/2 J omega^2 (B = 0) never decreases and equals T_b times
    the path travelled, sum |d theta|; E_in = E_cu + E_mech + W_field."""
    plant = open_fmu(plant_fmu, {**BRAKE, "pwm_mode": 1, "theta_0": 4 * DEG})
    plant.set({"T_load": 1.5})
    T_b = 1.5
    E_prev, stuck_steps, signs, path, worst_work = 0.0, 0, set(), 0.0, 0.0
    theta_prev = plant.get("theta")
    for k in range(4000):
        segment = k // 1000
        duty = [-1.0, -1.0, -1.0]
        x = phase_positions(plant.get("theta"))
        if segment == 0:  # forward: the phase in 3..17 deg
            duty = [0.3 if 3 * DEG < xp < 17 * DEG else -1.0 for xp in x]
        elif segment == 2:  # backward: the phase in 28..42 deg (generating half)
            duty = [0.3 if 28 * DEG < xp < 42 * DEG else -1.0 for xp in x]
        set_duties(plant, duty)
        plant.do_step(1e-4)
        omega, theta = plant.get("omega"), plant.get("theta")
        W = plant.get("E_mech") - 0.5 * J * omega**2
        assert W >= E_prev - 1e-9, (k, W, E_prev)  # the brake only ever takes energy
        E_prev = W
        path += abs(theta - theta_prev)
        theta_prev = theta
        stuck_steps += omega == 0.0
        signs.add(float(np.sign(omega)))
        worst_work = max(worst_work, abs(W - T_b * path))
        assert abs(W - T_b * path) < 3e-8, k  # measured 2.8e-9 J of 26 J; bound 3e-8 J
    E_in, E_cu, E_mech, W = (plant.get(n) for n in ("E_in", "E_cu", "E_mech", "W_field"))
    residual = E_in - E_cu - E_mech - W
    print(
        f"\nbrake run: brake work {E_prev:.4f} J, {stuck_steps} steps at rest, directions {sorted(signs)}, "
        f"residual {residual / E_in:.1e} of E_in, |W - T_b path| <= {worst_work:.1e} J, E_cu {E_cu / E_in:.2f} of E_in"
    )
    assert stuck_steps >= 5 and {-1.0, 1.0} <= signs  # the run did stick, and moved both ways
    # measured 2.7e-5 of E_in (the W_field table's interpolation error); bound 3e-4. E_cu is 40 % of
    # E_in here: E_cu integrated 0.1 % high shows as 4e-4.
    assert abs(residual) < 3e-4 * E_in


def test_the_constant_load_turns_a_rotor_at_rest_backwards(plant_fmu, open_fmu):
    """load_mode 0 (default) is a torque, not a brake: the old behaviour the brake replaces."""
    plant = open_fmu(plant_fmu, {"speed_mode": 0, "B": 0.0})
    plant.set({"T_load": 5.0})
    for _ in range(100):
        plant.do_step(1e-4)
    assert plant.get("omega") == pytest.approx(-5.0 / J * 0.01, rel=1e-12)


def test_a_load_mode_outside_its_values_is_refused_naming_it(plant_fmu, open_fmu):
    with pytest.raises(FmuCallError) as error:
        open_fmu(plant_fmu, {"load_mode": 2})
    assert any("parameter 'load_mode'" in m for m in error.value.messages), error.value.messages


def test_a_chattering_brake_gives_the_step_up_with_a_message_instead_of_hanging(plant_fmu, open_fmu):
    """A rotor of almost no inertia held by the brake while a phase pulls: every breakaway lands
    back at standstill a moment later, and the events come ever closer. A state found by the
    state fuzzer (tests/fuzz/regression/state_SRMPlant/timeout-*) made one fmi2DoStep run for
    minutes; now the step is given up after PLANT_MAX_EVENTS events with fmi2Error naming J."""
    plant = open_fmu(plant_fmu, {**BRAKE, "J": 1e-9, "omega_0": 0.0, "theta_0": 0.3})
    plant.set({"T_load": 1.0, "duty[1]": 1.0, "duty[2]": 0.0, "duty[3]": 0.0})
    with pytest.raises(FmuCallError) as err:
        for _ in range(200):
            plant.do_step(1e-4)
    text = str(err.value)
    assert "given up after 10000 events" in text and "J = 1e-09 kg.m2" in text, text
    # the same pull with a real rotor's inertia runs on (the budget is far from a drive's events)
    plant = open_fmu(plant_fmu, {**BRAKE, "J": 1e-6, "omega_0": 0.0, "theta_0": 0.3})
    plant.set({"T_load": 1.0, "duty[1]": 1.0, "duty[2]": 0.0, "duty[3]": 0.0})
    for _ in range(200):
        plant.do_step(1e-4)
    assert math.isfinite(plant.get("omega"))
